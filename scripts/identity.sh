#!/usr/bin/env bash
# Behaviour fingerprint of the closed loop: runs every shipped scenario with seeds 1-3 and
# prints one SHA-256 per run of its run.json with the wall-clock fields (`plan_time_ms`)
# removed. A refactoring that must not change behaviour leaves this output unchanged:
#
#     scripts/identity.sh > before.txt   # on the old commit
#     scripts/identity.sh > after.txt    # on the new one
#     diff before.txt after.txt
#
# Usage: scripts/identity.sh [SLAP_BINARY] (default: target/release/slap, built if absent).
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/slap}"
if [ ! -x "$bin" ]; then cargo build --release --quiet; fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for f in scenarios/*.toml; do
    name="$(basename "$f" .toml)"
    for seed in 1 2 3; do
        out="$tmp/$name-$seed"
        "$bin" run "$f" --seed "$seed" --out "$out" >/dev/null
        python3 - "$out/run.json" "$name" "$seed" <<'PY'
import hashlib, json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not k.endswith("time_ms")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
doc = strip(json.load(open(sys.argv[1])))
digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
print(f"{sys.argv[2]:24s} seed {sys.argv[3]}  {digest}  steps {doc['summary']['steps']}")
PY
    done
done
