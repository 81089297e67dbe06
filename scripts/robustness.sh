#!/usr/bin/env bash
# The robustness suite of issue 13: generates scenarios with `slap gen` (fixed families and
# seeds), runs each closed loop with `slap run --seed`, and writes docs/robustness.md (per
# family the collision-free success rate, stop reasons, collisions, plan times, and every
# failure classified; see scripts/robustness.py for the rules).
#
#   scripts/robustness.sh [--bin SLAP] [--label NAME]          # one binary (default: build here)
#                         [--bin-b SLAP] [--label-b NAME]      # and a second one, same suite
#                         [--append TOML] [--append-b TOML]    # settings added to every file
#                         [--budget-fraction F] [--budget-fraction-b F]  # plan budget F·dt
#                         [--results DIR] [--out FILE] [--jobs J] [--cpu-limit S]
#                         [--count N] [--seeds "1 2 3"] [--run-seeds "1 2"] [--families "..."]
#   scripts/robustness.sh --report DIR_A [DIR_B] [--label NAME] [--label-b NAME] [--out FILE]
#
# Defaults: the binary built from this tree (target/release/slap), results under
# out/robustness/ (suite/ with the scenario files and manifests, <label>/ with records.jsonl,
# meta.json and run.json.gz of every failed run), 9 families × seeds 1 2 3 × 8 scenarios
# (216), run seed 1, 2 jobs, 60 CPU seconds per run, docs/robustness.md. The suite is
# generated once, by the first binary, and both binaries run the same files; a second call
# with the same --results reuses the suite and the records of a label (delete
# out/robustness/<label> to rerun it). A run that exceeds --cpu-limit is killed (ulimit -t,
# so the limit does not depend on the machine's load) and counted as a failure
# ("cpu_limit"). Text after the line `<!-- notes -->` in the output file is kept.
# `--append FILE` (`--append-b FILE` for the second label) adds a TOML fragment (e.g.
# `[planner.margin]` with `sigmas = 2`) to a copy of every suite file for that label's runs
# (the keys of a section the file has, such as `[planner]`, go under its header),
# so two settings can be compared on the same suite with one binary (`--bin-b` defaults to
# `--bin` when `--append-b` is given); the fragment is recorded in the label's meta.json.
# `--budget-fraction F` (`--budget-fraction-b F`) sets `planner.time_budget_ms = F·dt` (in
# ms, each file's own `dt`) in a copy of every file, the real-time set-up of
# docs/realtime.md (0.25 there); such runs depend on the machine's speed.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="" bin_b="" label="before" label_b="after" results=out/robustness out=docs/robustness.md
append="" append_b="" budget="" budget_b="" jobs=2 cpu_s=60 count=8 seeds="1 2 3" run_seeds="1" report_only="" report_b=""
families="convex convex-far-landmarks static walls clutter dynamic two-mode lu-shapes near-obstacles"
while [ $# -gt 0 ]; do
    case "$1" in
        --bin) bin=$2; shift 2 ;;
        --bin-b) bin_b=$2; shift 2 ;;
        --label) label=$2; shift 2 ;;
        --label-b) label_b=$2; shift 2 ;;
        --append) append=$2; shift 2 ;;
        --append-b) append_b=$2; shift 2 ;;
        --budget-fraction) budget=$2; shift 2 ;;
        --budget-fraction-b) budget_b=$2; shift 2 ;;
        --results) results=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        --jobs) jobs=$2; shift 2 ;;
        --cpu-limit) cpu_s=$2; shift 2 ;;
        --count) count=$2; shift 2 ;;
        --seeds) seeds=$2; shift 2 ;;
        --run-seeds) run_seeds=$2; shift 2 ;;
        --families) families=$2; shift 2 ;;
        --report)
            report_only=$2; shift 2
            if [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; then report_b=$1; shift; fi ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
helper=scripts/robustness.py

if [ -n "$report_only" ]; then
    python3 "$helper" report --a "$report_only" ${report_b:+--b "$report_b"} \
        --label-a "$label" --label-b "$label_b" --out "$out"
    echo "wrote $out" >&2
    exit 0
fi

if [ -z "$bin" ]; then
    cargo build --release --quiet
    bin=target/release/slap
fi
if { [ -n "$append_b" ] || [ -n "$budget_b" ]; } && [ -z "$bin_b" ]; then bin_b=$bin; fi
for f in $append $append_b; do
    [ -f "$f" ] || { echo "no TOML fragment $f" >&2; exit 2; }
done

# The git revision of a binary: the one it reports itself (`slap bench --instance`'s
# provenance: the HEAD of the source tree it was built from, read when it runs, `-dirty`
# when that tree has changes), so a copied binary keeps its tree; else the tree it sits in
# (…/target/release/slap). Either is the tree's revision now: rebuild after a checkout.
revision() {
    local tree own
    own=$("$1" bench --instance scenarios/convex.toml --repeats 1 2>/dev/null \
        | python3 -c 'import json, sys; print(json.load(sys.stdin)["git_revision"])' 2>/dev/null) || own=""
    if [ -n "$own" ] && [ "$own" != unknown ]; then
        echo "$own"
        return
    fi
    tree=$(cd "$(dirname "$1")/../.." && pwd)
    if git -C "$tree" rev-parse HEAD >/dev/null 2>&1; then
        local rev
        rev=$(git -C "$tree" rev-parse HEAD)
        if [ -n "$(git -C "$tree" status --porcelain --untracked-files=no)" ]; then rev="$rev-dirty"; fi
        echo "$rev"
    else
        echo unknown
    fi
}

suite=$results/suite
generate() {
    local fam s dir
    for fam in $families; do
        for s in $seeds; do
            dir=$suite/$fam/s$s
            if [ -f "$dir/manifest.json" ]; then continue; fi
            "$bin" gen "$fam" --count "$count" --seed "$s" --out "$dir" >&2
        done
    done
}

# One run: `slap run`, its record, and the run.json kept (gzipped) only when it failed.
run_one() {
    local bin=$1 dir=$2 toml=$3 seed=$4 cpu_s=$5 helper=$6
    local name rundir rc wall user sys
    name=$(basename "$toml" .toml)
    rundir=$dir/runs/$name-$seed
    mkdir -p "$rundir"
    rc=0
    # CPU seconds, not wall time: the limit does not depend on the machine's load.
    /usr/bin/time -f "%e %U %S" -o "$rundir/time.txt" \
        bash -c 'ulimit -t "$1"; exec "$2" run "$3" --seed "$4" --out "$5" --force' _ \
        "$cpu_s" "$bin" "$toml" "$seed" "$rundir" >"$rundir/stdout.txt" 2>"$rundir/stderr.txt" || rc=$?
    read -r wall user sys <<<"$(tail -n 1 "$rundir/time.txt")"
    python3 "$helper" extract "$rundir" "$toml" "$(dirname "$toml")/manifest.json" "$seed" \
        "$wall" "$(echo "$user + $sys" | bc)" "$rc" >"$dir/records.d/$name-$seed.json"
    rm -f "$rundir"/*.png "$rundir"/*.svg
    if grep -q '"success":true' "$dir/records.d/$name-$seed.json"; then
        rm -rf "$rundir"
    elif [ -f "$rundir/run.json" ]; then
        gzip -f "$rundir/run.json"
    fi
}
export -f run_one

run_suite() {
    local bin=$1 dir=$2 fragment=${3:-} budget=${4:-} start end t0 files=$suite
    if [ -f "$dir/records.jsonl" ]; then
        echo "== $dir/records.jsonl exists: reused (delete $dir to rerun)" >&2
        return
    fi
    mkdir -p "$dir/records.d" "$dir/runs"
    if [ -n "$fragment" ] || [ -n "$budget" ]; then
        # A copy of the suite (files and manifests) with the fragment appended to every file
        # and the plan budget set in its `[planner]` table.
        files=$dir/suite
        rm -rf "$files"
        cp -r "$suite" "$files"
        find "$files" -name '*.toml' | while read -r toml; do
            if [ -n "$fragment" ]; then
                python3 - "$toml" "$fragment" <<'PY'
# The fragment's sections go into the file: the keys of a section the file already has
# (e.g. `[planner]`) right under its header, any other section appended.
import re, sys, tomllib
path, frag = sys.argv[1], open(sys.argv[2]).read()
text = open(path).read()
sections = re.split(r"(?m)^(\[[^\]\n]+\])[ \t]*$", frag)
appended = sections[0]
for header, body in zip(sections[1::2], sections[2::2]):
    keys = "\n".join(l for l in body.splitlines() if l.strip() and not l.lstrip().startswith("#"))
    pat = re.compile(r"(?m)^" + re.escape(header) + r"[ \t]*$")
    if pat.search(text):
        text = pat.sub(lambda m: m.group(0) + "\n" + keys, text, count=1)
    else:
        appended += "\n" + header + body
text += "\n" + appended
tomllib.loads(text)
open(path, "w").write(text)
PY
            fi
            if [ -n "$budget" ]; then
                python3 - "$toml" "$budget" <<'PY'
import re, sys, tomllib
path, fraction = sys.argv[1], float(sys.argv[2])
text = open(path).read()
dt = tomllib.loads(text)["dt"]
line = f"time_budget_ms = {fraction * dt * 1e3!r}"
text, n = re.subn(r"(?m)^\[planner\]$", "[planner]\n" + line, text, count=1)
if n == 0:
    text += "\n[planner]\n" + line + "\n"
tomllib.loads(text)
open(path, "w").write(text)
PY
            fi
        done
    fi
    start=$(date -u +%Y-%m-%dT%H:%M:%SZ)
    local uptime_start
    uptime_start=$(uptime)
    t0=$(date +%s)
    echo "== $dir: $(find "$files" -name '*.toml' | wc -l) scenarios × seeds ($run_seeds), --jobs $jobs" >&2
    find "$files" -name '*.toml' | sort | while read -r toml; do
        for seed in $run_seeds; do
            if [ ! -s "$dir/records.d/$(basename "$toml" .toml)-$seed.json" ]; then
                printf '%s %s\n' "$toml" "$seed"
            fi
        done
    done | RB_BIN=$bin RB_DIR=$dir RB_CPU=$cpu_s RB_HELPER=$helper \
        xargs -P "$jobs" -n 2 bash -c 'run_one "$RB_BIN" "$RB_DIR" "$1" "$2" "$RB_CPU" "$RB_HELPER"' _
    end=$(date -u +%Y-%m-%dT%H:%M:%SZ)
    find "$dir/records.d" -name '*.json' | sort | xargs cat >"$dir/records.jsonl"
    python3 - "$dir/meta.json" <<PY
import json, sys
json.dump({
    "binary": "$bin", "git": "$(revision "$bin")", "sha256": "$(sha256sum "$bin" | cut -d' ' -f1)",
    "suite": "$suite", "appended": open("$fragment").read() if "$fragment" else None,
    "budget_fraction": float("$budget") if "$budget" else None,
    "families": "$families".split(), "seeds": "$seeds".split(),
    "count": $count, "run_seeds": "$run_seeds", "jobs": $jobs, "cpu_limit_s": $cpu_s,
    "start": "$start", "end": "$end", "wall_s": $(($(date +%s) - t0)),
    "uptime_start": "$uptime_start".strip(), "uptime_end": "$(uptime)".strip(),
    "host": "$(hostname) ($(uname -srm), $(nproc) cores)",
}, open(sys.argv[1], "w"), indent=1)
PY
    echo "== $dir: done in $(($(date +%s) - t0)) s" >&2
}

generate
run_suite "$bin" "$results/$label" "$append" "$budget"
if [ -n "$bin_b" ]; then
    run_suite "$bin_b" "$results/$label_b" "$append_b" "$budget_b"
fi
python3 "$helper" report --a "$results/$label" ${bin_b:+--b "$results/$label_b"} \
    --label-a "$label" --label-b "$label_b" --out "$out"
echo "wrote $out" >&2
