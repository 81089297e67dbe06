#!/usr/bin/env bash
# The Monte Carlo sharding contract at scale (docs/evaluation.md): a RUNS-run `slap mc` split
# into SHARDS shards and merged with `slap mc-merge` gives the same summary.json as the single
# run, apart from `timing` and `provenance`.
#
#   scripts/shard_check.sh [--runs N] [--shards M] [--jobs J] [--scenario FILE] [--report FILE]
#
# Defaults: 1000 runs of scenarios/convex.toml in 4 shards, J = nproc. Each shard runs as its
# own process (as on a batch scheduler), one after the other. Exit 0 if the summaries are
# equal, 1 otherwise; with --report, a Markdown paragraph with the outcome is written there.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=1000 shards=4 jobs=$(nproc) scenario=scenarios/convex.toml report=""
while [ $# -gt 0 ]; do
    case "$1" in
        --runs) runs=$2; shift 2 ;;
        --shards) shards=$2; shift 2 ;;
        --jobs) jobs=$2; shift 2 ;;
        --scenario) scenario=$2; shift 2 ;;
        --report) report=$2; shift 2 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
command -v jq >/dev/null || { echo "shard_check.sh needs jq" >&2; exit 2; }
cargo build --release --quiet
slap=target/release/slap
work=$(mktemp -d "${TMPDIR:-/tmp}/slap-shard-check.XXXXXX")
trap 'rm -rf "$work"' EXIT

t0=$(date +%s)
"$slap" mc "$scenario" --runs "$runs" --jobs "$jobs" --out "$work/whole" >/dev/null
t1=$(date +%s)
dirs=()
for ((i = 0; i < shards; i++)); do
    "$slap" mc "$scenario" --runs "$runs" --jobs "$jobs" --shard "$i/$shards" --out "$work/shard$i" >/dev/null
    dirs+=("$work/shard$i")
done
"$slap" mc-merge "${dirs[@]}" --out "$work/merged" >/dev/null
t2=$(date +%s)

strip='del(.timing, .provenance)'
jq -S "$strip" "$work/whole/summary.json" >"$work/whole.json"
jq -S "$strip" "$work/merged/summary.json" >"$work/merged.json"
rev=$(git rev-parse HEAD 2>/dev/null || echo unknown)
if ! git diff --quiet HEAD -- src Cargo.toml Cargo.lock 2>/dev/null; then rev="$rev-dirty"; fi
if cmp -s "$work/whole.json" "$work/merged.json"; then
    verdict="equal"
    status=0
else
    verdict="DIFFERENT"
    status=1
    diff "$work/whole.json" "$work/merged.json" | head -40 >&2 || true
fi
success=$(jq -r '"\(.success_rate.count)/\(.success_rate.n)"' "$work/whole.json")
text="A ${runs}-run \`slap mc $scenario\` and the same runs in ${shards} shards (\`--shard I/${shards}\`, one process each) merged with \`slap mc-merge\`: \`summary.json\` without \`timing\` and \`provenance\` is **${verdict}** (compared with \`jq -S 'del(.timing, .provenance)'\`; ${success} successes). Single run $((t1 - t0)) s, shards + merge $((t2 - t1)) s wall-clock with --jobs ${jobs}; git ${rev}, $(date -u +%Y-%m-%dT%H:%M:%SZ). Command: \`scripts/shard_check.sh --runs ${runs} --shards ${shards}\`."
echo "$text"
if [ -n "$report" ]; then
    mkdir -p "$(dirname "$report")"
    printf '%s\n' "$text" >"$report"
fi
exit $status
