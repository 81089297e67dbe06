#!/usr/bin/env bash
# Creates the Python environment of the IPOPT comparison: a venv with casadi (which ships
# IPOPT) and numpy from PyPI. Usage: bench/ipopt/setup.sh [VENV_DIR] (default bench/ipopt/.venv).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${1:-$here/.venv}"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet -r "$here/requirements.txt"
"$venv/bin/python" -c "import casadi, numpy; print('casadi', casadi.__version__, 'numpy', numpy.__version__)"
