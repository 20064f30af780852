"""The MM theory (quasi-static, expansion, printed) against free-draining simulations."""
import math

import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.core.simulate import simulate
from softprop.theory.minimal import MMParams, all_forms, expansion, printed, quasistatic, steady_R


def test_steady_shape_solves_force_balance():
    for C in (1e-4, 0.1, 0.56, 3.0):
        R = steady_R(C)
        s = 2 / (3 * R - 1)
        assert math.sqrt(1 - s * s) * (R - 1) == pytest.approx(C / 6 * R * R * s * s, rel=1e-10)


def test_simulated_step_is_vp_T_plus_constant_transient():
    """Free draining, T >> t_R: Delta x(T) = v_p T + delta, delta independent of T."""
    Ts, dxs = [], []
    for T1 in (0.6, 1.2, 2.4):
        s = simulate(RunConfig.from_flat("minimal", dict(T1=T1, periods=3, mobility="none",
                                                          integrator="dopri5", rtol=1e-10)))
        Ts.append(3 * T1)
        dxs.append(s["dx"][-1])
    slope, icpt = np.polyfit(Ts, dxs, 1)
    vp = quasistatic(MMParams())["vp"]
    assert slope == pytest.approx(vp, rel=1e-6)
    resid = np.array(dxs) - (slope * np.array(Ts) + icpt)
    assert np.abs(resid).max() < 1e-7 * 4.0


def test_simulated_steady_velocities_and_extension_match_quasistatic():
    s = simulate(RunConfig.from_flat("minimal", dict(T1=1.2, periods=2, mobility="none",
                                                      integrator="dopri5", rtol=1e-10)))
    q = quasistatic(MMParams(T1=1.2))
    assert s["v_over_u"][0] == pytest.approx(q["v1_over_u1"], rel=1e-7)
    assert s["v_over_u"][1] == pytest.approx(q["v2_over_u2"], rel=1e-7)
    assert s["dy"][0] == pytest.approx(q["dy1"], rel=1e-6)
    assert s["dy"][1] == pytest.approx(q["dy2"], rel=1e-6)
    assert s["dy"][0] < s["dy"][1] < 4.0  # Delta y_1 < Delta y_2 < d0, as the paper says


@pytest.mark.parametrize("order,power", [(1, 2 / 3), (2, 4 / 3)])
def test_expansion_converges_to_quasistatic(order, power):
    base = MMParams()
    errs, Cs = [], [1e-1, 1e-2, 1e-3]
    for C in Cs:
        p = MMParams(u1=C * base.w**2 / (2 * base.b * base.t_R))
        errs.append(abs(expansion(p, order)["vp"] / quasistatic(p)["vp"] - 1))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.01
    slope = math.log10(errs[1] / errs[2])
    assert slope == pytest.approx(power, abs=0.1)


def test_printed_closed_form_disagrees_with_its_derivation():
    """Documented finding (docs/theory_minimal_model.md): the printed v_p scales as C^(2/3),
    the force balance it is derived from gives C^(5/3)."""
    base = MMParams()
    ratios = []
    for C in (1e-1, 1e-2, 1e-3):
        p = MMParams(u1=C * base.w**2 / (2 * base.b * base.t_R))
        ratios.append(printed(p)["vp_eq7"] / quasistatic(p)["vp"])
    assert ratios[0] > 5
    assert ratios[1] / ratios[0] == pytest.approx(10.0, rel=0.15)  # C^(2/3) / C^(5/3) = 1/C
    # eq. 7 is the algebraic combination of the printed v1 and v2 (internally consistent)
    pr = printed(base)
    assert pr["vp"] == pytest.approx(pr["vp_eq7"], rel=1e-12)
    # while the printed lateral extension (eq. 8) agrees with the exact one to O(B^2)
    q = quasistatic(base)
    assert pr["dy1_exactR"] == pytest.approx(q["dy1"], rel=0.02)


def test_theory_json_keys_and_zero_at_A1():
    r = all_forms(MMParams())
    for key in ("vp_quasistatic", "dx_over_d0_quasistatic", "vp_printed", "vp_expansion", "dy1", "dy2"):
        assert math.isfinite(r[key])
    r1 = all_forms(MMParams(A=1.0))
    assert abs(r1["vp_quasistatic"]) < 1e-12 and abs(r1["vp_printed"]) < 1e-12
    rr = all_forms(MMParams(u1=-40.0))
    assert rr["vp_quasistatic"] == pytest.approx(-r["vp_quasistatic"])
    assert rr["vp_printed"] == pytest.approx(-r["vp_printed"])
