#!/usr/bin/env bash
# The BARN benchmark: imports every BARN world with `slap import gazebo`, runs the closed loop
# (point robot, body radius 0.25 m, the challenge's start and goal, three landmarks beside the
# field), and writes docs/barn.md with every number regenerated: collision-free success with
# its Wilson interval, the challenge's success rule, time against the reference path length,
# per-step plan time against obstacle count, and pictures of a few worlds.
#
# Every world runs twice: as imported (no time budget: bit-reproducible) and with
# `planner.time_budget_ms = BUDGET_MS` (the deadline a control loop would set).
#
# Usage: scripts/barn.sh [WORLDS_DIR] [SEEDS] [SLAP_BINARY] [JOBS] [BUDGET_MS]
#   WORLDS_DIR  directory with worlds/world_N.world and paths/path_N.npy
#               (default: tests/data/barn/barn.tar.xz unpacked to a temporary directory)
#   SEEDS       seeds per world (default 1)
#   SLAP_BINARY default target/release/slap (built if absent)
#   JOBS        worlds run at once (default: the number of cores). Every run plans on one
#               thread, so JOBS up to the core count leaves the plan times comparable; the
#               report states the load.
#   BUDGET_MS   plan budget of the second run (default 80 ms, 0.4 of the 0.2 s period)
set -euo pipefail
cd "$(dirname "$0")/.."
src="${1:-}"
seeds="${2:-1}"
bin="${3:-target/release/slap}"
jobs="${4:-$(nproc)}"
budget="${5:-80}"
if [ ! -x "$bin" ]; then cargo build --release --quiet; fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if [ -z "$src" ]; then
    tar xJf tests/data/barn/barn.tar.xz -C "$tmp"
    src="$tmp"
fi
mkdir -p "$tmp/scen" "$tmp/scen-budget" "$tmp/runs" "$tmp/runs-budget" docs/barn
uptime_before="$(uptime)"
start_s=$(date +%s)
for w in "$src"/worlds/world_*.world; do
    n="$(basename "$w" .world)"
    "$bin" import gazebo "$w" --start -2.25 3.0 --goal -2.25 13.0 \
        --landmark 0.5 3.0 --landmark 0.5 8.0 --landmark 0.5 13.0 \
        --body-radius 0.25 --goal-radius 1.0 \
        --out "$tmp/scen/$n.toml" --force > "$tmp/scen/$n.import.txt"
    # The same file with a plan budget (the import writes one `[planner]` table).
    sed "s/^\[planner\]\$/[planner]\ntime_budget_ms = $budget/" "$tmp/scen/$n.toml" \
        > "$tmp/scen-budget/$n.toml"
done
# One closed loop per (world, seed, configuration), JOBS at a time (`slap run` plans on one
# thread): first every run without a budget, then every run with it.
for config in plain budget; do
    for w in "$src"/worlds/world_*.world; do
        for seed in $(seq 1 "$seeds"); do echo "$(basename "$w" .world) $seed $config"; done
    done
done | xargs -P "$jobs" -L 1 sh -c '
    if [ "$4" = budget ]; then d=-budget; else d=; fi
    "$0" run "$1/scen$d/$2.toml" --seed "$3" --out "$1/runs$d/$2-$3" --force \
        > "$1/runs$d/$2-$3.txt" 2>&1 || echo "$2 seed $3 ($4): slap run failed" >&2
' "$bin" "$tmp"
end_s=$(date +%s)
uptime_after="$(uptime)"
for n in world_0 world_145 world_295; do
    if [ -f "$tmp/runs/$n-1/run.png" ]; then cp "$tmp/runs/$n-1/run.png" "docs/barn/$n.png"; fi
done
python3 - "$src" "$tmp" "$seeds" "$(git rev-parse --short HEAD)" "$uptime_before" "$uptime_after" "$((end_s - start_s))" "$jobs" "$budget" <<'PY'
import ast, glob, json, math, os, struct, sys

src, tmp, seeds, rev, up0, up1, wall, jobs, budget = sys.argv[1:10]
seeds = int(seeds)
START, GOAL, SPEED = (-2.25, 3.0), (-2.25, 13.0), 1.0  # u_max of the imported robot (m/s)

