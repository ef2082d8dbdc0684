#!/usr/bin/env bash
# The Python package (README, "Python"): a fresh virtual environment at
# target/python-venv, `pip install ./python` (maturin from PyPI builds the
# extension with the workspace's `python` profile), pytest and numpy from
# PyPI; then python/tests against the command line's debug build and the
# example plugin. ~4 min the first time on two cores (the extension's build).
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
pip=("$venv/bin/pip" --disable-pip-version-check -q)
"${pip[@]}" install "numpy>=1.21" "pytest>=7"
"${pip[@]}" install ./python
cargo build -q -p handopt-cli -p handopt-stiffness-volume
HANDOPT_CLI="$PWD/target/debug/handopt" \
HANDOPT_PLUGIN="$PWD/target/debug/libhandopt_stiffness_volume.so" \
    "$venv/bin/python" -m pytest -q python/tests
