"""The slap controller closing the loop around a plant this script defines itself.

The controller (`slap.Controller`) holds the particle belief, the planner and the tracker,
and never sees the truth. The plant below is this example's own, in numpy: a point robot
whose wheels deliver 97% of the commanded velocity plus a gust (model mismatch the filter
must absorb), and a range-bearing sensor of its own that loses a landmark beyond 2.5 m.
Every `dt` seconds: ask the controller for a control (`act`), apply it to the plant, read
the plant's sensor, hand control and readings back (`observe`).

Run from the repository: `python python/examples/own_plant.py`
"""

from pathlib import Path

import numpy as np

import slap

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "convex.toml"


class Plant:
    """The example's robot: true position, imperfect wheels, its own noise."""

    def __init__(self, position, seed):
        self.position = np.asarray(position, dtype=float)
        self.rng = np.random.default_rng(seed)

    def apply(self, u, dt):
        """Applies the velocity command `u` (m/s) for `dt` seconds."""
        gust = self.rng.normal(0.0, 0.01, size=2)
        self.position = self.position + (0.97 * np.asarray(u) + gust) * dt

    def read(self, landmarks, max_range=2.5):
        """Range (m) and bearing (rad) to each landmark in slots 2j, 2j + 1; a landmark
        beyond `max_range` is not seen (None)."""
        z = [None] * (2 * len(landmarks))
        for j, (lx, ly) in enumerate(landmarks):
            dx, dy = lx - self.position[0], ly - self.position[1]
            d = float(np.hypot(dx, dy))
            if d > max_range:
                continue
            sigma = 0.01 + 0.03 * d
            z[2 * j] = d + self.rng.normal(0.0, sigma)
            z[2 * j + 1] = float(np.arctan2(dy, dx)) + self.rng.normal(0.0, sigma)
        return z


def main(seed=3, plant_seed=11, verbose=True):
    """Runs the loop; returns steps, whether the controller believes it reached the goal,
    the true distance to the goal (m) and the estimate's error (m)."""
    scenario = slap.Scenario.load(SCENARIO)
    controller = slap.Controller(scenario, seed=seed)
    plant = Plant([0.05, 0.02], plant_seed)  # near one mode of the bimodal prior
    landmarks = scenario.landmarks
    dt = scenario.dt
    steps = 0
    for k in range(scenario.max_steps):
        t = k * dt
        if controller.status(t)["status"]["kind"] == "reached":
            break
        decision = controller.act(t)
        u = decision["control"]
        plant.apply(u, dt)
        z = plant.read(landmarks)
        controller.observe(u, z)
        steps = k + 1
        if verbose and k % 10 == 0:
            x = controller.estimate()
            seen = sum(v is not None for v in z) // 2
            print(
                f"t = {t:4.1f} s  u = [{u[0]:+.2f}, {u[1]:+.2f}]  "
                f"estimate ({x[0]:.2f}, {x[1]:.2f})  true ({plant.position[0]:.2f}, "
                f"{plant.position[1]:.2f})  landmarks seen {seen}"
            )
    reached = controller.status(steps * dt)["status"]["kind"] == "reached"
    miss = float(np.linalg.norm(plant.position - scenario.goal[:2]))
    error = float(np.linalg.norm(plant.position - controller.estimate()[:2]))
    if verbose:
        print(
            f"{steps} steps; reached = {reached}; the true robot ends {miss:.3f} m from the "
            f"goal (radius {scenario.goal_radius}), the estimate {error:.3f} m from the truth"
        )
    return {"steps": steps, "reached": reached, "miss": miss, "error": error,
            "radius": scenario.goal_radius}


if __name__ == "__main__":
    result = main()
    # The goal test is on the belief; the truth is within the estimate's error of it.
    if not result["reached"] or result["miss"] > 2 * result["radius"]:
        raise SystemExit(f"the loop did not reach the goal: {result}")
