#!/usr/bin/env python3
"""Helper of scripts/robustness.sh (standard library only).

    robustness.py extract RUN_DIR SCENARIO.toml MANIFEST.json RUN_SEED WALL_S CPU_S EXIT_CODE
        one JSON line (a run's record for the report) on stdout; RUN_DIR/run.json may be
        missing (the run timed out or failed to start)
    robustness.py report --a DIR [--b DIR] --out FILE
        docs/robustness.md from the records of one or two result directories (before/after)

Every number of the report comes from the run records `slap run` writes (run.json,
docs/output-format.md) and the manifests `slap gen` writes; the rules that classify a
failure are in `classify` and are quoted in the report.
"""

import argparse
import heapq
import json
import math
import os
import re
import sys

from ambiguous_table import mcnemar as sign_test  # the exact two-sided McNemar test

# ---------------------------------------------------------------------------------------
# Where run.json keeps things (docs/output-format.md). Field names of the summary may be
# renamed: this table is the one place to update, each entry a list of paths tried in order.
FIELDS = {
    "success": [("summary", "success")],
    "stop": [("summary", "stop_reason", "kind"), ("summary", "stop_reason")],
    "steps": [("summary", "steps")],
    "collisions": [("summary", "collisions"), ("summary", "collision_steps")],
    "final_in_goal": [("summary", "reached_goal"), ("summary", "final_in_goal")],
    "final_goal_probability": [("summary", "final_goal_probability")],
    "final_error": [("summary", "estimation_error"), ("summary", "final_error")],
    "stop_message": [("summary", "stop_reason", "message")],
    "stop_reason_text": [("summary", "stop_reason", "reason")],
    "dt": [("dt",)],
    "steps_list": [("steps",)],
    "ellipses": [("world", "barrier_ellipses")],
    "world_obstacles": [("world", "obstacles")],
    "landmarks": [("world", "landmarks")],
    "goal": [("world", "goal")],
    "goal_radius": [("world", "goal_radius")],
    "warnings": [("warnings",)],
}
STEP = {
    "collision": ("collision",),
    "true": ("true_state",),
    "estimate": ("estimate",),
    "plan_time": ("plan", "plan_time_ms"),
    "events": ("events",),
    "goal_probability": ("goal_probability",),
    "control": ("control",),
    "obstacles": ("obstacles",),
    "position_variance": ("position_variance",),
}
# Event texts (docs/output-format.md, steps[].events) the classification looks for.
EVENT_NO_PLAN = "no collision-free plan"
EVENT_PLANNER_FAILED = "planner failed"
# The warning of `slap check` about a goal barely within reach (src/scenario/warnings.rs).
WARN_BARELY_KEY = "goal.probability"
WARN_BARELY_TEXT = "barely within reach"
STOP_GOAL = "goal_probability_reached"
STOP_MAX = "max_steps"


def path(doc, keys):
    for k in keys:
        if isinstance(doc, dict) and k in doc:
            doc = doc[k]
        else:
            return None
    return doc


def get(doc, name):
    for p in FIELDS[name]:
        v = path(doc, p)
        if v is not None:
            return v.get("kind") if isinstance(v, dict) and name == "stop" else v
    return None


def step(s, name):
    return path(s, STEP[name])


# ---------------------------------------------------------------------------------------
# Geometry on the records.

def ellipse_value(e, p):
    c, m = e["center"], e["p"]
    dx, dy = p[0] - c[0], p[1] - c[1]
    return dx * (m[0][0] * dx + m[0][1] * dy) + dy * (m[1][0] * dx + m[1][1] * dy)


def inside_any(ellipses, p):
    return any(ellipse_value(e, p) <= 1.0 for e in ellipses)


def seg_dist(p, a, b):
    ab = (b[0] - a[0], b[1] - a[1])
    l2 = ab[0] ** 2 + ab[1] ** 2
    t = 0.0 if l2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2))
    return math.hypot(p[0] - a[0] - t * ab[0], p[1] - a[1] - t * ab[1])


def contains(poly, p):
    inside = False
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        if (a[1] > p[1]) != (b[1] > p[1]):
            x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
            if p[0] < x:
                inside = not inside
    return inside


def poly_dist(poly, p):
    if not poly:
        return math.inf
    if contains(poly, p):
        return 0.0
    return min(seg_dist(p, poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly)))


