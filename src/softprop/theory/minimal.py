r"""Quasi-static theory of the minimal model (supplement, last section).

Free draining, no walls, T_{1,2} >> t_R: in each section the MM takes its steady
V shape, described by R = r/b and the opening angle phi, and all beads move with
one velocity v. The supplement's force balance gives

.. math:: \sin\varphi = \frac{2}{3R-1}, \qquad
          g(R) \equiv \cos\varphi\,(R-1) - \frac{C}{6} R^2 \sin^2\varphi = 0,

with C = 2|u~| zeta b / (k w^2) (this is eq. S-elimin-phi). Since the spring
forces sum to zero, v is the mean of the three beads' flow velocities,

.. math:: v = \tilde u \left[1 - \tfrac{2}{3}\,\frac{h^2}{w^2}\right],
          \qquad h = b R \sin\varphi = \Delta y / 2 .

Three levels are implemented:

* :func:`quasistatic` (b): solve g(R) = 0 exactly (Brent), then v_1, v_2,
  v_p = (v_1 + A v_2)/(A + 1) and Delta y_{1,2}.
* :func:`expansion` (c): the small-deformation expansion derived here from the
  same equations, eps0 = (C/(6 sqrt 3))^{2/3},
  h^2/b^2 = 1 - eps0 + (5/3) eps0^2 + O(eps0^3) (``order`` 1 or 2); at leading
  order v_p = b C_1 (eps0_1 - eps0_2) / (3 t_R (A + 1)), i.e. v_p ~ C_1^{5/3}.
* :func:`printed` (a): the paper's eqs. (7), (S-v1), (S-v2), (8) verbatim.
  Its v_1, v_2 carry a factor sqrt(1 + 2/(3 eps/2 + 1)) -> sqrt 3 where the
  force balance has cos(phi) ~ sqrt(3 eps) -> 0, so the printed v_p scales as
  C_1^{2/3} and overestimates the propulsion by an order of magnitude at the
  paper's parameters (docs/theory_minimal_model.md). Delta y of eq. (8) is right.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields

from scipy.optimize import brentq

from softprop.analysis.observables import velocity_for_capillary
from softprop.errors import ParameterError


#: largest capillary number of the closed forms: eps0(C) = (C / (6 sqrt 3))^(2/3) < 1
C_MAX = 6.0 * math.sqrt(3.0)


@dataclass(frozen=True)
class MMParams:
    """Minimal-model parameters (simulation units).

    ``u2`` defaults to -u1/A (non-progressing flow).
    """

    eta: float = 1.0
    a: float = 0.1
    b: float = 2.0
    k: float = 60.0
    w: float = 3.0
    u1: float = 40.0
    A: float = 2.0
    T1: float = 0.6
    u2: float | None = None

    def __post_init__(self):
        for name in ("eta", "a", "b", "k", "w", "A", "T1"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise ParameterError(name, f"must be in (0, inf), got {v!r}")
        if not (isinstance(self.u1, (int, float)) and math.isfinite(self.u1) and self.u1 != 0):
            raise ParameterError("u1", f"must be a finite non-zero velocity, got {self.u1!r}")
        if self.u2 is not None and not (isinstance(self.u2, (int, float)) and math.isfinite(self.u2)):
            raise ParameterError("u2", f"must be a finite velocity, got {self.u2!r}")
        # each value finite, a derived one may not be (k = 1e-320: t_R = inf, which made C1 = inf and the limit
        # of u1 read "|u1| < 0"): the derived scales are checked first, naming the parameter that produced them
        self._derived_positive("zeta = 6 pi eta a", self.zeta, ("eta", "a"))
        self._derived_positive("t_R = 6 pi eta a / k", self.t_R, ("eta", "a", "k"))
        self._derived_positive("w^2", self.w * self.w, ("w",))
        for label, C, names in (("C1", self.C1, ("u1", "b", "w", "k", "eta", "a")),
                                ("C2", self.C2, ("u2" if self.u2 is not None else "A", "u1", "b", "w", "k", "eta",
                                                 "a"))):
            if not math.isfinite(C):
                self._refuse(names, f"gives {label} = 2 |u| b t_R / w^2 = {C:.4g}; the closed forms need a finite "
                                    f"C < 6 sqrt(3) = {C_MAX:.4g}")
        if not (math.isfinite(self.U2) and self.U2 != 0):
            self._refuse(("u2",) if self.u2 is not None else ("A", "u1"),
                         f"gives u2 = -u1/A = {self.U2:.4g}; the closed forms need a finite non-zero backward "
                         "velocity")
        # the order-1 expansion h^2 = b^2 (1 - eps0(C)) needs eps0(C) < 1, i.e. C < 6 sqrt(3): beyond it the
        # small-deformation picture (and the printed forms built on it) has no meaning
        u_max = velocity_for_capillary(C_MAX, self.b, self.t_R, self.w)
        if not (math.isfinite(u_max) and u_max >= sys.float_info.min):
            # no u1 > 0 qualifies: the scales (b, w, t_R) are the cause, not u1
            self._refuse(("b", "w", "k", "eta", "a"), f"gives a largest |u1| of {u_max:.3g} for C < 6 sqrt(3) "
                                                      f"(u = C w^2 / (2 b t_R)); no flow qualifies")
        if not self.C1 < C_MAX:
            raise ParameterError("u1", f"gives C1 = {self.C1:.4g}; the closed forms need C < 6 sqrt(3) = "
                                       f"{C_MAX:.4g}, i.e. |u1| < {u_max:.6g}")
        if not self.C2 < C_MAX:
            name = "A" if self.u2 is None else "u2"
            rng = (f"A > |u1| / {u_max:.6g} = {abs(self.u1) / u_max:.4g}" if self.u2 is None
                   else f"|u2| < {u_max:.6g}")
            raise ParameterError(name, f"gives C2 = {self.C2:.4g}; the closed forms need C < {C_MAX:.4g}, i.e. {rng}")

    def culprit(self, names) -> str:
        """Of ``names``, the parameter farthest (in decades) from the paper's value: the one that made a derived
        quantity degenerate (a value far from the paper's is what a user typed on purpose, or by mistake)."""
        defaults = {f.name: f.default for f in fields(self)}

        def decades(n):
            v, d = getattr(self, n), defaults.get(n)
            if v is None or d is None:
                return -1.0
            v = abs(v)
            return abs(math.log10(v) - math.log10(abs(d))) if v > 0 and math.isfinite(v) else math.inf

        return max(names, key=decades)

    def _refuse(self, names, what: str):
        given = ", ".join(f"{n} = {getattr(self, n):.4g}" for n in ("eta", "a", "b", "k", "w", "u1", "A")
                          if getattr(self, n) is not None)
        raise ParameterError(self.culprit(names), f"{what} ({given})")

    def _derived_positive(self, label: str, v: float, names) -> None:
        if not (math.isfinite(v) and v >= sys.float_info.min):
            self._refuse(names, f"gives {label} = {v:.4g}; the closed forms need a finite positive (normal) value")

    @property
    def zeta(self) -> float:
        return 6 * math.pi * self.eta * self.a

    @property
    def t_R(self) -> float:
        return self.zeta / self.k

    @property
    def U2(self) -> float:
        return -self.u1 / self.A if self.u2 is None else self.u2

    @property
    def T(self) -> float:
        return self.T1 * (1 + self.A)

    def C(self, u: float) -> float:
        """Capillary number 2|u| b t_R / w^2 (r0 = b for the MM)."""
        return 2 * abs(u) * self.b * self.t_R / self.w**2

    @property
    def C1(self) -> float:
        return self.C(self.u1)

    @property
    def C2(self) -> float:
        return self.C(self.U2)


def steady_R(C: float) -> float:
    """Exact root R = r/b > 1 of the supplement's steady-state equation for capillary number C."""
    if C == 0:
        return 1.0

    def g(R):
        s = 2.0 / (3.0 * R - 1.0)
        c = math.sqrt(max(0.0, 1.0 - s * s))
        return c * (R - 1.0) - C / 6.0 * R * R * s * s

    # g(1) = -C/6 < 0 and g(R) ~ R - 1 - 2C/27 > 0 for large R
    return brentq(g, 1.0, 2.0 + C, xtol=1e-15, rtol=1e-15, maxiter=200)


def half_height(C: float, b: float) -> float:
    """h = b R sin(phi) of the steady shape: half the lateral extension Delta y."""
    R = steady_R(C)
    return b * R * 2.0 / (3.0 * R - 1.0)


def _section_velocity(u: float, h: float, w: float) -> float:
    return u * (1.0 - 2.0 / 3.0 * h * h / (w * w))


def _compose(p: MMParams, v1: float, v2: float, dy1: float, dy2: float, method: str) -> dict:
    vp = (v1 * p.T1 + v2 * p.A * p.T1) / p.T
    d0 = 2 * p.b
    return {"method": method, "C1": p.C1, "C2": p.C2, "v1": v1, "v2": v2, "vp": vp, "dx": vp * p.T,
            "dx_over_d0": vp * p.T / d0, "dy1": dy1, "dy2": dy2,
            "v1_over_u1": v1 / p.u1, "v2_over_u2": v2 / p.U2}


def quasistatic(p: MMParams) -> dict:
    """Exact quasi-static solution (b): the nonlinear steady shape solved numerically."""
    h1 = half_height(p.C1, p.b)
    h2 = half_height(p.C2, p.b)
    return _compose(p, _section_velocity(p.u1, h1, p.w), _section_velocity(p.U2, h2, p.w), 2 * h1, 2 * h2,
                    "quasistatic")


def eps0(C: float) -> float:
    """Leading-order deformation R - 1 = (C / (6 sqrt 3))^(2/3) (= B/6 of the paper)."""
    return (C / (6.0 * math.sqrt(3.0))) ** (2.0 / 3.0)


def expansion(p: MMParams, order: int = 2) -> dict:
    """Small-deformation expansion (c), consistent with the same force balance.

    h^2/b^2 = 1 - e + (5/3) e^2 (order 2) or 1 - e (order 1), e = eps0(C).
    """
    if order not in (1, 2):
        raise ParameterError("order", f"must be 1 or 2, got {order!r}")

    def h2(C):
        e = eps0(C)
        return p.b**2 * (1 - e + (5.0 / 3.0 * e * e if order == 2 else 0.0))

    v1 = p.u1 * (1 - 2.0 / 3.0 * h2(p.C1) / p.w**2)
    v2 = p.U2 * (1 - 2.0 / 3.0 * h2(p.C2) / p.w**2)
    return _compose(p, v1, v2, 2 * math.sqrt(h2(p.C1)), 2 * math.sqrt(h2(p.C2)), f"expansion{order}")


def printed(p: MMParams) -> dict:
    """The paper's closed forms, verbatim: eqs. (S-v1), (S-v2), (7) and (8)."""
    t_R = p.t_R
    kb_over_zeta = p.b / t_R
    c3 = 2.0 ** (1.0 / 3.0)

    def corr(C):
        return c3 / 3.0 * kb_over_zeta * C ** (2.0 / 3.0) * math.sqrt(1.0 + 2.0 / (c3 / 4.0 * C ** (2.0 / 3.0) + 1.0))

    v1 = p.u1 - math.copysign(corr(p.C1), p.u1)
    v2 = p.U2 + math.copysign(corr(p.C2), p.u1)
    B1 = (2 * p.C1**2) ** (1.0 / 3.0)
    B2 = (2 * p.C2**2) ** (1.0 / 3.0)

    def W(X):
        return math.sqrt(1.0 + 8.0 * X ** (2.0 / 3.0) / (4.0 * X ** (2.0 / 3.0) + B1))

    vp_eq7 = math.copysign(1.0, p.u1) * p.b / (3 * t_R) * B1 * (W(p.A) * p.A ** (1.0 / 3.0) - W(1.0)) / (p.A + 1)
    out = _compose(p, v1, v2, 2 * p.b * (1 - B1 / 12), 2 * p.b * (1 - B2 / 12), "printed")
    out["vp_eq7"] = vp_eq7
    out["dy1_exactR"] = 4 * p.b * (B1 / 6 + 1) / (B1 / 2 + 2)
    out["dy2_exactR"] = 4 * p.b * (B2 / 6 + 1) / (B2 / 2 + 2)
    return out


def all_forms(p: MMParams) -> dict:
    """The JSON of ``softprop theory minimal``: every value finite, or a ParameterError naming the parameter
    farthest from the paper's (never nan with exit status 0)."""
    names = ("eta", "a", "b", "k", "w", "u1", "A", "T1") + (("u2",) if p.u2 is not None else ())
    try:
        res = _all_forms(p)
    except (ZeroDivisionError, OverflowError, ValueError) as e:
        p._refuse(names, f"the closed forms fail with these parameters ({e})")
    bad = [k for k, v in _floats(res) if not math.isfinite(v)]
    if bad:
        p._refuse(names, f"the closed forms give {bad[0]} = {dict(_floats(res))[bad[0]]} with these parameters")
    return res


def _floats(d: dict, prefix: str = ""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _floats(v, f"{prefix}{k}.")
        elif isinstance(v, float):
            yield f"{prefix}{k}", v


def _all_forms(p: MMParams) -> dict:
    q = quasistatic(p)
    e = expansion(p, 2)
    e1 = expansion(p, 1)
    pr = printed(p)
    d0 = 2 * p.b
    return {
        "model": "minimal",
        "params": {"eta": p.eta, "a": p.a, "b": p.b, "k": p.k, "w": p.w, "u1": p.u1, "u2": p.U2, "A": p.A,
                   "T1": p.T1, "T2": p.A * p.T1},
        "d0": d0, "t_R": p.t_R, "C1": p.C1, "C2": p.C2,
        "vp_quasistatic": q["vp"],
        "dx_over_d0_quasistatic": q["dx_over_d0"],
        "vp_expansion": e["vp"],
        "dx_over_d0_expansion": e["dx_over_d0"],
        "vp_expansion_order1": e1["vp"],
        "vp_printed": pr["vp_eq7"],
        "dx_over_d0_printed": pr["vp_eq7"] * p.T / d0,
        "dy1": q["dy1"], "dy2": q["dy2"],
        "dy1_printed": pr["dy1"], "dy2_printed": pr["dy2"],
        "v1_quasistatic": q["v1"], "v2_quasistatic": q["v2"],
        "v1_printed": pr["v1"], "v2_printed": pr["v2"],
        "default": "quasistatic",
    }


def params_for_flow(values: dict, flow) -> MMParams:
    """The :class:`MMParams` of a resolved minimal-model configuration, for the waveforms the closed forms model.

    The closed forms describe one forward and one backward section of constant velocity: the rectangular pulse
    (u1, T1, A or u2), and a ``piecewise`` waveform of exactly two levels, which *is* that pulse
    (``levels = [l1, l2]``, ``durations = [d1, d2]`` relative to u1, T1 give u1' = l1 u1, T1' = d1 T1,
    A = d2 / d1 and, for a net flow, u2 = l2 u1). Every other waveform (``smoothed``, a rectangular one with
    ``tau_s > 0``, ``two_harmonic``, ``table``, a piecewise one of more than two levels) is refused with a
    ParameterError naming ``waveform``: the theory never returns the value of another waveform (issue 30, item
    2a: a piecewise [1, -0.25] x [1, 4] waveform gave the rectangular A = 2 value).

    Parameters
    ----------
    values : dict
        The flat resolved parameters (``RunConfig.flat()``): eta, a, b, k, w, u1, A, T1.
    flow : FlowConfig
        The resolved flow (waveform, tau_s, levels, durations, u2, allow_net_flow).
    """
    kw = {k: values[k] for k in ("eta", "a", "b", "k", "w", "u1", "A", "T1")}
    name = flow.waveform
    tau = getattr(flow, "tau_s", 0.0) or 0.0
    if name == "rectangular" and tau == 0:
        if flow.allow_net_flow:
            kw["u2"] = flow.U2
        return MMParams(**kw)
    if name == "piecewise" and flow.levels is not None and len(flow.levels) == 2 and tau == 0:
        (l1, l2), (d1, d2) = flow.levels, flow.durations
        kw.update(u1=l1 * kw["u1"], T1=d1 * kw["T1"], A=d2 / d1)
        if not math.isclose(l1 * d1, -l2 * d2, rel_tol=1e-12, abs_tol=0.0):
            kw["u2"] = l2 * values["u1"]  # a net flow (allow_net_flow): the second level as it is
        return MMParams(**kw)
    what = (f"piecewise with {len(flow.levels)} levels" if name == "piecewise" and flow.levels is not None
            else f"{name} with tau_s = {tau:g}" if tau > 0 else name)
    raise ParameterError("waveform", f"the closed forms model a two-section waveform of constant velocities "
                                     f"(rectangular with tau_s = 0, or piecewise with two levels), got {what}")
