#!/usr/bin/env python3
"""Paired table of the ambiguous-sensing measurement (scripts/ambiguous.sh).

    scripts/ambiguous_table.py DIR SCENARIO REFERENCE PLANNER...

reads DIR/<planner>/runs.jsonl or runs.jsonl.gz (as `slap mc` writes it) for each planner and prints one
markdown section: per planner collision-free success (Wilson 95 %), collisions, stop reasons,
estimation error, disambiguation, steps; against REFERENCE on the seeds both ran (same index,
same seed): successes only one of them had and the exact two-sided McNemar p-value
(min(1, 2 P[B <= min(b, c)]), B ~ Bin(b + c, 1/2), as `slap compare`), and the mean paired
difference of the estimation error with its Student-t 95 % interval; and how the runs that
were not collision-free successes ended (the failure breakdown of docs/results/discussion.md).
"""
import gzip
import json
import math
import sys
from collections import Counter
from pathlib import Path


def load(path):
    runs = {}
    path = Path(path)
    if not path.exists():
        path = path.with_name(path.name + ".gz")
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    for line in text.splitlines():
        if line.strip():
            r = json.loads(line)
            runs[r["index"]] = r
    return runs


def wilson(k, n, z=1.959964):
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def mcnemar(b, c):
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 10: 2.228, 20: 2.086, 30: 2.042,
        50: 2.009, 100: 1.984, 200: 1.972}


def t975(df):
    keys = sorted(T975)
    for k in keys:
        if df <= k:
            return T975[k]
    return 1.96


def mean_ci(xs):
    n = len(xs)
    if n == 0:
        return (math.nan, math.nan, math.nan)
    m = sum(xs) / n
    if n == 1:
        return (m, math.nan, math.nan)
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    h = t975(n - 1) * s / math.sqrt(n)
    return (m, m - h, m + h)


def ok(r):
    s = r["summary"]
    return bool(s["success"]) and s["collisions"] == 0


def main():
    d, scenario, ref, planners = Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
    data = {p: load(d / p / "runs.jsonl") for p in [ref] + [p for p in planners if p != ref]}
    print(f"## {scenario}\n")
    print("| planner | runs | collision-free success [Wilson 95%] | collisions | stopped by goal test / max steps / other | estimation error [m], mean [95% t] | disambiguated (step median) | steps, mean |")
    print("|---|---|---|---|---|---|---|---|")
    for p, runs in data.items():
        rs = list(runs.values())
        n = len(rs)
        k = sum(ok(r) for r in rs)
        lo, hi = wilson(k, n)
        col = sum(r["summary"]["collisions"] > 0 for r in rs)
        stops = Counter(r["summary"]["stop_reason"]["kind"] for r in rs)
        goal = stops.get("goal_probability_reached", 0)
        maxs = stops.get("max_steps", 0)
        other = n - goal - maxs
        err = mean_ci([r["summary"]["estimation_error"] for r in rs
                       if r["summary"]["estimation_error"] is not None])
        dis = sorted(r["summary"]["disambiguation_step"] for r in rs
                     if r["summary"].get("disambiguation_step") is not None)
        med = dis[len(dis) // 2] if dis else None
        steps = sum(r["summary"]["steps"] for r in rs) / max(1, n)
        print(f"| {p} | {n} | {k}/{n} = {k / max(1, n):.3f} [{lo:.3f}, {hi:.3f}] | {col}/{n} | "
              f"{goal} / {maxs} / {other} | {err[0]:.4f} [{err[1]:.4f}, {err[2]:.4f}] | "
              f"{len(dis)}/{n} ({med if med is not None else '–'}) | {steps:.1f} |")
    print(f"\nPaired against `{ref}` on the seeds both ran (same run index, same seed):\n")
    print(f"| planner | paired runs | successes only this / only {ref} | McNemar p (exact) | Δ estimation error vs {ref} [m], mean [95% t] |")
    print("|---|---|---|---|---|")
    for p, runs in data.items():
        if p == ref:
            continue
        common = sorted(set(runs) & set(data[ref]))
        b = sum(ok(runs[i]) and not ok(data[ref][i]) for i in common)
        c = sum(ok(data[ref][i]) and not ok(runs[i]) for i in common)
        diffs = [runs[i]["summary"]["estimation_error"] - data[ref][i]["summary"]["estimation_error"]
                 for i in common
                 if runs[i]["summary"]["estimation_error"] is not None
                 and data[ref][i]["summary"]["estimation_error"] is not None]
        m = mean_ci(diffs)
        pv = mcnemar(b, c)
        print(f"| {p} | {len(common)} | {b} / {c} | {pv:.3g} | {m[0]:+.4f} [{m[1]:+.4f}, {m[2]:+.4f}] |")
    print("\nHow the runs that were not collision-free successes ended (\"confident and wrong\": the"
          " goal test passed on the belief, the true position outside the goal region; \"wrong"
          " place\": estimation error at the end above 0.5 m):\n")
    print("| planner | failures | collided | confident and wrong | wrong place at the end | ran to max_steps | stuck / other stop |")
    print("|---|---|---|---|---|---|---|")
    for p, runs in data.items():
        fs = [r["summary"] for r in runs.values() if not ok(r)]
        col = sum(s["collisions"] > 0 for s in fs)
        cw = sum(bool(s.get("believed_reached")) and not s.get("reached_goal") for s in fs)
        wp = sum((s["estimation_error"] or 0) > 0.5 for s in fs)
        ms = sum(s["stop_reason"]["kind"] == "max_steps" for s in fs)
        ot = sum(s["stop_reason"]["kind"] not in ("max_steps", "goal_probability_reached") for s in fs)
        print(f"| {p} | {len(fs)} | {col} | {cw} | {wp} | {ms} | {ot} |")
    print()


if __name__ == "__main__":
    main()