def ellipse_path(ellipses, start, goal, extent, h=0.05):
    """Shortest 8-connected grid path (cell h) from start to goal outside every ellipse;
    None if there is none. Start and goal join free cells within 3h."""
    xs = [p[0] for p in extent] + [start[0], goal[0]]
    ys = [p[1] for p in extent] + [start[1], goal[1]]
    x0, y0 = min(xs) - 1.5, min(ys) - 1.5
    nx, ny = int((max(xs) + 1.5 - x0) / h) + 1, int((max(ys) + 1.5 - y0) / h) + 1
    free = bytearray(nx * ny)
    for j in range(ny):
        y = y0 + j * h
        for i in range(nx):
            free[j * nx + i] = 0 if inside_any(ellipses, (x0 + i * h, y)) else 1

    def near(p):
        ci, cj = round((p[0] - x0) / h), round((p[1] - y0) / h)
        for dj in range(-3, 4):
            for di in range(-3, 4):
                i, j = ci + di, cj + dj
                if 0 <= i < nx and 0 <= j < ny and free[j * nx + i]:
                    yield j * nx + i, math.hypot(x0 + i * h - p[0], y0 + j * h - p[1])

    dist = {}
    heap = []
    for k, d in near(start):
        if d < dist.get(k, math.inf):
            dist[k] = d
            heapq.heappush(heap, (d, k))
    targets = dict(near(goal))
    best = math.inf
    while heap:
        d, k = heapq.heappop(heap)
        if d > dist.get(k, math.inf) or d >= best:
            continue
        if k in targets:
            best = min(best, d + targets[k])
        i, j = k % nx, k // nx
        for di, dj, w in ((1, 0, h), (-1, 0, h), (0, 1, h), (0, -1, h), (1, 1, h * 1.41421356),
                          (1, -1, h * 1.41421356), (-1, 1, h * 1.41421356), (-1, -1, h * 1.41421356)):
            a, b = i + di, j + dj
            if 0 <= a < nx and 0 <= b < ny:
                n = b * nx + a
                if free[n] and d + w < dist.get(n, math.inf):
                    dist[n] = d + w
                    heapq.heappush(heap, (d + w, n))
    return None if best == math.inf else best


# ---------------------------------------------------------------------------------------
# extract: one run → one record.

def longest_true(flags):
    best = run = 0
    for f in flags:
        run = run + 1 if f else 0
        best = max(best, run)
    return best


def component_centres(spec):
    out = []
    for c in spec["belief"]["initial"]:
        if c.get("kind", "gaussian") == "uniform":
            out.append([(c["low"][0] + c["high"][0]) / 2, (c["low"][1] + c["high"][1]) / 2])
        else:
            out.append(c["mean"][:2])
    return out


def barely_within_reach(warnings):
    """Whether a run's `warnings` (run.json) include the one about a goal barely within
    reach."""
    return any(w.get("key") == WARN_BARELY_KEY and WARN_BARELY_TEXT in w.get("message", "")
               for w in warnings)