def npy(path):
    b = open(path, "rb").read()
    hl = struct.unpack("<H", b[8:10])[0]
    hdr = ast.literal_eval(b[10:10 + hl].decode())
    n = 1
    for k in hdr["shape"]:
        n *= k
    fmt = {"<i8": "q", "<i4": "i", "<f8": "d"}[hdr["descr"]]
    v = struct.unpack("<" + fmt * n, b[10 + hl:10 + hl + n * struct.calcsize(fmt)])
    return [(v[2 * k], v[2 * k + 1]) for k in range(hdr["shape"][0])]

def ref_length(idx):
    cells = npy(os.path.join(src, "paths", f"path_{idx}.npy"))
    pts = [START] + [(-4.425 + 0.15 * r, 5.175 + 0.15 * c) for r, c in cells] + [GOAL]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))

def wilson(k, n, z=1.96):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)

def pct(v, q):
    v = sorted(v)
    if not v:
        return float("nan")
    i = min(len(v) - 1, max(0, math.ceil(q * len(v)) - 1))
    return v[i]

def load(runs):
    rows = []
    for f in sorted(glob.glob(os.path.join(tmp, runs, "world_*-*", "run.json"))):
        run = json.load(open(f))
        name = os.path.basename(os.path.dirname(f))
        world, seed = name.rsplit("-", 1)
        idx = int(world.split("_")[1])
        s = run["summary"]
        steps = run["steps"]
        times = [st["plan"]["plan_time_ms"] for st in steps if st.get("plan")]
        last = steps[-1]["true_state"]
        dist_goal = math.dist(last[:2], GOAL)
        collided = s["collisions"] > 0
        rows.append({
            "world": idx, "seed": int(seed), "obstacles": len(run["world"]["obstacles"]),
            "success": bool(s["success"]) and not collided,
            "challenge": dist_goal <= 1.0 and not collided,
            "collisions": s["collisions"], "steps": s["steps"], "time": s["steps"] * run["dt"],
            "ref": ref_length(idx), "first": times[0] if times else float("nan"),
            "replan": times[1:], "stop": s["stop_reason"]["kind"],
            "budget": s.get("budget"),
        })
    return rows

def report(rows, w):
    """The success, time and plan-time sections of one configuration's runs."""
    all_steps = [x for r in rows for x in r["replan"]]
    firsts = [r["first"] for r in rows if not math.isnan(r["first"])]
    n = len(rows)
    k = sum(r["success"] for r in rows)
    kc = sum(r["challenge"] for r in rows)
    lo, hi = wilson(k, n)
    clo, chi = wilson(kc, n)
    w("| rule | runs | successes | rate | 95 % Wilson interval |")
    w("|---|---|---|---|---|")
    w(f"| collision-free success (goal probability reached, true state in the goal region, no collision) | {n} | {k} | {k / max(n, 1):.1%} | [{lo:.1%}, {hi:.1%}] |")
    w(f"| the challenge's rule (within 1 m of the goal at the end, no collision) | {n} | {kc} | {kc / max(n, 1):.1%} | [{clo:.1%}, {chi:.1%}] |")
    w("")
    stops = {}
    for r in rows:
        stops[r["stop"]] = stops.get(r["stop"], 0) + 1
    w("Stop reasons: " + ", ".join(f"{s} {c}" for s, c in sorted(stops.items())) + ".")
    contact = [f"{r['world']} ({r['collisions']})" for r in rows if r["collisions"] > 0]
    w("Worlds with contact (steps): " + (", ".join(contact) if contact else "none") + ".")
    w("")
    ratios = [r["time"] / (r["ref"] / SPEED) for r in rows if r["success"]]
    if ratios:
        w(f"Time against the reference path (successful runs): time / reference time median {pct(ratios, 0.5):.2f}, p95 {pct(ratios, 0.95):.2f}, max {max(ratios):.2f}.")
        w("")
    if all_steps:
        w(f"Per-step replans (every plan after the first): {len(all_steps)} plans, median {pct(all_steps, 0.5):.1f} ms, p95 {pct(all_steps, 0.95):.1f} ms, max {max(all_steps):.1f} ms.")
    if firsts:
        w(f"First plans: median {pct(firsts, 0.5):.1f} ms, max {max(firsts):.1f} ms.")
    budgets = [r["budget"] for r in rows if r["budget"]]
    if budgets:
        plans = sum(b["plans"] for b in budgets)
        cut = sum(b["cut"] for b in budgets)
        late = sum(b["overruns"] for b in budgets)
        worst = max(b["max_overrun_ms"] for b in budgets)
        w(f"Budget: {plans} plans, {cut} cut short by it (`time_limit` or `warm_start_tail`), {late} returned after the deadline (largest overrun {worst:.3f} ms).")
    w("")
    w("| obstacles | worlds | replan p50 (ms) | p95 (ms) | max (ms) | first plan max (ms) |")
    w("|---|---|---|---|---|---|")
    bins = [(0, 220), (220, 260), (260, 300), (300, 400)]
    for a, b in bins:
        sel = [r for r in rows if a <= r["obstacles"] < b]
        t = [x for r in sel for x in r["replan"]]
        if sel and t:
            w(f"| {a}–{b - 1} | {len(set(r['world'] for r in sel))} | {pct(t, 0.5):.1f} | {pct(t, 0.95):.1f} | {max(t):.1f} | {max(r['first'] for r in sel):.1f} |")
    w("")

