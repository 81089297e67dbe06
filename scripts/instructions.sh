#!/usr/bin/env bash
# Instructions per solve of one first-plan candidate, counted by callgrind: a measure of the
# solver's work that does not move with the machine's load (docs/realtime.md, "Fewer wasted
# evaluations on the youBot"). It runs `slap bench --instance SCENARIO --seed SEED
# --candidate C` under `valgrind --tool=callgrind` with 1 and with 4 repeats and prints the
# difference over 3: the set-up (loading, the first plan, the controls check) cancels.
#
#   scripts/instructions.sh [--bin SLAP] SCENARIO SEED CANDIDATE [SCENARIO SEED CANDIDATE ...]
#
# Needs valgrind (`apt-get install valgrind`). Prints one line per instance:
# `scenario seed candidate instructions`.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/slap
if [ "${1:-}" = "--bin" ]; then
    bin=$2
    shift 2
fi
if [ $# -lt 3 ] || [ $(($# % 3)) -ne 0 ]; then
    echo "usage: scripts/instructions.sh [--bin SLAP] SCENARIO SEED CANDIDATE [...]" >&2
    exit 2
fi
command -v valgrind >/dev/null 2>&1 || { echo "valgrind not found" >&2; exit 2; }
if [ ! -x "$bin" ]; then cargo build --release --quiet; fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
count() {
    valgrind --tool=callgrind --callgrind-out-file="$tmp/out" "$bin" bench --instance "$1" \
        --seed "$2" --candidate "$3" --repeats "$4" >/dev/null 2>"$tmp/err"
    sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$tmp/err"
}
while [ $# -gt 0 ]; do
    scenario=$1 seed=$2 candidate=$3
    shift 3
    one=$(count "$scenario" "$seed" "$candidate" 1)
    four=$(count "$scenario" "$seed" "$candidate" 4)
    echo "$(basename "$scenario" .toml) $seed $candidate $(((four - one) / 3))"
done
