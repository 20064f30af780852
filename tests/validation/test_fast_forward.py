"""Phase fast-forward agrees with the full run within 1% of Delta x and skips most steps."""
import pytest

from softprop.config import RunConfig
from softprop.errors import ParameterError
from softprop.core.simulate import simulate


@pytest.mark.parametrize("model,integrator,periods", [("minimal", "euler", 2), ("ring", "dopri5", 2),
                                                      ("minimal", "dopri5", 3)])
def test_fast_forward_agrees_with_full_run(model, integrator, periods):
    base = dict(integrator=integrator, rtol=1e-9, periods=periods)
    full = simulate(RunConfig.from_flat(model, base))
    ff = simulate(RunConfig.from_flat(model, dict(base, fast_forward=1e-4)))
    for a, b in zip(full["dx"], ff["dx"]):
        assert b == pytest.approx(a, rel=0.01)
    frac = ff["fast_forward"]["skipped_time_fraction"]
    assert frac > 0.3
    assert ff["steps"] < full["steps"]


def test_fast_forward_refused_for_smooth_waveform():
    with pytest.raises(ParameterError, match="fast_forward"):
        simulate(RunConfig.from_flat("minimal", dict(waveform="smoothed", tau_s=0.01, fast_forward=1e-4,
                                                      integrator="dopri5", periods=1)))


def test_smooth_waveforms_run_and_propel():
    for wf in (dict(waveform="smoothed", tau_s=0.02), dict(waveform="two_harmonic")):
        s = simulate(RunConfig.from_flat("minimal", dict(wf, integrator="dopri5", rtol=1e-8, periods=2)))
        assert abs(s["dx"][-1]) > 1e-4 * s["d0"]
