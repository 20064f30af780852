"""Every example config parses and runs (in a one-period quick form)."""
from pathlib import Path

import pytest

from softprop.config import RunConfig, load_toml
from softprop.simulate import simulate

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").glob("*.toml"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 3


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_quick(path):
    values = load_toml(path)
    model = values.pop("model")
    full = RunConfig.from_flat(model, values)
    assert full.numerics.periods >= 1
    quick = dict(values, periods=1, integrator="dopri5", rtol=1e-7)
    s = simulate(RunConfig.from_flat(model, quick))
    assert len(s["dx"]) == 1 and s["steps"] > 0
