#!/usr/bin/env bash
# Slurm smoke test (README "On a cluster"): install Slurm and munge from the
# Debian packages if missing, start a one-node cluster whose configuration
# and state live in a temporary directory, submit examples/slurm's array (4
# shards) and its dependent merge, wait, and check that the merged tables
# equal an unsharded `handopt compare` (timings aside). Stops the daemons it
# started. Run as root (CI does): tests/slurm/smoke.sh
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT"
# The binary: HANDOPT_BIN, else a release or debug build (cargo test made
# one), else build it.
BIN=${HANDOPT_BIN:-}
for b in "$ROOT/target/release/handopt" "$ROOT/target/debug/handopt"; do
    [ -z "$BIN" ] && [ -x "$b" ] && BIN=$b
done
if [ -z "$BIN" ]; then
    cargo build --bin handopt
    BIN=$ROOT/target/debug/handopt
fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    echo "smoke: installing slurm-wlm and munge"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

T=$(mktemp -d /tmp/handopt-slurm.XXXXXX)
chmod 755 "$T"
HOST=$(hostname -s)
PIDS=()
cleanup() {
    set +e
    for p in $(cat "$T"/*.pid 2>/dev/null); do kill "$p" 2>/dev/null; done
    # Wait (bounded) for the daemons to exit before removing their files.
    for _ in $(seq 50); do
        alive=0
        for p in $(cat "$T"/*.pid 2>/dev/null); do kill -0 "$p" 2>/dev/null && alive=1; done
        [ $alive = 0 ] && break
        sleep 0.1
    done
    rm -rf "$T"
}
trap cleanup EXIT
fail() {
    echo "smoke: FAILED: $*" >&2
    for f in "$T"/*.log "$T"/out/logs/*; do [ -f "$f" ] && { echo "--- $f" >&2; tail -20 "$f" >&2; }; done
    exit 1
}

# munge: its own key, socket directory world-executable (Slurm's clients
# must reach the socket), told to Slurm with AuthInfo.
mkdir -p "$T/munge"
chmod 755 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge/munge.key"
SOCK="$T/munge/munge.socket"
munged --force --key-file="$T/munge/munge.key" --socket="$SOCK" \
    --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge/seed"

# Non-default ports; process tracking that works without cgroups.
cat > "$T/slurm.conf" <<CONF
ClusterName=handopt
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16917
SlurmdPort=16918
AuthType=auth/munge
AuthInfo=socket=$SOCK
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$HOST CPUs=$(nproc) State=UNKNOWN
PartitionName=smoke Nodes=ALL Default=YES MaxTime=10 State=UP
CONF
mkdir -p "$T/state" "$T/spool"
export SLURM_CONF="$T/slurm.conf"
slurmctld || fail "slurmctld did not start"
slurmd || fail "slurmd did not start"

# Every wait is bounded: a drained node would wait forever.
for i in $(seq 100); do
    state=$(sinfo -h -n "$HOST" -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    [ "$i" = 100 ] && fail "node not idle after 20 s (state: ${state:-none})"
    sleep 0.2
done
echo "smoke: one-node cluster up ($(sinfo -h -o '%P %D %T'))"

OUT="$T/out"
SCRIPT=tests/slurm/tiny_compare.rhai SEEDS=1,2 HANDOPT="$BIN" THREADS=1 \
    examples/slurm/submit.sh tests/slurm/tiny_compare.rhai "$OUT" 4 > "$T/jobs"
read -r _ array _ merge < "$T/jobs"
echo "smoke: submitted array $array, merge $merge"
for i in $(seq 600); do
    left=$(squeue -h -j "$array,$merge" 2>/dev/null | wc -l)
    [ "$left" = 0 ] && break
    [ "$i" = 600 ] && fail "jobs still queued or running after 120 s"
    sleep 0.2
done
[ -f "$OUT/merged/compare.json" ] || fail "the merge wrote no tables"

# The same comparison unsharded, on this machine.
"$BIN" compare tests/slurm/tiny_compare.rhai --seeds 1,2 --threads 1 --out "$T/whole" > /dev/null 2>&1 \
    || fail "the unsharded compare failed"
python3 - "$OUT/merged/compare.json" "$T/whole/compare.json" <<'PY' || fail "merged tables differ from the unsharded ones"
import json, sys
def untimed(p):
    d = json.load(open(p))
    for o in d["objectives"]:
        o.pop("seconds", None)
        for u in o["units"]:
            u.pop("seconds", None)
    return d
a, b = untimed(sys.argv[1]), untimed(sys.argv[2])
if a != b:
    sys.exit(f"differ:\n{json.dumps(a)[:400]}\n{json.dumps(b)[:400]}")
PY
echo "smoke: ok — 4 shards on Slurm, merged tables equal the unsharded run"
