"""Waveforms (zero mean, sections, refusals) and the Poiseuille profile."""
import math

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.flows import WAVEFORMS, PlanePoiseuille, RectangularPulse, SimpleShear, SmoothedPulse, Steady, TwoHarmonic
from softprop.flows.waveforms import PiecewiseConstant, Tabulated, make_waveform, read_trace


def all_waveforms():
    return [RectangularPulse(40.0, 2.0, 0.6), RectangularPulse(-3.0, 4.5, 2.0),
            SmoothedPulse(40.0, 2.0, 0.6, 0.05), TwoHarmonic(2.0, 3.0),
            PiecewiseConstant(2.0, 0.5, (1.0, -0.25, 0.5, -0.125), (1.0, 4.0, 1.0, 4.0)),
            Tabulated(1.5, 2.0, (0.0, 0.2, 0.4, 0.6, 1.9, 2.3), (0.0, 1.0, 1.0, -0.25, -0.25, 0.0))]


def test_registry_is_covered():
    assert {type(w).name for w in all_waveforms()} | {"steady"} == set(WAVEFORMS)


def test_steady_is_a_net_flow_and_refused_as_oscillation():
    wf = Steady(2.0, 5.0)
    assert wf(1.0) == 2.0 and wf.mean() == pytest.approx(2.0)
    with pytest.raises(ParameterError, match="waveform"):
        wf.check_zero_mean()
    wf.check_zero_mean(allow_net_flow=True)


def test_simple_shear_profile():
    x = np.ascontiguousarray(np.array([[1.0, 2.0], [0.5, -2.0], [0.0, 3.0]]))
    v = SimpleShear().velocity(x, 0.3)
    assert np.allclose(v[0], [0.15, -0.6]) and np.allclose(v[1:], 0)


@pytest.mark.parametrize("wf", all_waveforms(), ids=lambda w: w.name)
def test_zero_mean(wf):
    assert abs(wf.mean()) < 1e-9 * wf.peak()
    wf.check_zero_mean()


def test_rectangular_values_and_sections():
    wf = RectangularPulse(40.0, 2.0, 0.6)
    assert wf.period == pytest.approx(1.8)
    assert wf(0.0) == 40.0 and wf(0.5999) == 40.0 and wf(0.6) == -20.0 and wf(1.7999) == -20.0
    assert wf(1.8) == 40.0
    s = wf.sections()
    assert [(x.t0, x.t1, x.amplitude) for x in s] == [(0.0, 0.6, 40.0), (0.6, pytest.approx(1.8), -20.0)]
    # the sections carry the zero mean: the centre line's net displacement over a period vanishes
    assert sum(x.amplitude * (x.t1 - x.t0) for x in s) == pytest.approx(0.0, abs=1e-12)
    assert sum(x.t1 - x.t0 for x in s) == pytest.approx(wf.period)


def test_net_flow_refused_unless_asked():
    with pytest.raises(ParameterError, match="waveform"):
        RectangularPulse(40.0, 2.0, 0.6, u2=-10.0)
    wf = RectangularPulse(40.0, 2.0, 0.6, u2=-10.0, allow_net_flow=True)
    assert wf.mean() == pytest.approx((40 * 0.6 - 10 * 1.2) / 1.8)


def test_smoothed_plateaus():
    wf = SmoothedPulse(40.0, 2.0, 0.6, 0.01)
    assert wf(0.3) == pytest.approx(40.0, rel=1e-6)
    assert wf(1.2) == pytest.approx(-20.0, rel=1e-6)


@pytest.mark.parametrize("kw,name", [(dict(u1=1, A=0, T1=1), "A"), (dict(u1=1, A=2, T1=-1), "T1"),
                                     (dict(u1=0, A=2, T1=1), "u1")])
def test_bad_waveform_parameters(kw, name):
    with pytest.raises(ParameterError, match=f"^{name}:"):
        RectangularPulse(**kw)


def test_poiseuille_profile():
    prof = PlanePoiseuille(3.0)
    x = np.ascontiguousarray(np.array([[0.0, 1.0, 2.0], [0.0, 1.5, -3.0], [5.0, 0.0, 1.0]]))
    v = prof.velocity(x, 2.0)
    assert np.allclose(v[0], [2.0, 2.0 * (1 - 0.25), 0.0])
    assert np.allclose(v[1:], 0.0)
    # the curvature in the capillary number: |d2u/dy2| = 2 u / w^2
    ys = np.linspace(-1, 1, 5)
    xx = np.ascontiguousarray(np.vstack([np.zeros(5), ys, np.zeros(5)]))
    u = prof.velocity(xx, 2.0)[0]
    d2 = (u[2] - 2 * u[1] + u[0]) / (ys[1] - ys[0]) ** 2
    assert abs(d2) == pytest.approx(prof.curvature(2.0))
    with pytest.raises(ParameterError, match="^w:"):
        PlanePoiseuille(0.0)
    assert math.isfinite(prof.curvature(-1.0))