def extract(run_dir, scenario_file, manifest_file, run_seed, wall, cpu, rc):
    import tomllib  # Python 3.11; the report alone (and its tests) need none of it

    with open(scenario_file, "rb") as f:
        spec = tomllib.load(f)
    with open(manifest_file) as f:
        manifest = json.load(f)
    entry = next(e for e in manifest["scenarios"] if e["name"] == spec["name"])
    solv = entry["solvability"]
    rec = {
        "scenario": spec["name"],
        "family": manifest["family"],
        "gen_seed": manifest["seed"],
        "index": entry["index"],
        "run_seed": int(run_seed),
        "wall_s": float(wall),
        "cpu_s": float(cpu),
        "exit_code": int(rc),
        "solvable": solv["solvable"],
        "unsolvable_reasons": solv["reasons"],
        "path_length": solv["path_length"],
        "steps_at_full_speed": solv.get("steps_at_full_speed"),
        "goal_landmark_distance": solv["goal_landmark_distance"],
        "start_clearance": solv["start_clearance"],
        "goal_clearance": solv["goal_clearance"],
        "dt": spec["dt"],
        "max_steps": spec["max_steps"],
        "goal_probability_threshold": spec["goal"]["probability"],
        "components": len(spec["belief"]["initial"]),
        "horizon_mode": spec["planner"].get("horizon_mode", "shrinking"),
    }
    run_file = os.path.join(run_dir, "run.json")
    if not os.path.exists(run_file):
        rec.update({"record": False, "stop": "cpu_limit" if int(rc) in (137, 152) else "no_record",
                    "success_reported": False, "success": False, "collisions": 0,
                    "longest_contact": 0, "plan_times": []})
        rec["class"], rec["why"] = classify(rec)
        return rec
    with open(run_file) as f:
        doc = json.load(f)
    steps = get(doc, "steps_list") or []
    dt = get(doc, "dt") or spec["dt"]
    goal = (get(doc, "goal") or spec["goal"]["state"])[:2]
    goal_r = get(doc, "goal_radius") or spec["goal"]["radius"]
    ellipses = get(doc, "ellipses") or []
    world_obs = get(doc, "world_obstacles") or []
    landmarks = get(doc, "landmarks") or []
    flags = [bool(step(s, "collision")) for s in steps]
    est = [step(s, "estimate")[:2] for s in steps]
    true = [step(s, "true")[:2] for s in steps]
    plan_times = [step(s, "plan_time") for s in steps if step(s, "plan_time") is not None]
    horizons = [path(s, ("plan", "horizon")) for s in steps[-21:-1]]
    events = [step(s, "events") or [] for s in steps]
    stop = get(doc, "stop")
    collisions = get(doc, "collisions") or sum(flags)
    success_reported = bool(get(doc, "success"))
    final_in_goal = bool(get(doc, "final_in_goal"))
    centres = component_centres(spec)
    separation = min((math.dist(a, b) for i, a in enumerate(centres) for b in centres[i + 1:]),
                     default=None)
    tail = est[-10:]
    # The belief's calibration along the run: per step the goal probability against whether
    # the true robot is in the goal (10 bins of the probability; steps with p < 0.02 left
    # out), and the squared estimate error over the position variance (≈ 1 for a belief
    # whose spread matches its error; the estimate is the MAP, the variance about the mean).
    bins = [[0, 0.0, 0] for _ in range(10)]
    ratios = []
    for s, e, t in zip(steps, est, true):
        p = step(s, "goal_probability")
        if p is not None and p >= 0.02:
            b = bins[min(int(p * 10), 9)]
            b[0] += 1
            b[1] += p
            b[2] += int(math.dist(t, goal) <= goal_r)
        v = step(s, "position_variance")
        if v and v > 0:
            ratios.append(math.dist(t, e) ** 2 / v)
    rec.update({
        "record": True,
        "barely_within_reach": barely_within_reach(get(doc, "warnings") or []),
        "stop": stop,
        "stop_message": get(doc, "stop_message"),
        "stop_reason_text": get(doc, "stop_reason_text"),
        "steps": get(doc, "steps"),
        "success_reported": success_reported,
        "success": stop == STOP_GOAL and final_in_goal and collisions == 0,
        "final_in_goal": final_in_goal,
        "final_goal_probability": get(doc, "final_goal_probability"),
        "max_goal_probability": max((step(s, "goal_probability") or 0.0 for s in steps), default=0.0),
        "final_error": get(doc, "final_error"),
        "collisions": collisions,
        "longest_contact": longest_true(flags),
        "first_collision": flags.index(True) if any(flags) else None,
        "plan_times": plan_times,
        "plans_over_dt": sum(1 for t in plan_times if t > dt * 1000.0),
        "no_plan_steps": sum(1 for ev in events if any(EVENT_NO_PLAN in e for e in ev)),
        "planner_failed_steps": sum(1 for ev in events if any(EVENT_PLANNER_FAILED in e for e in ev)),
        "true_start_in_ellipse": bool(true) and inside_any(ellipses, true[0]),
        "estimate_start_in_ellipse": bool(est) and inside_any(ellipses, est[0]),
        "estimate_in_ellipse_steps": sum(1 for p in est if inside_any(ellipses, p)),
        "landmark_in_ellipse": any(inside_any(ellipses, l) for l in landmarks),
        "parked_at_goal": bool(tail) and all(math.dist(p, goal) <= 2 * goal_r for p in tail),
        "final_estimate_to_goal": math.dist(est[-1], goal) if est else None,
        "mode_separation": separation,
        "end_horizons": sorted({h for h in horizons if h is not None}),
        "end_no_plan_steps": sum(1 for ev in events[-21:-1] if any(EVENT_NO_PLAN in e for e in ev)),
        "ellipses": len(ellipses),
        "goal_calibration": bins,
        "error_variance_ratio": sum(ratios) / len(ratios) if ratios else None,
        # The mean is dominated by a collapsed cloud (variance 1e-28 m² on static-s1-001):
        # the median, and the steps whose error exceeds 3 standard deviations of the cloud.
        "error_variance_ratio_median": sorted(ratios)[len(ratios) // 2] if ratios else None,
        "overconfident_steps": sum(1 for q in ratios if q > 9.0),
    })
    k = rec["first_collision"]
    if k is not None:
        rec["error_at_collision"] = math.dist(est[k], true[k])
        rec["estimate_in_ellipse_at_collision"] = inside_any(ellipses, est[k])
        polys = step(steps[k], "obstacles") or [o.get("polygon", []) for o in world_obs]
        if polys:
            nearest = min(range(len(polys)), key=lambda i: poly_dist(polys[i], true[k]))
            o = world_obs[nearest] if nearest < len(world_obs) else {}
            moving = (o.get("motion") or {}).get("kind", "static") != "static" or (o.get("appears_at") or 0) > 0
            rec["collided_with"] = o.get("name", str(nearest))
            rec["collided_with_mover"] = moving
    if not rec["success"] and collisions == 0 and ellipses and rec["solvable"]:
        extent = [p for e in ellipses for p in [e["center"]]] + landmarks + [goal, true[0]]
        length = ellipse_path(ellipses, true[0], goal, extent)
        rec["ellipse_path_length"] = length
    rec["class"], rec["why"] = classify(rec)
    return rec


# ---------------------------------------------------------------------------------------
# The failure classes of issue 13 and the rules that assign them (quoted in the report).

CLASSES = [
    ("parks", "parks below the goal probability"),
    ("parks_named", "parks below the goal probability, named (`goal_uncertain`)"),
    ("stuck_named", "cannot go on, named (`stuck`)"),
    ("wrong_mode", "wrong prior mode into an obstacle"),
    ("start_in_ellipse", "start inside a barrier ellipse"),
    ("grazing", "grazing collision from estimate error"),
    ("ellipse_swallows", "ellipse swallows free space"),
    ("never_arrives", "never arrives (arrival deferred by the horizon)"),
    ("unsolvable", "unsolvable"),
    ("mover", "collision with a moving obstacle"),
    ("in_ellipse", "collision with the estimate inside an ellipse"),
    ("goal_test_outside", "goal test passed outside the goal"),
    ("out_of_steps", "runs out of `max_steps` short of the goal"),
    ("planner_error", "planner error"),
    ("other", "other"),
]

RULES = """Rules, applied in this order to every run that is not a collision-free success
(a success: stopped by the goal test, the true final position in the goal region, and no
step in contact):

1. **unsolvable** — the manifest's `solvability.solvable` is false (no path for the body on
   the true polygons from the start or a prior mode, the path does not fit in `max_steps`,
   nothing to localise with, a goal probability out of the sensor's reach, or a mover
   holds the goal).
2. **start inside a barrier ellipse** — the true start or the first estimate lies inside a
   map barrier ellipse of `run.json` (`world.barrier_ellipses`).
3. With a collision, at the first step in contact: **collision with a moving obstacle** if
   the nearest true polygon moves or appears; **wrong prior mode into an obstacle** if the
   prior has ≥ 2 components and the estimate is off the truth by ≥ max(0.2 m, half the
   smallest distance between component centres); **grazing collision from estimate error**
   if the estimate is outside every ellipse; else **collision with the estimate inside an
   ellipse**.
4. Without a collision: **parks below the goal probability, named** if the run stopped
   with the verdict `goal_uncertain`; **cannot go on, named** if it stopped with the
   verdict `stuck` (no collision-free plan for `planner.max_held_steps` steps in a world
   that cannot change, or the cloud guard turned the robot back for twice as many steps
   without progress: a belief too wide to move on safely); **parks below the goal
   probability** if the run ended at `max_steps` with the estimate within 2 goal radii of
   the goal for its last 10 steps;
   **ellipse swallows free space** if no grid path (5 cm) from the true start to the goal
   avoids the map barrier ellipses although the true polygons leave one, or it is more than
   1.5 times the manifest's path length (`solvability.path_length`); **never arrives
   (arrival deferred by the horizon)** if it ended at `max_steps` elsewhere, with a plan on
   most of its last 20 steps and one horizon on all of them (receding, or shrinking at its
   floor `min_horizon`: every plan reaches the goal in K steps and its first control
   lingers, SPEC §5's "arrival time imposed"; not one of the issue's five classes, it is its
   last paragraph); **goal test passed outside the goal** if the goal test stopped it with
   the true robot outside the goal region (the belief certified a goal the robot was not in:
   overconfident); **runs out of `max_steps` short of the goal** if it ended at `max_steps`
   elsewhere (with the steps a full-speed drive along the shortest way needs, and the steps
   without a collision-free plan); **planner error** if the planner returned an error; else **other**
   with the stop reason (no run record, the suite's CPU limit)."""


def stuck_why(reason):
    """The `stuck` verdict in a few words: the cloud guard's (the belief's spread and the
    distance still to go, from its reason) or the reason's first clause."""
    if reason.startswith("the cloud guard"):
        sigma = re.search(r"σ = ([0-9.]+) m", reason)
        away = re.search(r"\(([0-9.]+) m away\)", reason)
        if sigma and away:
            return f"the cloud guard: belief σ = {sigma[1]} m too wide to go on, {away[1]} m to go"
        return "the cloud guard: belief too wide to go on"
    return reason.split(":")[0][:100] or "stuck"


def classify(r):
    if r["success"]:
        return None, None
    if not r["solvable"]:
        return "unsolvable", "; ".join(r["unsolvable_reasons"])
    if not r["record"]:
        return "other", f"no run record ({r['stop']})"
    if r["true_start_in_ellipse"] or r["estimate_start_in_ellipse"]:
        who = "true start" if r["true_start_in_ellipse"] else "first estimate"
        return "start_in_ellipse", f"{who} inside an ellipse"
    if r["collisions"]:
        err = r.get("error_at_collision", 0.0)
        if r.get("collided_with_mover"):
            return "mover", f"moving obstacle {r.get('collided_with')}"
        sep = r["mode_separation"]
        if r["components"] >= 2 and sep is not None and err >= max(0.2, 0.5 * sep):
            return "wrong_mode", f"estimate {err:.2f} m off, modes {sep:.2f} m apart"
        if not r.get("estimate_in_ellipse_at_collision"):
            return "grazing", f"estimate {err:.2f} m off, outside every ellipse"
        return "in_ellipse", f"estimate inside an ellipse at the collision ({err:.2f} m off)"
    if r["stop"] == "goal_uncertain":
        return "parks_named", (f"goal probability {r['final_goal_probability']:.2f} < "
                               f"{r['goal_probability_threshold']}; goal {r['goal_landmark_distance'] or math.inf:.1f} m from a landmark")
    if r["stop"] == "stuck":
        return "stuck_named", stuck_why(r.get("stop_reason_text") or "")
    if r["stop"] == STOP_MAX and r["parked_at_goal"]:
        return "parks", (f"goal probability {r['final_goal_probability']:.2f} < "
                         f"{r['goal_probability_threshold']}; goal {r['goal_landmark_distance'] or math.inf:.1f} m from a landmark")
    length = r.get("ellipse_path_length", "absent")
    if length is None or (isinstance(length, float) and r["path_length"] and length > 1.5 * r["path_length"]):
        text = "no path around the ellipses" if length is None else f"path around the ellipses {length:.1f} m vs {r['path_length']:.1f} m"
        return "ellipse_swallows", text
    if r["stop"] == STOP_GOAL:
        return "goal_test_outside", (f"stopped by the goal test {r['final_error']:.2f} m off, outside the goal "
                                     f"(goal probability {r['final_goal_probability']:.2f})")
    if r["stop"] == STOP_MAX:
        away = f"{r['final_estimate_to_goal']:.2f} m from the goal"
        if r["end_no_plan_steps"] <= 10 and len(r["end_horizons"]) == 1:
            return "never_arrives", f"{away}, {r['horizon_mode']} horizon {r['end_horizons'][0]} at the end"
        need = r.get("steps_at_full_speed")
        way = f"; the shortest way takes {need} of the {r['max_steps']} steps at full speed" if need else ""
        return "out_of_steps", f"{away}, no collision-free plan on {r['no_plan_steps']} of {r['steps']} steps{way}"
    if r["stop"] == "planner_error":
        return "planner_error", f"planner_error: {r.get('stop_message')}"
    return "other", str(r["stop"])


# ---------------------------------------------------------------------------------------
# report

Z = 1.959964
# Text after this line in the report is written by hand and kept when it is regenerated.
NOTES = "<!-- notes -->"


def wilson(k, n):
    if n == 0:
        return None
    p = k / n
    d = 1 + Z * Z / n
    c = (p + Z * Z / (2 * n)) / d
    h = Z / d * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return max(0.0, c - h), min(1.0, c + h)


def rate(k, n):
    w = wilson(k, n)
    if w is None:
        return "–"
    return f"{k}/{n} = {k / n:.2f} [{w[0]:.2f}, {w[1]:.2f}]"


def nearest_rank(values, q):
    if not values:
        return None
    v = sorted(values)
    return v[max(0, math.ceil(q * len(v)) - 1)]


def load(dir_):
    with open(os.path.join(dir_, "records.jsonl")) as f:
        recs = [json.loads(l) for l in f if l.strip()]
    meta = {}
    if os.path.exists(os.path.join(dir_, "meta.json")):
        with open(os.path.join(dir_, "meta.json")) as f:
            meta = json.load(f)
    manifests = {}
    for r in recs:
        # Records made before a field was recorded get it from the suite's manifests.
        if "steps_at_full_speed" not in r and meta.get("suite"):
            key = (r["family"], r["gen_seed"])
            if key not in manifests:
                path = os.path.join(meta["suite"], r["family"], f"s{r['gen_seed']}", "manifest.json")
                manifests[key] = {}
                if os.path.exists(path):
                    with open(path) as f:
                        manifests[key] = {e["name"]: e for e in json.load(f)["scenarios"]}
            entry = manifests[key].get(r["scenario"])
            if entry:
                r["steps_at_full_speed"] = entry["solvability"].get("steps_at_full_speed")
        # the rules of this script, not of the one that extracted the record
        r["class"], r["why"] = classify(r)
    return recs, meta


def families_of(recs):
    order = ["convex", "convex-far-landmarks", "static", "walls", "clutter", "dynamic",
             "two-mode", "lu-shapes", "near-obstacles"]
    seen = {r["family"] for r in recs}
    return [f for f in order if f in seen] + sorted(seen - set(order))


def family_stats(recs):
    solv = [r for r in recs if r["solvable"]]
    times = [t for r in recs for t in r.get("plan_times", [])]
    stops = {}
    for r in recs:
        stops[r["stop"]] = stops.get(r["stop"], 0) + 1
    classes = {}
    for r in recs:
        if r["class"]:
            classes[r["class"]] = classes.get(r["class"], 0) + 1
    return {
        "scenarios": len({r["scenario"] for r in recs}),
        "solvable_scenarios": len({r["scenario"] for r in solv}),
        "runs": len(recs),
        "success": sum(r["success"] for r in recs),
        "success_solvable": sum(r["success"] for r in solv),
        "runs_solvable": len(solv),
        "reported_success": sum(r["success_reported"] for r in recs),
        "reported_with_collision": sum(r["success_reported"] and r["collisions"] > 0 for r in recs),
        "collision_runs": sum(r["collisions"] > 0 for r in recs),
        "longest_contact": max((r["longest_contact"] for r in recs), default=0),
        "contact_over_3": sum(r["longest_contact"] > 3 for r in recs),
        "parked": sum(r["stop"] == STOP_MAX and r.get("parked_at_goal", False) for r in recs),
        "stops": stops,
        "classes": classes,
        "plans": len(times),
        "p50": nearest_rank(times, 0.5),
        "p95": nearest_rank(times, 0.95),
        "max": max(times, default=None),
        "over_dt": sum(r.get("plans_over_dt", 0) for r in recs),
        "cpu_limited": sum(r["stop"] == "cpu_limit" for r in recs),
        "wall_s": sum(r["wall_s"] for r in recs),
        "cpu_s": sum(r.get("cpu_s", 0.0) for r in recs),
    }


def family_rows(stats, fams):
    """`(row name, stats)` for each family of `fams` that has stats, then the total ("all",
    in bold)."""
    for f in fams + ["all"]:
        if stats.get(f) is not None:
            yield (f if f != "all" else "**all**"), stats[f]


def paired_stats(recs_a, recs_b):
    """Per family and over all, the runs of solvable scenarios present in both labels
    (matched by scenario and run seed): counts of both succeeding, both failing, won (only
    the second succeeds) and lost (only the first), and the sign test of won against lost."""
    b = {(r["scenario"], r["run_seed"]): r for r in recs_b}
    out = {}
    for r in recs_a:
        other = b.get((r["scenario"], r["run_seed"]))
        if other is None or not r["solvable"]:
            continue
        for key in (r["family"], "all"):
            s = out.setdefault(key, {"runs": 0, "both": 0, "neither": 0, "won": 0, "lost": 0})
            s["runs"] += 1
            if r["success"] and other["success"]:
                s["both"] += 1
            elif r["success"]:
                s["lost"] += 1
            elif other["success"]:
                s["won"] += 1
            else:
                s["neither"] += 1
    for s in out.values():
        s["p"] = sign_test(s["won"], s["lost"])
    return out


def paired(w, data, labels, fams):
    """The paired table of two labels: which runs changed outcome, and whether the change is
    more than the coin flips of runs that succeed on one seed of a scenario and fail on
    another would give."""
    (a, _), (b, _) = data
    stats = paired_stats(a, b)
    w(f"## Paired: {labels[0]} against {labels[1]}")
    w("")
    w(f"The runs of solvable scenarios in both, matched by scenario and run seed: *won* succeeds")
    w(f"only with {labels[1]}, *lost* only with {labels[0]}. *p* is the two-sided exact sign test")
    w("(McNemar) of won against lost, as if every changed run were an independent fair coin; runs")
    w("of one scenario are not independent, so it overstates the evidence. A change of a few")
    w("runs either way with p well above 0.05 is no evidence of an effect.")
    w("")
    w("| family | runs | both succeed | neither | won | lost | p |")
    w("|---|---|---|---|---|---|---|")
    for name, s in family_rows(stats, fams):
        w(f"| {name} | {s['runs']} | {s['both']} | {s['neither']} | {s['won']} | {s['lost']} | {s['p']:.2f} |")
    w("")


def warned_stats(recs):
    """Per family and over all, the runs of solvable scenarios whose record says whether
    `slap check` warns that the goal is barely within reach: (runs, successes) not warned
    and warned. Records made before the field was recorded are left out."""
    out = {}
    for r in recs:
        if not r["solvable"] or "barely_within_reach" not in r:
            continue
        for key in (r["family"], "all"):
            s = out.setdefault(key, [0, 0, 0, 0])
            i = 2 if r["barely_within_reach"] else 0
            s[i] += 1
            s[i + 1] += bool(r["success"])
    return out


def warned(w, label, recs, fams):
    """The table of `warned_stats` for one label (nothing when its records lack the field)."""
    stats = warned_stats(recs)
    if not stats:
        return
    w(f"### {label}: goals barely within reach")
    w("")
    w("Success on the runs of solvable scenarios that `slap check` does not warn about and on")
    w("those it warns are barely within reach (`goal.probability`: the certainty bound of")
    w("`src/scenario/certify.rs` leaves a miss chance of at least 30 % of the one allowed;")
    w("`docs/scenario-format.md`).")
    w("")
    w("| family | not warned | warned |")
    w("|---|---|---|")
    for name, s in family_rows(stats, fams):
        w(f"| {name} | {rate(s[1], s[0])} | {rate(s[3], s[2])} |")
    w("")


def ms(v):
    return "–" if v is None else (f"{v:.1f}" if v < 100 else f"{v:.0f}")


def report(dirs, labels, out):
    data = [load(d) for d in dirs]
    fams = families_of([r for recs, _ in data for r in recs])
    lines = []
    w = lines.append
    w("# Robustness on generated scenarios (issue 13)")
    w("")
    w("Do not edit by hand: `scripts/robustness.sh` writes this page (its header says how to")
    w("rerun it). The suite is generated by `slap gen` (`src/scenario/generate/`): per family")
    w("several generator seeds, each a fixed list of scenarios drawn as a new user would write")
    w("them; every scenario is run closed-loop with a few run seeds (`slap run --seed`).")
    w("A **success** is collision-free: stopped by the goal test with the true final position in")
    w("the goal region *and* no step in contact (`summary.success` requires no collision since")
    w("issue 11; the column *reported* shows it). Intervals are Wilson 95 % over runs (runs of")
    w("one scenario with different seeds are not independent, so they are optimistic).")
    w("*Solvable* scenarios are those the generator's test (`solvable.rs`: a path for the body")
    w("on the true polygons from the start and every prior mode, within `max_steps`, something")
    w("to localise with, a goal probability within an optimistic bound of the sensor's reach,")
    w("a goal not held by a mover) accepts; its path conditions are sufficient and its")
    w("information conditions optimistic, so a failure on a solvable scenario is counted as a")
    w("failure of the loop (the test can overstate the loop's failures, never hide one).")
    w("")
    for (recs, meta), label in zip(data, labels):
        w(f"**{label}**: {describe(meta, recs)}")
        w("")
    w("## Collision-free success per family")
    w("")
    head = "| family | scenarios (solvable) | runs |"
    sep = "|---|---|---|"
    for label in labels:
        head += f" success, solvable: {label} | success, all: {label} |"
        sep += "---|---|"
    w(head)
    w(sep)
    stats = [{f: family_stats([r for r in recs if r["family"] == f]) for f in fams} for recs, _ in data]
    totals = [family_stats(recs) for recs, _ in data]
    for f in fams + ["all"]:
        s0 = stats[0].get(f) or totals[0]
        row = f"| {f if f != 'all' else '**all**'} | {s0['scenarios']} ({s0['solvable_scenarios']}) | {s0['runs']} |"
        for i in range(len(data)):
            s = stats[i].get(f) if f != "all" else totals[i]
            if s is None:
                row += " – | – |"
            else:
                row += f" {rate(s['success_solvable'], s['runs_solvable'])} | {rate(s['success'], s['runs'])} |"
        w(row)
    w("")
    if len(data) == 2:
        paired(w, data, labels, fams)
    for i, ((recs, meta), label) in enumerate(zip(data, labels)):
        detail(w, label, stats[i], totals[i], fams, recs)
        warned(w, label, recs, fams)
    calibration(w, data, labels)
    suite = data[0][1].get("suite")
    if suite and os.path.isdir(suite):
        generation(w, suite, fams)
    w("## How the failures are classified")
    w("")
    w(RULES)
    w("")
    notes = ""
    if os.path.exists(out):
        with open(out) as f:
            old = f.read()
        if NOTES in old:
            notes = old[old.index(NOTES):]
    with open(out, "w") as f:
        f.write("\n".join(lines) + ("\n" + notes if notes else ""))


def run_ratio(r):
    """A run's error² / variance: its median, or its mean in records made before the median."""
    m = r.get("error_variance_ratio_median")
    return m if m is not None else r.get("error_variance_ratio")


def calibration(w, data, labels):
    """The belief's goal probability against the truth: at the goal-test stops, and over
    every step binned by the probability (records with `goal_calibration`)."""
    if not any(r.get("goal_calibration") for recs, _ in data for r in recs):
        return
    w("## The goal probability against the truth")
    w("")
    w("At the runs' goal-test stops: how many had the true robot in the goal, against the sum of")
    w("the beliefs' own goal probabilities there (what a calibrated belief would have). Over")
    w("every step of every run, binned by the goal probability (steps below 0.02 left out;")
    w("consecutive steps are not independent): the mean probability and the share of steps with")
    w("the true robot in the goal. The median over runs of the squared estimate error over the")
    w("position variance (each run's median; its mean in records made before the median was")
    w("recorded) is about 1 for a belief whose spread matches its error.")
    w("")
    w("| label | goal-test stops | in the goal | expected (Σ p) | median error² / variance | " + " | ".join(f"p ∈ [{b / 10:.1f}, {(b + 1) / 10:.1f})" for b in range(10)) + " |")
    w("|---|---|---|---|---|" + "---|" * 10)
    for (recs, _), label in zip(data, labels):
        stops = [r for r in recs if r.get("stop") == STOP_GOAL]
        bins = [[0, 0.0, 0] for _ in range(10)]
        for r in recs:
            for b, x in zip(bins, r.get("goal_calibration") or []):
                for i in range(3):
                    b[i] += x[i]
        ratios = sorted(v for v in map(run_ratio, recs) if v is not None)
        med = f"{ratios[len(ratios) // 2]:.2f}" if ratios else "–"
        cells = [f"{b[1] / b[0]:.2f} → {b[2] / b[0]:.2f} ({b[0]})" if b[0] else "–" for b in bins]
        expected = sum(r.get("final_goal_probability") or 0.0 for r in stops)
        w(f"| {label} | {len(stops)} | {sum(1 for r in stops if r.get('final_in_goal'))} | {expected:.1f} | {med} | " + " | ".join(cells) + " |")
    w("")


def describe(meta, recs):
    if not meta:
        return f"{len(recs)} runs"
    return (f"binary `{meta.get('binary', '?')}` at git `{meta.get('git', '?')}`; {len(recs)} runs of "
            f"{len({r['scenario'] for r in recs})} scenarios, run seeds {meta.get('run_seeds', '?')}, "
            f"`--jobs {meta.get('jobs', '?')}`, limit {meta.get('cpu_limit_s', '?')} CPU s per run; "
            f"{sum(r.get('cpu_s', 0.0) for r in recs) / 60:.0f} CPU min in the runs; "
            f"wall time {fmt_time(meta.get('wall_s'))} ({meta.get('start', '?')} to {meta.get('end', '?')}); "
            f"`uptime` before: `{meta.get('uptime_start', '?')}`, after: `{meta.get('uptime_end', '?')}`")


def fmt_time(s):
    if s is None:
        return "?"
    s = int(s)
    return f"{s // 60} min {s % 60} s"


def detail(w, label, stats, total, fams, recs):
    w(f"## {label}: stops, collisions, plan times")
    w("")
    kinds = sorted({k for s in stats.values() for k in s["stops"]})
    w("| family | reported success (of which with collision) | stop reasons | runs with a collision | longest contact (steps) | runs in contact > 3 steps | `max_steps` parked at the goal | plan time p50 / p95 / max (ms) | plans > dt |")
    w("|---|---|---|---|---|---|---|---|---|")
    for f in fams + ["all"]:
        s = stats[f] if f != "all" else total
        stops = ", ".join(f"{k} {s['stops'][k]}" for k in kinds if s["stops"].get(k))
        w(f"| {f if f != 'all' else '**all**'} | {s['reported_success']} ({s['reported_with_collision']}) | {stops} | {s['collision_runs']} | {s['longest_contact']} | {s['contact_over_3']} | {s['parked']} | {ms(s['p50'])} / {ms(s['p95'])} / {ms(s['max'])} | {s['over_dt']} of {s['plans']} |")
    w("")
    w(f"### {label}: failures by class")
    w("")
    head = "| family | failures |" + "".join(f" {name} |" for _, name in CLASSES)
    w(head)
    w("|---|---|" + "---|" * len(CLASSES))
    for f in fams + ["all"]:
        s = stats[f] if f != "all" else total
        n = sum(s["classes"].values())
        w(f"| {f if f != 'all' else '**all**'} | {n} |" + "".join(f" {s['classes'].get(c, 0)} |" for c, _ in CLASSES))
    w("")
    w(f"### {label}: every failure")
    w("")
    w("`slap run FILE --seed SEED` reproduces a run; FILE is `<suite>/<family>/s<gen seed>/<scenario>.toml`.")
    w("")
    w("| scenario | seed | class | why | stop | steps | collisions (longest) |")
    w("|---|---|---|---|---|---|---|")
    order = {c: i for i, (c, _) in enumerate(CLASSES)}
    for r in sorted((r for r in recs if r["class"]), key=lambda r: (order[r["class"]], r["scenario"], r["run_seed"])):
        name = dict(CLASSES)[r["class"]]
        w(f"| {r['scenario']} | {r['run_seed']} | {name} | {r['why']} | {r['stop']} | {r.get('steps', '–')} | {r['collisions']} ({r['longest_contact']}) |")
    w("")


def generation(w, suite, fams):
    """What the generator refused and why the unsolvable scenarios are unsolvable."""
    w("## The suite: refused draws and unsolvable scenarios")
    w("")
    w("An index of `slap gen` takes the first attempt that the family can lay out and `slap check`")
    w("accepts; the refused attempts are in the manifests. A refusal by the check is a scenario a")
    w("user would have written and been told to change (today mostly: the goal inside an")
    w("obstacle's barrier ellipse, issue 13's class 5 at validation).")
    w("")
    w("| family | scenarios | solvable | attempts refused by the check (by key) | by the generator | why unsolvable |")
    w("|---|---|---|---|---|---|")
    for f in fams:
        entries = []
        for root, _, files in sorted(os.walk(os.path.join(suite, f))):
            if "manifest.json" in files:
                with open(os.path.join(root, "manifest.json")) as fh:
                    entries += json.load(fh)["scenarios"]
        keys, gen, why = {}, 0, {}
        for e in entries:
            for r in e["refused"]:
                if r["by"] == "check":
                    keys[r["key"]] = keys.get(r["key"], 0) + 1
                else:
                    gen += 1
            for reason in e["solvability"]["reasons"]:
                short = reason.split(",")[0].split(" from ")[0]
                why[short] = why.get(short, 0) + 1
        w(f"| {f} | {len(entries)} | {sum(e['solvability']['solvable'] for e in entries)} | "
          + (", ".join(f"`{k}` {n}" for k, n in sorted(keys.items())) or "0")
          + f" | {gen} | " + ("; ".join(f"{k} ({n})" for k, n in sorted(why.items())) or "–") + " |")
    w("")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("extract")
    for a in ("run_dir", "scenario", "manifest", "run_seed", "wall", "cpu", "rc"):
        e.add_argument(a)
    r = sub.add_parser("report")
    r.add_argument("--a", required=True)
    r.add_argument("--b")
    r.add_argument("--label-a", default="before")
    r.add_argument("--label-b", default="after")
    r.add_argument("--out", required=True)
    args = ap.parse_args()
    if args.cmd == "extract":
        rec = extract(args.run_dir, args.scenario, args.manifest, args.run_seed, args.wall,
                      args.cpu, args.rc)
        print(json.dumps(rec, separators=(",", ":")))
    else:
        dirs = [args.a] + ([args.b] if args.b else [])
        labels = [args.label_a] + ([args.label_b] if args.b else [])
        report(dirs, labels, args.out)


if __name__ == "__main__":
    sys.exit(main())