rows = load("runs")
rows_budget = {(r["world"], r["seed"]): r for r in load("runs-budget")}
n = len(rows)
k = sum(r["success"] for r in rows)
out = []
w = out.append
w(f"# BARN: the closed loop on {len(set(r['world'] for r in rows))} BARN worlds")
w("")
w(f"Generated by `scripts/barn.sh` at `{rev}` ({seeds} seed(s) per world and configuration, {jobs} runs at a time, {wall} s wall for both configurations).")
w(f"Machine load before: `{up0.strip()}`; after: `{up1.strip()}`. Timings are wall-clock per plan and")
w("depend on the load: rerun the script on a quiet machine before comparing them with a target.")
w("")
w("Setup: `slap import gazebo` on each world (every cylinder a circumscribed octagon), point")
w("robot of body radius 0.25 m, `u_max` 1 m/s, dt 0.2 s, the challenge's start (−2.25, 3) and")
w("goal (−2.25, 13) with the challenge's 1 m tolerance as the goal region (`--goal-radius 1.0`;")
w("the goal probability threshold stays 0.9), landmarks at (0.5, 3), (0.5, 8) and (0.5, 13)")
w("beside the field (level with the start, the field's middle and the goal), every other key at")
w("the import defaults (`docs/scenario-format.md`, `slap import`; the barrier `M = 10`,")
w("`axis_weight = 0.01`, `reach = 0.5` m). Each world runs twice, same seed: as imported, with")
w(f"no time budget (bit-reproducible), and with `planner.time_budget_ms = {budget}` (the deadline")
w("a control loop sets; a plan cut by it depends on the machine's speed).")
w("")
w("## Without a time budget")
w("")
report(rows, w)
w(f"## With a time budget of {budget} ms")
w("")
report(list(rows_budget.values()), w)
w("## Per world")
w("")
w("Without a budget; the last two columns are the same world with the budget.")
w("")
w("| world | seed | obstacles | success | challenge | collisions | steps | time (s) | reference (m) | first plan (ms) | replan p95 (ms) | stop | with budget: success | replan max (ms) |")
w("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in sorted(rows, key=lambda r: (r["world"], r["seed"])):
    b = rows_budget.get((r["world"], r["seed"]))
    bs = (str(b["success"]), f"{max(b['replan']):.0f}" if b and b["replan"] else "–") if b else ("–", "–")
    w(f"| {r['world']} | {r['seed']} | {r['obstacles']} | {r['success']} | {r['challenge']} | {r['collisions']} | {r['steps']} | {r['time']:.1f} | {r['ref']:.2f} | {r['first']:.0f} | {pct(r['replan'], 0.95):.0f} | {r['stop']} | {bs[0]} | {bs[1]} |")
w("")
w("## Pictures")
w("")
for name in ["world_0", "world_145", "world_295"]:
    if os.path.exists(os.path.join("docs", "barn", f"{name}.png")):
        w(f"![{name}](barn/{name}.png)")
# The hand-written reading of these numbers, kept beside the pictures and appended as it is.
reading = os.path.join("docs", "barn", "reading.md")
if os.path.exists(reading):
    w("")
    w(open(reading).read().rstrip())
open(os.path.join("docs", "barn.md"), "w").write("\n".join(out) + "\n")
print(f"docs/barn.md: {n} runs, {k} collision-free successes")
PY
