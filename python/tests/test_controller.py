"""The Controller from Python: scenario construction, the loop calls, the belief as numpy
arrays, the run record, and errors as exceptions that carry the key and the library's
message."""

import math

import numpy as np
import pytest

import slap


def test_a_scenario_file_loads_with_its_dimensions(scenarios):
    sc = slap.Scenario.load(scenarios / "convex.toml")
    assert sc.name == "convex"
    assert (sc.state_dim, sc.control_dim, sc.dim_z) == (2, 2, 4)
    assert sc.dt == 0.1 and sc.max_steps == 300 and sc.seed == 1
    assert sc.landmarks.shape == (2, 2)
    np.testing.assert_array_equal(sc.landmarks[1], [1.8, -0.8])
    np.testing.assert_array_equal(sc.goal, [2.0, 2.0])
    info = sc.info()
    assert info["sensor"]["dim_z"] == 4 and info["goal"]["radius"] == 0.15
    assert info["dynamic"] is False
    assert "convex" in repr(sc)


def test_text_and_file_give_the_same_controller_bit_for_bit(scenarios):
    path = scenarios / "convex.toml"
    a = slap.Controller(slap.Scenario.load(path), seed=4)
    b = slap.Controller(slap.Scenario.from_toml(path.read_text(), name=str(path)), seed=4)
    da, db = a.act(0.0), b.act(0.0)
    assert isinstance(da["control"], np.ndarray)
    assert da["control"].tobytes() == db["control"].tobytes()
    assert da["plan"]["trajectory"].tobytes() == db["plan"]["trajectory"].tobytes()
    # A different seed draws a different prior sample.
    c = slap.Controller(slap.Scenario.load(path), seed=5)
    assert c.belief()["states"].tobytes() != a.belief()["states"].tobytes()


def convex_dict():
    return {
        "name": "convex_dict",
        "dt": 0.1,
        "max_steps": 300,
        "robot": {"model": "holonomic2d", "start": [0.0, 0.0], "process_noise": 0.02,
                  "u_max": 1.0},
        "belief": {"particles": 200, "initial": [{"mean": [0.0, 0.0], "std": [0.1, 0.1]}]},
        "goal": {"state": [2.0, 2.0], "radius": 0.15, "probability": 0.9},
        "sensor": {"range": {"sigma0": 0.01, "kappa": 0.05},
                   "bearing": {"sigma0": 0.01, "kappa": 0.05}},
        "landmarks": [{"position": [2.6, 0.2]}, {"position": [1.8, -0.8]}],
        "planner": {"horizon": 60, "info_weight": 5.0},
    }


def test_a_scenario_from_a_dict_drives_a_controller():
    sc = slap.Scenario.from_dict(convex_dict())
    assert sc.name == "convex_dict" and sc.dim_z == 4
    ctl = slap.Controller(sc, seed=1)
    d = ctl.act(0.0)
    assert d["control"].shape == (2,) and d["plan"]["trajectory"].shape[1] == 2


def test_a_bad_dict_names_the_key():
    d = convex_dict()
    d["belief"]["particles"] = -3
    with pytest.raises(slap.ScenarioError) as e:
        slap.Scenario.from_dict(d)
    assert e.value.key == "belief.particles"
    assert isinstance(e.value, ValueError)
    d = convex_dict()
    d["goal"]["radius"] = "far"
    with pytest.raises(ValueError) as e:
        slap.Scenario.from_dict(d)
    assert e.value.key == "goal.radius"
    assert "line" not in e.value.message  # no position in the JSON text made from the dict
    with pytest.raises(slap.ScenarioError) as e:
        slap.Scenario.from_dict({"dt": float("nan")})
    assert e.value.key == "<dict>"


