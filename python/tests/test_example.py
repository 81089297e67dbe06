"""python/examples/own_plant.py: a Python loop around a Python-written plant reaches the goal."""

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_plant.py"


def load_example():
    spec = importlib.util.spec_from_file_location("own_plant", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_closes_the_loop_on_its_own_plant_and_reaches_the_goal():
    result = load_example().main(verbose=False)
    assert result["reached"], result
    assert 10 < result["steps"] < 300, result
    # The goal test is on the belief; the true robot ends within twice the goal radius.
    assert result["miss"] < 2 * result["radius"], result
    assert result["error"] < 0.3, result


def test_the_example_reaches_the_goal_with_other_plant_noise():
    example = load_example()
    reached = [example.main(seed=s, plant_seed=100 + s, verbose=False) for s in (1, 2)]
    for r in reached:
        assert r["reached"] and r["miss"] < 2 * r["radius"], r
