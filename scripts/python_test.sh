#!/usr/bin/env bash
# The Python package (python/) as a new user gets it: a fresh virtual environment in a
# temporary directory, `pip install ./python` (pip fetches maturin and builds the extension),
# then the package's pytest suite. Works on a clean clone; .ci/run calls it.
#
# The extension is built with Cargo's `dev` profile (unoptimised, debug assertions and overflow
# checks on): the tests exercise the bindings, not the planner's speed, and on a 2-core machine
# the build took 2 min 25 s against 4 min 10 s for the release build (the 24 tests: 17-19 s
# against 1 s). A user's `pip install ./python` builds the release profile;
# SLAP_PYTHON_PROFILE=release tests that.
#
# The extension is compiled into $CARGO_TARGET_DIR if set (CI points it at the checkout's
# target directory, where cargo keeps it apart from the root crate's artifacts), else into
# python/target.
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$(pwd)"
python="${PYTHON:-python3}"
start=$(date +%s)

if ! "$python" -c 'import ensurepip, venv' 2>/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        apt-get update && apt-get install -y python3-venv
    else
        echo "scripts/python_test.sh: $python cannot make a virtual environment; install python3-venv" >&2
        exit 1
    fi
fi

scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
"$python" -m venv "$scratch/venv"
pip="$scratch/venv/bin/pip"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/python/target}"
"$pip" install --quiet --disable-pip-version-check pytest numpy
profile="${SLAP_PYTHON_PROFILE:-dev}"
MATURIN_PEP517_ARGS="--profile $profile" "$pip" install --disable-pip-version-check "$repo/python"
# Run from outside the source tree, so `import slap` is the installed package.
cd "$scratch"
"$scratch/venv/bin/python" -m pytest -q -p no:cacheprovider "$repo/python/tests" "$repo/scripts/tests"
echo "scripts/python_test.sh: $(( $(date +%s) - start )) s"
