#!/usr/bin/env bash
# The MuJoCo tests: the exported models against MuJoCo itself, and the
# closing simulations in MuJoCo as an engine.
# Makes the Python with MuJoCo (scripts/mujoco/setup.sh), builds handopt if
# it is not built, and runs tests/mujoco/test_mujoco.py.
set -euo pipefail
cd "$(dirname "$0")/../.."
py=$(bash scripts/mujoco/setup.sh)
export HANDOPT="${HANDOPT:-$PWD/target/debug/handopt}"
[ -x "$HANDOPT" ] || cargo build -q -p handopt-cli
export HANDOPT_MUJOCO_PYTHON="$py"
"$py" tests/mujoco/test_mujoco.py -v
# The engine tests in MuJoCo (`simulate --engine mujoco`): the same statics
# tests as rapier's, ignored in the README's test command (no MuJoCo there).
cargo test -q -p handopt-tests --test commands -- --ignored mujoco_
# The cross-check table's script on one grasp (docs/physics.md, "The cross-check").
xc=$(mktemp -d)
"$HANDOPT" crosscheck hands/anthropomorphic16.toml --design hands/designs/handopt_pgr.toml \
    --grasp pinch --resist --json > "$xc/handopt_pgr.json"
table=$(python3 scripts/crosscheck_table.py "$xc/handopt_pgr.json")
echo "$table"
echo "$table" | grep -q '^| handopt PGR | pinch | settled, ' || { echo "crosscheck_table.py: no pinch row" >&2; exit 1; }
rm -rf "$xc"
