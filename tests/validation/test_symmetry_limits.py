"""Symmetries and limits of the propulsion (paper's claims, exact properties of eq. 4)."""
import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.core.simulate import simulate

FAST = dict(integrator="dopri5", rtol=1e-9)


def run(model, **kw):
    return simulate(RunConfig.from_flat(model, dict(FAST, **kw)))


@pytest.mark.parametrize("model,mobility", [("minimal", "oseen"), ("minimal", "none"), ("ring", "oseen"),
                                            ("ring", "rpy")])
def test_symmetric_oscillation_gives_no_net_motion(model, mobility):
    # A = 1: the backward section is the mirror image of the forward one; after the
    # transient from the undeformed start has decayed (two periods), the step is zero to round-off
    s = run(model, A=1.0, periods=4, mobility=mobility)
    assert abs(s["dx"][0]) > 1e-3 * s["d0"]  # the start-up period does move
    assert abs(s["dx"][-1]) < 1e-10 * s["d0"]
    assert abs(s["dx"][-2]) < 1e-10 * s["d0"]


@pytest.mark.parametrize("model", ["minimal", "ring"])
def test_reversing_the_flow_reverses_the_step(model):
    fwd = run(model, periods=2)
    rev = run(model, periods=2, u1=-fwd["params"]["u1"])
    assert np.allclose(rev["dx"], [-d for d in fwd["dx"]], rtol=1e-6, atol=1e-10 * fwd["d0"])
    assert abs(fwd["dx"][-1]) > 1e-3 * fwd["d0"]


def test_stiff_particle_does_not_progress():
    # Delta x -> 0 as k -> inf at fixed flow: a rigid particle does not progress
    steps = []
    for k in (60.0, 600.0, 6000.0):
        s = run("minimal", k=k, periods=2, T1=0.6)
        steps.append(abs(s["dx"][-1]))
    assert steps[0] > steps[1] > steps[2]
    # the quasi-static theory predicts v_p ~ k^(-2/3): a factor ~4.6 per decade of k
    assert steps[1] / steps[2] > 3.0
    assert steps[2] < 0.01 * 4.0


def test_paper_signs_minimal_positive_ring_negative():
    """At the paper's parameters (Oseen, explicit Euler at the paper's dt) the MM moves forward
    and the ring backward; two periods keep this test short (the full runs are in the slow suite)."""
    mm = simulate(RunConfig.from_flat("minimal", dict(periods=2)))
    assert mm["dx"][-1] > 0
    ring = simulate(RunConfig.from_flat("ring", dict(periods=1, fast_forward=1e-5)))
    assert ring["dx"][-1] < 0


def test_minima_and_stroboscopic_steps_agree_in_periodic_state():
    s = run("minimal", periods=3)
    # minima at ~T and ~2T (the one after 3T lies beyond the run), plus the start at t = 0
    assert len(s["dx_minima"]) == 2
    assert s["dx_minima"][-1] == pytest.approx(s["dx"][-1], rel=1e-5)
    # without fluid inertia the centre velocity jumps at the switch: the minima are at t = nT
    T = s["params"]["T1"] + s["params"]["T2"]
    for n, tm in enumerate(s["minima_t"], start=1):
        assert tm == pytest.approx(n * T, rel=1e-12)


def test_ring_stays_in_plane_and_centred_laterally():
    from softprop.api import run as run_api

    r = run_api("ring", dict(FAST, periods=1))
    tr = r.trajectory()
    assert r["dy_over_d0"][0] > 1.0  # the ring widens in forward flow (capsule-like)
    # the flow, the mobility and the forces are in the x-y plane: z stays exactly where it started
    assert np.all(tr["position"][:, :, 2] == tr["position"][0, :, 2])
    # and the ring (mirror symmetric about the centre line) keeps its centre on it
    assert np.abs(tr["centre"][:, 1]).max() < 1e-9 * r.d0
    assert np.abs(tr["centre"][:, 2]).max() == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("model", ["minimal", "ring"])
def test_paper_runs_full_length(model):
    s = simulate(RunConfig.from_flat(model, {}))
    assert (s["dx_over_d0"] > 0) == (model == "minimal")
