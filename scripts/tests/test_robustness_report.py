"""The paired comparison of `scripts/robustness.py` (the before/after table of
docs/robustness.md): the exact sign test against hand-computed binomial tails, and the
pairing of two labels' records by scenario and run seed."""

import math
import pathlib
import sys

# The scripts are run as `python3 scripts/robustness.py`, with their directory on the path.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import robustness as rb  # noqa: E402


def test_the_sign_test_is_the_two_sided_binomial_tail():
    # No discordant pair, or an even split: no evidence either way.
    assert rb.sign_test(0, 0) == 1.0
    assert rb.sign_test(6, 6) == 1.0
    # 8 to 0: 2 · 2⁻⁸.
    assert rb.sign_test(8, 0) == 2 / 256
    assert rb.sign_test(0, 8) == 2 / 256
    # 10 to 2: 2 · (1 + 12 + 66) / 2¹².
    assert math.isclose(rb.sign_test(10, 2), 2 * 79 / 4096, rel_tol=1e-15)
    # 3 to 2: the tail passes one half, capped at 1.
    assert rb.sign_test(3, 2) == 1.0
    # Monotone in how uneven the split is.
    ps = [rb.sign_test(k, 20 - k) for k in range(11)]
    assert ps == sorted(ps)


def rec(scenario, seed, success, family="walls", solvable=True):
    return {"scenario": scenario, "run_seed": seed, "success": success,
            "family": family, "solvable": solvable}


def test_runs_are_paired_by_scenario_and_seed_and_unsolvable_ones_left_out():
    a = [rec("w-0", 1, True), rec("w-0", 2, False), rec("w-1", 1, False),
         rec("w-2", 1, True), rec("c-0", 1, True, family="convex"),
         rec("u-0", 1, False, solvable=False),
         rec("only-a", 1, True)]
    b = [rec("w-0", 2, True), rec("w-0", 1, True), rec("w-1", 1, False),
         rec("w-2", 1, False), rec("c-0", 1, True, family="convex"),
         rec("u-0", 1, True, solvable=False)]
    s = rb.paired_stats(a, b)
    walls = s["walls"]
    assert (walls["runs"], walls["both"], walls["neither"], walls["won"], walls["lost"]) == (4, 1, 1, 1, 1)
    assert walls["p"] == 1.0
    assert s["convex"]["both"] == 1
    # The unsolvable run and the run only in the first label are not counted.
    assert s["all"]["runs"] == 5
    assert s["all"]["won"] == 1 and s["all"]["lost"] == 1


def test_the_barely_within_reach_warning_is_read_from_the_runs_warnings():
    warn = {"key": "goal.probability",
            "message": "0.8 is barely within reach: an optimistic bound reaches 0.926 at best"}
    other = {"key": "goal.probability", "message": "the goal probability 0.9 is out of reach"}
    assert rb.barely_within_reach([other, warn])
    assert not rb.barely_within_reach([other])
    assert not rb.barely_within_reach([{"key": "dt", "message": "barely within reach"}])
    assert not rb.barely_within_reach([])


def test_warned_and_unwarned_runs_are_counted_apart():
    recs = [dict(rec("w-0", 1, True), barely_within_reach=False),
            dict(rec("w-0", 2, False), barely_within_reach=False),
            dict(rec("w-1", 1, False), barely_within_reach=True),
            dict(rec("w-1", 2, True), barely_within_reach=True),
            dict(rec("c-0", 1, True, family="convex"), barely_within_reach=False),
            dict(rec("u-0", 1, True, solvable=False), barely_within_reach=True),
            rec("old", 1, True)]
    s = rb.warned_stats(recs)
    assert s["walls"] == [2, 1, 2, 1]
    assert s["convex"] == [1, 1, 0, 0]
    # Unsolvable runs and records without the field are left out.
    assert s["all"] == [3, 2, 2, 1]
    assert rb.warned_stats([rec("old", 1, True)]) == {}


def failed(**fields):
    r = {"success": False, "solvable": True, "record": True, "true_start_in_ellipse": False,
         "estimate_start_in_ellipse": False, "collisions": 0, "stop": "stuck",
         "parked_at_goal": False}
    r.update(fields)
    return r


def test_a_stuck_verdict_is_its_own_class_with_the_cloud_guards_reason_in_short():
    reason = ("the cloud guard (planner.cloud_guard = 0.1) held back or turned the plan's "
              "control on 40 steps while the estimate came no 0.1 m nearer the goal (5.56 m "
              "away): the belief (σ = 0.70 m) is too wide here for a step that keeps all but "
              "0.1 of the particles' weight out of the barrier ellipses")
    assert rb.classify(failed(stop_reason_text=reason)) == (
        "stuck_named", "the cloud guard: belief σ = 0.70 m too wide to go on, 5.56 m to go")
    no_plan = ("no collision-free plan in 20 steps and no path in the free space from the "
               "estimate (walled in)")
    assert rb.classify(failed(stop_reason_text=no_plan)) == (
        "stuck_named", "no collision-free plan in 20 steps and no path in the free space from the estimate (walled in)"[:100])
    # Records written before the field existed still classify.
    assert rb.classify(failed())[0] == "stuck_named"
    # A collision comes first: the class is the collision's.
    r = failed(collisions=2, collided_with_mover=False, components=1, mode_separation=None,
               estimate_in_ellipse_at_collision=False, error_at_collision=0.1)
    assert rb.classify(r)[0] == "grazing"
    assert "stuck_named" in dict(rb.CLASSES)