def test_a_bad_scenario_text_raises_value_error_with_the_key_and_the_message(scenarios):
    text = (scenarios / "convex.toml").read_text().replace("dt = 0.1", "dt = -0.1")
    with pytest.raises(slap.ScenarioError) as e:
        slap.Scenario.from_toml(text, name="bad.toml")
    err = e.value
    assert isinstance(err, ValueError)
    assert err.key == "dt" and err.file == "bad.toml"
    assert "bad.toml" in str(err) and "`dt`" in str(err) and err.message in str(err)
    with pytest.raises(OSError):
        slap.Scenario.load(scenarios / "no_such_file.toml")


def test_the_belief_is_numpy_particles_and_weights(scenarios):
    ctl = slap.Controller(slap.Scenario.load(scenarios / "convex.toml"), seed=1)
    b = ctl.belief()
    assert b["kind"] == "particles" and b["total"] == 500
    assert b["states"].shape == (500, 2) and b["weights"].shape == (500,)
    assert math.isclose(b["weights"].sum(), 1.0, rel_tol=1e-9)
    # The bimodal prior: particles near both modes.
    near = lambda m: (np.linalg.norm(b["states"] - m, axis=1) < 0.3).sum()
    assert near([0.0, 0.0]) > 100 and near([0.55, -0.4]) > 100
    assert ctl.belief(max=50)["states"].shape == (50, 2)
    est = ctl.estimate()
    assert est.shape == (2,) and np.all(np.isfinite(est))
    assert 0.0 <= ctl.goal_probability() < 0.1
    assert ctl.position_variance() > 0.0


def test_observe_updates_the_belief_and_reports_the_filter(scenarios):
    sc = slap.Scenario.load(scenarios / "convex.toml")
    ctl = slap.Controller(sc, seed=2)
    u = ctl.act(0.0)["control"]
    truth = np.array([0.0, 0.0]) + u * sc.dt
    z = []
    for lx, ly in sc.landmarks:
        z += [math.hypot(lx - truth[0], ly - truth[1]), math.atan2(ly - truth[1], lx - truth[0])]
    before = ctl.position_variance()
    out = ctl.observe(u, z)
    assert out["filter"]["ess"] > 0 and isinstance(out["filter"]["resampled"], bool)
    assert out["estimate"].shape == (2,)
    assert ctl.position_variance() < before
    # Missing readings: None, or a mask.
    ctl.observe(u, [z[0], z[1], None, None])
    ctl.observe(np.asarray(u), np.asarray(z), mask=[True, True, False, False])
    status = ctl.status()
    assert status["status"]["kind"] == "running"
    assert status["estimate"].shape == (2,)


@pytest.mark.parametrize(
    "call, key",
    [
        (lambda c: c.act(-1.0), "t"),
        (lambda c: c.act(float("nan")), "t"),
        (lambda c: c.status(float("inf")), "t"),
        (lambda c: c.observe([0.1], [1.0, 0.0, 1.0, 0.0]), "control"),
        (lambda c: c.observe([0.1, float("nan")], [1.0, 0.0, 1.0, 0.0]), "control[1]"),
        (lambda c: c.observe([0.1, 0.1], [1.0, 0.0, 1.0]), "z"),
        (lambda c: c.observe([0.1, 0.1], [1.0, float("nan"), 1.0, 0.0]), "z[1]"),
        (lambda c: c.observe([0.1, 0.1], [1.0, 0.0, 1.0, float("inf")]), "z[3]"),
        (lambda c: c.observe([0.1, 0.1], [1.0, 0.0, 1.0, 0.0], mask=[True]), "mask"),
        (lambda c: c.observe_obstacles(0.0, [None]), "detections"),
        (lambda c: c.belief(max=0), "max"),
    ],
)
def test_bad_input_raises_value_error_with_the_key(scenarios, call, key):
    ctl = slap.Controller(slap.Scenario.load(scenarios / "convex.toml"), seed=1)
    with pytest.raises(slap.InputError) as e:
        call(ctl)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.key == key and err.code == "invalid_input"
    assert str(err).startswith(f"`{key}`: ") and err.message in str(err)
    # The controller keeps serving after a refused call.
    assert ctl.act(0.0)["control"].shape == (2,)


