"""Observed convergence order of every scheme in the registry, and adaptive error control."""
import math

import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.hydro.integrators import INTEGRATORS
from softprop.core.simulate import build_system, simulate


def _problem():
    system = build_system(RunConfig.from_flat("minimal", dict(mobility="oseen")))
    x0 = system.particle.instance()

    def f(t, x):
        return system.velocity(x, 40.0)

    return f, x0


def _integrate(scheme, f, x0, t_end, n):
    h = t_end / n
    x = x0.copy()
    t = 0.0
    k = None
    for _ in range(n):
        x, _, _, k = scheme.step(f, t, x, h, k)
        t += h
    return x


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_observed_order(name):
    scheme = INTEGRATORS[name]
    f, x0 = _problem()
    t_end = 0.05  # about 1.6 t_R: the shape is still changing
    ref = _integrate(INTEGRATORS["rk4"], f, x0, t_end, 4000)
    ns = (16, 32, 64) if scheme.order >= 4 else (64, 128, 256)
    errs = [np.abs(_integrate(scheme, f, x0, t_end, n) - ref).max() for n in ns]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert orders[-1] == pytest.approx(scheme.order, abs=0.35), (name, errs, orders)


def test_adaptive_error_control_tightens_with_rtol():
    base = dict(periods=1, T1=0.3)
    ref = simulate(RunConfig.from_flat("minimal", dict(base, integrator="rk4", dt=2e-5)))
    errs, steps = [], []
    for rtol in (1e-5, 1e-7, 1e-9):
        s = simulate(RunConfig.from_flat("minimal", dict(base, integrator="dopri5", rtol=rtol)))
        errs.append(abs(s["dx"][0] - ref["dx"][0]))
        steps.append(s["steps"])
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-7 * ref["d0"] * 10
    assert steps[0] < steps[1] < steps[2]
    # the adaptive scheme needs orders of magnitude fewer steps than the paper's Euler dt
    assert steps[2] < 0.05 * (0.9 / 2e-5)


def test_euler_dx_converges_first_order_in_dt():
    dxs = []
    for dt in (4e-4, 2e-4, 1e-4):
        s = simulate(RunConfig.from_flat("minimal", dict(periods=1, dt=dt, T1=0.3)))
        dxs.append(s["dx"][0])
    ref = simulate(RunConfig.from_flat("minimal", dict(periods=1, T1=0.3, integrator="dopri5", rtol=1e-10)))["dx"][0]
    e = [abs(d - ref) for d in dxs]
    assert math.log2(e[0] / e[1]) == pytest.approx(1.0, abs=0.2)
    assert math.log2(e[1] / e[2]) == pytest.approx(1.0, abs=0.2)
