#!/usr/bin/env bash
# A Python with MuJoCo for `handopt crosscheck` and the MuJoCo tests:
# a virtual environment at target/mujoco-venv with the `mujoco` and `numpy`
# packages from PyPI (~30 s the first time; nothing to do after).
# Prints the interpreter's path.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/mujoco-venv
if ! "$venv/bin/python" -c "import mujoco, numpy" 2>/dev/null; then
    python3 -m venv "$venv" >&2
    "$venv/bin/pip" install --quiet --disable-pip-version-check "mujoco>=3.2,<5" "numpy>=1.24" >&2
fi
echo "$PWD/$venv/bin/python"
