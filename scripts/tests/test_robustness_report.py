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