def test_a_nan_placeholder_under_a_false_mask_is_not_read(scenarios):
    ctl = slap.Controller(slap.Scenario.load(scenarios / "convex.toml"), seed=1)
    ctl.observe([0.0, 0.0], [float("nan")] * 4, mask=[False] * 4)
    assert np.all(np.isfinite(ctl.estimate()))


def test_obstacle_detections_feed_the_tracker_and_map_obstacles_are_refused(scenarios):
    dyn = slap.Scenario.load(scenarios / "dynamic.toml")
    obstacles = dyn.info()["obstacles"]
    moving = [i for i, o in enumerate(obstacles) if not o["map"]]
    assert moving
    ctl = slap.Controller(dyn, seed=1)
    detections = [None] * len(obstacles)
    i = moving[0]
    centre = obstacles[i]["polygon"].mean(axis=0)
    detections[i] = {"centre": list(centre), "angle": 0.0}
    out = ctl.observe_obstacles(0.0, detections)
    tracked = out["tracked_centres"][i]
    assert tracked is not None and np.allclose(tracked, centre, atol=0.05)
    detections[i] = (centre[0] + 0.01, centre[1] - 0.012)
    ctl.observe_obstacles(0.1, detections)
    assert ctl.act(0.1)["control"].shape == (2,)
    with pytest.raises(slap.InputError) as e:
        ctl.observe_obstacles(0.2, [{"centre": [0.0, float("nan")]}] + [None] * (len(obstacles) - 1))
    assert e.value.key in ("detections[0].centre[1]", "detections[0]")
    with pytest.raises(slap.InputError) as e:
        ctl.observe_obstacles(0.2, [{"center": [0.0, 0.0]}] + [None] * (len(obstacles) - 1))
    assert e.value.key == "detections[0]" and "center" in e.value.message

    walls = slap.Scenario.load(scenarios / "comparison.toml")
    n = len(walls.info()["obstacles"])
    ctl = slap.Controller(walls, seed=1)
    with pytest.raises(slap.InputError) as e:
        ctl.observe_obstacles(0.0, [(1.0, 1.0)] + [None] * (n - 1))
    assert e.value.key == "detections[0]" and "part of the map" in e.value.message


def test_run_returns_the_record_of_slap_run(scenarios):
    rec = slap.run(scenarios / "convex.toml", seed=2)
    again = slap.run(slap.Scenario.load(scenarios / "convex.toml"), seed=2)
    assert rec["scenario"] == "convex" and rec["seed"] == 2
    s = rec["summary"]
    assert s["reached_goal"] is True and s["collisions"] == 0
    assert isinstance(rec["steps"], list) and rec["steps"][0]["true_state"] == [0.0, 0.0]
    assert [st["true_state"] for st in rec["steps"]] == [st["true_state"] for st in again["steps"]]
    with pytest.raises(OSError):
        slap.run(scenarios / "no_such_file.toml")


def test_a_python_loop_around_the_controller_follows_a_python_plant_to_the_goal(scenarios):
    """The loop with a noiseless Python plant and perfect readings (the crate docs' loop)."""
    sc = slap.Scenario.load(scenarios / "convex.toml")
    ctl = slap.Controller(sc, seed=1)
    x = np.array(sc.start, dtype=float)
    for k in range(200):
        t = k * sc.dt
        # The goal test as the simulator's loop stops: the settled test behind `status`.
        if ctl.status(t)["status"]["kind"] == "reached":
            break
        u = ctl.act(t)["control"]
        x = x + u * sc.dt
        z = []
        for lx, ly in sc.landmarks:
            z += [math.hypot(lx - x[0], ly - x[1]), math.atan2(ly - x[1], lx - x[0])]
        ctl.observe(u, z)
    assert np.linalg.norm(x - sc.goal) < 0.3
    assert ctl.status(k * sc.dt)["status"]["kind"] == "reached"
