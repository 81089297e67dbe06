#!/usr/bin/env python3
"""Replan statistics of the shipped scenarios (docs/performance.md, "Replans").

Runs `slap run SCENARIO --seed S` for every `scenarios/*.toml` and seeds 1..N, reads each
run.json and aggregates, per scenario, every planned step (the first plan included):
wall-clock plan time (median, p95 nearest rank, max, first plan's max), Newton iterations of
the chosen candidate (mean, p95, max, total), plan statuses, budget overruns, successes and
collisions. run.json records each plan's wall-clock `plan_time_ms` (measured from the same
start as its deadline) and, with a budget, its `budget_overrun_ms` (time past the deadline at
return): a plan overruns when that is positive (for older records: when `plan_time_ms`
exceeds the scenario's `planner.time_budget_ms`; none by default: no overrun is counted);
"beyond jitter" counts overruns larger than --jitter ms (default 1).
The load average (`os.getloadavg`) is printed before and after: every number is wall clock.

Usage: scripts/replans.py [--seeds N] [--bin target/release/slap] [--json OUT] [--markdown]
                          [--no-budget | --budget-fraction F] [--jitter MS] [SCENARIO.toml ...]

--no-budget runs copies of the scenarios with `planner.time_budget_ms = inf`: the solver's
work (iterations) is then deterministic and independent of the machine's speed and load.
--budget-fraction F runs copies with `planner.time_budget_ms = F·dt` (in ms; 0.25 is
`planner::TIME_BUDGET_FRACTION`, the real-time set-up of docs/realtime.md).
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib


def nearest_rank(sorted_values, q):
    if not sorted_values:
        return float("nan")
    rank = min(len(sorted_values), max(1, math.ceil(q * len(sorted_values))))
    return sorted_values[rank - 1]


def median(sorted_values):
    n = len(sorted_values)
    if n == 0:
        return float("nan")
    return sorted_values[n // 2] if n % 2 else 0.5 * (sorted_values[n // 2 - 1] + sorted_values[n // 2])


def without_budget(path, tmp, value="inf"):
    """A copy of the scenario file with `time_budget_ms = value` in its [planner] table."""
    with open(path) as f:
        lines = f.read().split("\n")
    out = []
    for line in lines:
        out.append(line)
        if line.strip() == "[planner]":
            out.append(f"time_budget_ms = {value}")
    # A directory of its own: two scenarios of one name (from different directories) must not
    # overwrite each other's copy; the copy keeps the name the table reports.
    copy = os.path.join(tempfile.mkdtemp(dir=tmp), os.path.basename(path))
    with open(copy, "w") as f:
        f.write("\n".join(out))
    return copy


def budget_ms(path):
    """The scenario's plan budget (ms), `inf` for none (`scenario::validate`'s default)."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    b = doc.get("planner", {}).get("time_budget_ms")
    return math.inf if b is None else float(b)


def scenario_stats(binary, path, seeds, tmp, jitter):
    name = os.path.splitext(os.path.basename(path))[0]
    budget = budget_ms(path)
    beyond = 0
    times, firsts, iters, statuses = [], [], [], {}
    overruns, over_by, successes, collisions, runs = 0, [], 0, 0, 0
    for seed in range(1, seeds + 1):
        out = os.path.join(tmp, f"{name}-{seed}")
        subprocess.run([binary, "run", path, "--seed", str(seed), "--out", out, "--force"],
                       check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "run.json")) as f:
            run = json.load(f)
        runs += 1
        successes += bool(run["summary"]["success"])
        collisions += run["summary"]["collisions"]
        first = True
        for step in run["steps"]:
            plan = step.get("plan")
            if not plan:
                continue
            times.append(plan["plan_time_ms"])
            if first:
                firsts.append(plan["plan_time_ms"])
                first = False
            if plan.get("iterations") is not None:
                iters.append(plan["iterations"])
            statuses[plan["status"]] = statuses.get(plan["status"], 0) + 1
            # The planner's own measure of lateness when run.json has it (since 5c7dc36),
            # else the plan time against the budget.
            over = plan.get("budget_overrun_ms", plan["plan_time_ms"] - budget)
            if over > 0:
                overruns += 1
                over_by.append(over)
                beyond += over > jitter
    times.sort()
    iters_sorted = sorted(iters)
    return {
        "scenario": name,
        "runs": runs,
        "successes": successes,
        "collisions": collisions,
        "plans": len(times),
        "plan_ms_median": median(times),
        "plan_ms_p95": nearest_rank(times, 0.95),
        "plan_ms_max": times[-1] if times else float("nan"),
        "first_plan_ms_max": max(firsts) if firsts else float("nan"),
        "iterations_mean": sum(iters) / len(iters) if iters else float("nan"),
        "iterations_p95": nearest_rank(iters_sorted, 0.95),
        "iterations_max": iters_sorted[-1] if iters_sorted else 0,
        "iterations_total": sum(iters),
        "statuses": statuses,
        "budget_ms": budget,
        "budget_overruns": overruns,
        "budget_overruns_beyond_jitter": beyond,
        "budget_overrun_ms_max": max(over_by) if over_by else 0.0,
    }


def markdown(rows):
    head = ("| scenario | runs (success, collisions) | plans | plan median [ms] | p95 [ms] | max [ms] "
            "| first plan max [ms] | iterations mean / p95 / max (total) | budget [ms] "
            "| overruns (> jitter), max over [ms] | statuses |")
    lines = [head, "|---|---|---:|---:|---:|---:|---:|---|---:|---|---|"]
    for r in rows:
        st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
        lines.append(
            f"| {r['scenario']} | {r['runs']} ({r['successes']}, {r['collisions']}) | {r['plans']} "
            f"| {r['plan_ms_median']:.2f} | {r['plan_ms_p95']:.2f} | {r['plan_ms_max']:.1f} "
            f"| {r['first_plan_ms_max']:.1f} "
            f"| {r['iterations_mean']:.1f} / {r['iterations_p95']} / {r['iterations_max']} ({r['iterations_total']}) "
            f"| {r['budget_ms']:g} | {r['budget_overruns']} ({r['budget_overruns_beyond_jitter']}), "
            f"{r['budget_overrun_ms_max']:.2f} | {st} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--bin", default="target/release/slap")
    ap.add_argument("--json")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--no-budget", action="store_true")
    ap.add_argument("--budget-fraction", type=float)
    ap.add_argument("--jitter", type=float, default=1.0)
    ap.add_argument("scenarios", nargs="*")
    a = ap.parse_args()
    paths = a.scenarios or sorted(glob.glob("scenarios/*.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        if a.no_budget:
            paths = [without_budget(p, tmp) for p in paths]
        elif a.budget_fraction is not None:
            def with_fraction(p):
                with open(p, "rb") as f:
                    dt = tomllib.load(f)["dt"]
                return without_budget(p, tmp, repr(a.budget_fraction * dt * 1e3))
            paths = [with_fraction(p) for p in paths]
        load0 = os.getloadavg()
        rows = [scenario_stats(a.bin, p, a.seeds, tmp, a.jitter) for p in paths]
        load1 = os.getloadavg()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: load average before "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} "
          f"{load1[2]:.2f}; {os.cpu_count()} CPUs; seeds 1-{a.seeds}", file=sys.stderr)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    if a.markdown:
        print(markdown(rows))
    else:
        for r in rows:
            print(json.dumps(r))


if __name__ == "__main__":
    sys.exit(main())