def test_piecewise_sections_carry_levels_and_durations():
    wf = PiecewiseConstant(2.0, 0.5, (1.0, -0.25, 0.5, -0.125), (1.0, 4.0, 1.0, 4.0))
    assert wf.period == pytest.approx(5.0)
    s = wf.sections()
    assert [x.index for x in s] == [0, 1, 2, 3]
    assert [x.amplitude for x in s] == [2.0, -0.5, 1.0, -0.25]
    assert s[-1].t1 == wf.period and all(a.t1 == b.t0 for a, b in zip(s, s[1:]))
    assert wf(0.25) == 2.0 and wf(0.6) == -0.5 and wf(2.7) == 1.0 and wf(4.0) == -0.25 and wf(5.0) == 2.0
    # the rectangular pulse is the two-level case
    r = RectangularPulse(2.0, 4.0, 0.5)
    p = PiecewiseConstant(2.0, 0.5, (1.0, -0.25), (1.0, 4.0))
    assert [(a.t0, a.t1, a.amplitude) for a in r.sections()] == [(a.t0, a.t1, a.amplitude) for a in p.sections()]


def test_net_flow_of_new_waveforms_is_named():
    with pytest.raises(ParameterError, match=r"levels: has a net flow.*0\.0625"):
        PiecewiseConstant(1.0, 1.0, (1.0, -0.25), (1.0, 3.0))  # mean (1 - 0.75) / 4 = 0.0625 u1, named
    PiecewiseConstant(1.0, 1.0, (1.0, -0.25), (1.0, 3.0), allow_net_flow=True)
    with pytest.raises(ParameterError, match="table: has a net flow"):
        Tabulated(1.0, 1.0, (0.0, 1.0, 2.0), (1.0, 0.5, 1.0))


def test_tabulated_is_linear_between_samples_and_periodic():
    wf = Tabulated(1.5, 2.0, (0.0, 0.2, 0.4, 0.6, 1.9, 2.3), (0.0, 1.0, 1.0, -0.25, -0.25, 0.0))
    assert wf.period == pytest.approx(4.6)
    assert wf(0.2) == pytest.approx(0.75) and wf(0.6) == pytest.approx(1.5) and wf(4.8) == pytest.approx(0.75)
    assert wf(4.2) == pytest.approx(-0.1875)
    secs = wf.sections()
    assert len(secs) == 5 and secs[1].amplitude == pytest.approx(1.5) and secs[0].amplitude is None
    # the exact trapezoidal mean agrees with the base class's Simpson quadrature over the sections
    assert Tabulated.mean(wf) == pytest.approx(super(Tabulated, wf).mean(), abs=1e-12)
    with pytest.raises(ParameterError, match="periodic"):
        Tabulated(1.0, 1.0, (0.0, 1.0, 2.0), (1.0, -1.0, 0.5), allow_net_flow=True)
    with pytest.raises(ParameterError, match="increase"):
        Tabulated(1.0, 1.0, (0.0, 1.0, 1.0), (0.0, 0.0, 0.0), allow_net_flow=True)


def test_piecewise_mean_matches_quadrature():
    wf = PiecewiseConstant(2.0, 0.5, (1.0, -0.25, 0.5, -0.125), (1.0, 4.0, 1.0, 4.0))
    assert PiecewiseConstant.mean(wf) == pytest.approx(super(PiecewiseConstant, wf).mean(), abs=1e-12)


@pytest.mark.parametrize("kind,kw,bad", [
    ("rectangular", {"levels": (1.0, -1.0)}, "levels"),
    ("piecewise", {"levels": (1.0, -1.0), "durations": (1.0, 1.0), "A": 3.0}, "A"),
    ("piecewise", {"levels": (1.0, -1.0)}, "durations"),
    ("table", {"table_t": (0.0, 1.0, 2.0)}, "table"),
    ("smoothed", {"A": 2.0}, "tau_s"),
])
def test_factory_refuses_conflicting_or_missing_options(kind, kw, bad):
    with pytest.raises(ParameterError, match=f"^{bad}"):
        make_waveform(kind, 1.0, 1.0, **kw)


def test_read_trace_units_and_relative(tmp_path):
    f = tmp_path / "pump.csv"
    f.write_text("# a pump trace\nt [ms], u [mm/s]\n0, 0\n1, 4\n5, -1\n6, 0\n")
    t, u, tu, uu = read_trace(f)
    assert (tu, uu) == ("ms", "mm/s") and t.tolist() == [0, 1, 5, 6] and u.tolist() == [0, 4, -1, 0]
    g = tmp_path / "rel.csv"
    g.write_text("t/T1, u/u1\n0, 1\n1, 1\n1, -0.25\n5, -0.25\n")
    assert read_trace(g)[2:] == ("T1", "u1")
    h = tmp_path / "bad.csv"
    h.write_text("time, velocity\n0, 1\n1, 2\n2, 1\n")
    with pytest.raises(ParameterError, match="needs a unit"):
        read_trace(h)
