"""slap: Non-Gaussian SLAP (belief-space planning with particle beliefs) from Python.

A thin binding over the Rust library's controller — the agent of the closed loop. It owns
the particle belief, the planner and the obstacle tracker, never the true state: your plant
(a simulator, a notebook model, a robot) applies its controls and hands back its readings.

    import slap
    scenario = slap.Scenario.load("scenarios/convex.toml")
    ctl = slap.Controller(scenario, seed=1)
    for k in range(scenario.max_steps):
        t = k * scenario.dt
        if ctl.status(t)["status"]["kind"] == "reached":
            break
        u = ctl.act(t)["control"]
        ...                      # apply u to your plant, read its sensor into z
        ctl.observe(u, z)

Errors are exceptions carrying the library's message: `ScenarioError` and `InputError`
(both `ValueError`) name the offending key in `.key`; `SlapError` (a `RuntimeError`) is a
failure of the controller, with the protocol's error `.code`.
"""

from ._slap import (
    PROTOCOL_VERSION,
    Controller,
    InputError,
    Scenario,
    ScenarioError,
    SlapError,
    __version__,
    run,
)

__all__ = [
    "Controller",
    "InputError",
    "PROTOCOL_VERSION",
    "Scenario",
    "ScenarioError",
    "SlapError",
    "run",
    "__version__",
]
