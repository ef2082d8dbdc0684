#!/usr/bin/env bash
# The Python scripts of docs/physics.md on a small input: one design, one
# grasp of the bundled hand (scripts/sim_tables.py's three tables, and
# scripts/sim_convergence.py), each checked for the row it must print. They
# read simulate's own judgements (`held`, `in_place`, `mu`); this keeps them
# running against today's JSON. CI runs it after the tests (~1 min).
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${HANDOPT:-$PWD/target/debug/handopt}
[ -x "$BIN" ] || { cargo build -q -p handopt-cli; BIN=$PWD/target/debug/handopt; }
T=$(mktemp -d /tmp/handopt-scripts.XXXXXX)
trap 'rm -rf "$T"' EXIT
one=(--handopt "$BIN" --design "article Table III" --grasp pinch)
expect() { # file, pattern, what
    if ! grep -q -- "$2" "$1"; then
        echo "scripts: $3: no line matching '$2' in:" >&2
        cat "$1" >&2
        exit 1
    fi
}
python3 scripts/sim_tables.py "${one[@]}" model >"$T/model.md"
expect "$T/model.md" '^| article Table III | pinch | [0-9]' "sim_tables.py model"
python3 scripts/sim_tables.py "${one[@]}" comparison >"$T/comparison.md"
expect "$T/comparison.md" '^| article Table III | [0-9.]* ([a-z][^;]*; [0-9.]* → [0-9.]*)' "sim_tables.py comparison"
[ "$(grep -c '^| article Table III |' "$T/comparison.md")" = 3 ] || { echo "scripts: comparison: expected one row at 10 N, one at 20 N and one at the equal stroke" >&2; exit 1; }
expect "$T/comparison.md" '^At an equal stroke of 6.5 mm per actuator' "sim_tables.py comparison, the stroke"
expect "$T/comparison.md" '^| article Table III | .* | [0-9.]*/1 | [0-9.]* |$' "sim_tables.py comparison, the stroke's median tension"
python3 scripts/sim_tables.py "${one[@]}" lowest >"$T/lowest.md"
expect "$T/lowest.md" '^| article Table III | >\? \?[0-9.]* N |$' "sim_tables.py lowest"
python3 scripts/sim_convergence.py --handopt "$BIN" --design hands/designs/article_table3.toml --grasp pinch >"$T/conv.md" 2>"$T/conv.err"
expect "$T/conv.md" '^| article_table3 | pinch | closing | [0-9.]* | [0-9.]* % |' "sim_convergence.py"
expect "$T/conv.err" '^Worst change where every variant settled, closing' "sim_convergence.py summary"
echo "scripts: sim_tables.py (model, comparison, lowest) and sim_convergence.py ran on one grasp"
