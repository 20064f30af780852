r"""Time dependence :math:`\tilde u(t)` of the channel flow amplitude.

A waveform is a small object (HOOMD-blue ``variant`` style): it maps time to the
centre-line velocity, knows its period, and lists the times inside one period at
which it is not smooth, so that integrators never step across a discontinuity.
Piecewise-constant waveforms also expose their constant *sections*, which the
phase fast-forward uses.

All quantities are in simulation units (length and time of the chosen model).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from softprop.errors import ParameterError


@dataclass(frozen=True)
class Section:
    """One interval of a period on which the waveform is smooth.

    Attributes
    ----------
    t0, t1 : float
        Start and end times relative to the period start (sim. time units).
    amplitude : float or None
        Constant centre-line velocity on the section, or None if it varies.
    index : int
        0 for the forward section, 1 for the backward one, ...
    """

    t0: float
    t1: float
    amplitude: float | None
    index: int


class Waveform:
    """Base class: zero-mean periodic amplitude :math:`\\tilde u(t)`.

    Subclasses implement :meth:`__call__`, :attr:`period` and :meth:`sections`.
    """

    name = "waveform"
    #: subclasses set this when their mean over a period is zero by construction
    period: float

    def __call__(self, t: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def sections(self) -> list[Section]:  # pragma: no cover - abstract
        raise NotImplementedError

    def integrate(self, f=None, n: int = 20001) -> float:
        """The integral over one period of ``f(u~(t))`` (``f`` maps an array of amplitudes to an array; the
        amplitude itself by default): exact on constant sections, composite Simpson on the others."""
        f = f or (lambda u: u)
        total = 0.0
        for s in self.sections():
            if s.amplitude is not None:
                total += float(np.ravel(f(np.array([s.amplitude])))[0]) * (s.t1 - s.t0)
                continue
            m = n if n % 2 == 1 else n + 1
            t = np.linspace(s.t0, s.t1, m)
            # evaluate strictly inside the section: the value on its ends belongs to neighbours
            eps = 1e-12 * (s.t1 - s.t0)
            t[0] += eps
            t[-1] -= eps
            y = np.asarray(f(np.array([self(ti) for ti in t])), float)
            h = (s.t1 - s.t0) / (m - 1)
            total += h / 3.0 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())
        return total

    def mean(self, n: int = 20001) -> float:
        """Mean amplitude over one period (:meth:`integrate`)."""
        return self.integrate(n=n) / self.period

    def peak(self) -> float:
        """Largest |amplitude| (used for capillary numbers and Mach checks)."""
        vals = []
        for s in self.sections():
            if s.amplitude is not None:
                vals.append(abs(s.amplitude))
            else:
                t = np.linspace(s.t0, s.t1, 2001)[1:-1]
                vals.append(max(abs(self(ti)) for ti in t))
        return max(vals)

    def check_zero_mean(self, allow_net_flow: bool = False) -> None:
        """Refuse a waveform with a net flow unless explicitly allowed."""
        m = self.mean()
        scale = self.peak()
        if not allow_net_flow and abs(m) > 1e-9 * scale:
            raise ParameterError(
                "waveform",
                f"mean amplitude over a period is {m:.6g} (not zero); set allow_net_flow=true "
                "to simulate a progressing flow on purpose",
            )


def _check_scales(u1: float, T1: float) -> None:
    """The velocity and time scale of a waveform: a finite non-zero u1, a finite positive T1."""
    if not (u1 != 0 and math.isfinite(u1)):
        raise ParameterError("u1", f"must be a finite non-zero velocity, got {u1}")
    if not (T1 > 0 and math.isfinite(T1)):
        raise ParameterError("T1", f"must be in (0, inf), got {T1}")


@dataclass(frozen=True)
class RectangularPulse(Waveform):
    r"""The paper's non-progressing rectangular pulse (eqs. 2-3).

    :math:`\tilde u = u_1` for :math:`t \in [0, T_1)`, :math:`\tilde u = u_2 = -u_1/A`
    for :math:`t \in [T_1, T_1 + A T_1)`, repeating.

    Parameters
    ----------
    u1 : float
        Forward centre-line velocity (sim. units). Its sign sets the direction;
        the paper uses u1 > 0, and u1 < 0 mirrors the problem.
    A : float
        Asymmetry T2/T1 = -u1/u2, > 0.
    T1 : float
        Duration of the forward section, > 0.
    u2 : float or None
        Backward velocity; by default -u1/A (zero mean). Any other value makes a
        progressing flow, refused unless ``allow_net_flow``.
    """

    u1: float
    A: float
    T1: float
    u2: float | None = None
    allow_net_flow: bool = False
    name = "rectangular"

    def __post_init__(self):
        if not (self.u1 != 0 and math.isfinite(self.u1)):
            raise ParameterError("u1", f"must be a finite non-zero velocity, got {self.u1}")
        if not (self.A > 0 and math.isfinite(self.A)):
            raise ParameterError("A", f"must be in (0, inf), got {self.A}")
        if not (self.T1 > 0 and math.isfinite(self.T1)):
            raise ParameterError("T1", f"must be in (0, inf), got {self.T1}")
        if self.u2 is not None:
            self.check_zero_mean(self.allow_net_flow)

    @property
    def U2(self) -> float:
        return -self.u1 / self.A if self.u2 is None else self.u2

    @property
    def T2(self) -> float:
        return self.A * self.T1

    @property
    def period(self) -> float:
        return self.T1 + self.T2

    def __call__(self, t: float) -> float:
        tau = t % self.period
        return self.u1 if tau < self.T1 else self.U2

    def sections(self) -> list[Section]:
        return [Section(0.0, self.T1, self.u1, 0), Section(self.T1, self.period, self.U2, 1)]


@dataclass(frozen=True)
class SmoothedPulse(Waveform):
    r"""Rectangular pulse with tanh-smoothed switches of width ``tau_s``.

    Mean zero by construction: the amplitude is
    :math:`\tilde u(t) = c\,[s(t) - \bar s]` with a smoothed indicator
    :math:`s` of the forward section and its period mean :math:`\bar s`;
    c is chosen so the plateau difference is :math:`u_1 - u_2`.
    """

    u1: float
    A: float
    T1: float
    tau_s: float
    name = "smoothed"

    def __post_init__(self):
        RectangularPulse(self.u1, self.A, self.T1)  # same validation
        if not (0 < self.tau_s < 0.5 * self.T1):
            raise ParameterError("tau_s", f"must be in (0, T1/2 = {0.5 * self.T1}), got {self.tau_s}")
        # the trapezoid rule is spectrally accurate for a smooth periodic function,
        # so this mean makes the waveform zero-mean to round-off
        tt = np.linspace(0.0, self.period, 8192, endpoint=False)
        object.__setattr__(self, "_sbar", float(np.mean([self._s(t) for t in tt])))

    @property
    def period(self) -> float:
        return self.T1 * (1 + self.A)

    def _s(self, tau: float) -> float:
        T = self.period
        w = self.tau_s
        # periodic sum of two tanh steps (the images at +-T matter only near the ends)
        val = 0.0
        for m in range(-3, 4):
            shift = m * T
            val += 0.5 * (math.tanh((tau - shift) / w) - math.tanh((tau - shift - self.T1) / w))
        return val

    def __call__(self, t: float) -> float:
        tau = t % self.period
        u2 = -self.u1 / self.A
        return (self.u1 - u2) * (self._s(tau) - self._sbar)

    def sections(self) -> list[Section]:
        return [Section(0.0, self.period, None, 0)]


@dataclass(frozen=True)
class TwoHarmonic(Waveform):
    r""":math:`\tilde u = U[\sin\omega t + \epsilon \sin(2\omega t + \phi)]`; zero mean.

    The second harmonic breaks the forward/backward symmetry (``epsilon`` ~ 0.3-0.5
    gives a fast-forward / slow-back shape for phi = -pi/2).
    """

    U: float
    period_: float
    epsilon: float = 0.4
    phi: float = -math.pi / 2
    name = "two_harmonic"

    def __post_init__(self):
        if not (self.U != 0 and math.isfinite(self.U)):
            raise ParameterError("U", f"must be finite and non-zero, got {self.U}")
        if not self.period_ > 0:
            raise ParameterError("period", f"must be in (0, inf), got {self.period_}")

    @property
    def period(self) -> float:
        return self.period_

    def __call__(self, t: float) -> float:
        w = 2 * math.pi / self.period_
        return self.U * (math.sin(w * t) + self.epsilon * math.sin(2 * w * t + self.phi))

    def sections(self) -> list[Section]:
        return [Section(0.0, self.period_, None, 0)]


def _net_flow_error(name: str, mean: float, allow_net_flow: bool, scale: float) -> None:
    if not allow_net_flow and abs(mean) > 1e-9 * scale:
        raise ParameterError(name, f"has a net flow: its mean centre-line velocity over a period is {mean:.6g} "
                                   "(not zero); set allow_net_flow=true to simulate a progressing flow on purpose")


@dataclass(frozen=True)
class PiecewiseConstant(Waveform):
    r"""K constant sections: :math:`\tilde u = u_1 \ell_i` for a time :math:`T_1 \tau_i`, repeating.

    Levels and durations are relative to the scales ``u1`` and ``T1`` (so that a waveform designed for one cell
    type maps onto another model by its capillary number and T1/t_R); the rectangular pulse is
    ``levels = (1, -1/A)``, ``durations = (1, A)``.

    Parameters
    ----------
    u1 : float
        Velocity scale (sim. units, non-zero): level 1 is the centre-line velocity u1.
    T1 : float
        Time scale (sim. units, > 0).
    levels : tuple of float, shape (K,)
        Section amplitudes in units of u1 (K >= 2, finite).
    durations : tuple of float, shape (K,)
        Section lengths in units of T1 (> 0).
    allow_net_flow : bool
        Accept sum(levels * durations) != 0.
    """

    u1: float
    T1: float
    levels: tuple[float, ...]
    durations: tuple[float, ...]
    allow_net_flow: bool = False
    name = "piecewise"

    def __post_init__(self):
        _check_scales(self.u1, self.T1)
        lv, du = tuple(map(float, self.levels)), tuple(map(float, self.durations))
        if len(lv) < 2:
            raise ParameterError("levels", f"needs at least 2 sections (forward and back), got {len(lv)}")
        if len(du) != len(lv):
            raise ParameterError("durations", f"must have one entry per level ({len(lv)}), got {len(du)}")
        if not all(math.isfinite(x) for x in lv) or not any(x != 0 for x in lv):
            raise ParameterError("levels", f"must be finite numbers, not all zero, got {list(lv)}")
        if not all(x > 0 and math.isfinite(x) for x in du):
            raise ParameterError("durations", f"must be in (0, inf) (units of T1), got {list(du)}")
        object.__setattr__(self, "levels", lv)
        object.__setattr__(self, "durations", du)
        _net_flow_error("levels", self.mean(), self.allow_net_flow, abs(self.u1) * max(map(abs, lv)))

    @property
    def period(self) -> float:
        return self.T1 * sum(self.durations)

    def sections(self) -> list[Section]:
        out, t = [], 0.0
        for i, (lv, du) in enumerate(zip(self.levels, self.durations)):
            t1 = self.period if i == len(self.levels) - 1 else t + du * self.T1
            out.append(Section(t, t1, self.u1 * lv, i))
            t = t1
        return out

    def __call__(self, t: float) -> float:
        tau = t % self.period
        for s in self.sections():
            if tau < s.t1:
                return s.amplitude
        return self.sections()[-1].amplitude

    def mean(self, n: int = 0) -> float:
        return self.u1 * sum(lv * du for lv, du in zip(self.levels, self.durations)) / sum(self.durations)

    def peak(self) -> float:
        return abs(self.u1) * max(abs(x) for x in self.levels)


@dataclass(frozen=True)
class Tabulated(Waveform):
    r"""A measured trace, linear between samples and periodic: :math:`\tilde u(T_1 \tau_k) = u_1 \ell_k`.

    Parameters
    ----------
    u1, T1 : float
        Velocity and time scales (sim. units).
    times : tuple of float, shape (M,)
        Sample times in units of T1, strictly increasing from 0; the last one is the period (its value must
        equal the first one's: the trace is periodic).
    values : tuple of float, shape (M,)
        Centre-line velocities in units of u1.
    allow_net_flow : bool
        Accept a trace whose mean (trapezoidal, exact for the linear interpolant) is not zero.

    Notes
    -----
    Each interval between samples is one section (``amplitude`` None, or its value where both ends agree), so
    integrators never step across a kink of the trace.
    """

    u1: float
    T1: float
    times: tuple[float, ...]
    values: tuple[float, ...]
    allow_net_flow: bool = False
    name = "table"

    def __post_init__(self):
        _check_scales(self.u1, self.T1)
        t, v = tuple(map(float, self.times)), tuple(map(float, self.values))
        if len(t) < 3 or len(v) != len(t):
            raise ParameterError("table", f"needs at least 3 samples with one value each, got {len(t)} times and "
                                          f"{len(v)} values")
        if not all(math.isfinite(x) for x in t + v):
            raise ParameterError("table", "times and values must be finite numbers")
        if t[0] != 0.0 or not all(b > a for a, b in zip(t, t[1:])):
            raise ParameterError("table", f"times must start at 0 and increase strictly, got {t[0]}, {t[1]}, ...")
        if not math.isclose(v[0], v[-1], rel_tol=1e-9, abs_tol=1e-12 * max(map(abs, v))):
            raise ParameterError("table", f"must be periodic: the last value ({v[-1]:.6g}) must equal the first "
                                          f"({v[0]:.6g}); the last time is the period")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)
        _net_flow_error("table", self.mean(), self.allow_net_flow, self.peak())

    @property
    def period(self) -> float:
        return self.T1 * self.times[-1]

    def sections(self) -> list[Section]:
        out = []
        for i in range(len(self.times) - 1):
            a, b = self.values[i], self.values[i + 1]
            t1 = self.period if i == len(self.times) - 2 else self.T1 * self.times[i + 1]
            out.append(Section(self.T1 * self.times[i], t1, self.u1 * a if a == b else None, i))
        return out

    def __call__(self, t: float) -> float:
        tau = (t % self.period) / self.T1
        return self.u1 * float(np.interp(tau, self.times, self.values))

    def mean(self, n: int = 0) -> float:
        return self.u1 * float(np.trapezoid(self.values, self.times)) / self.times[-1]

    def peak(self) -> float:
        return abs(self.u1) * max(abs(x) for x in self.values)


def read_trace(path) -> tuple[np.ndarray, np.ndarray, str, str]:
    """A pump trace from a CSV file: time and centre-line velocity columns, with their units.

    The header names both columns with a unit in brackets, ``t [ms], u [mm/s]`` (any pint unit of time and
    velocity), or ``t/T1, u/u1`` for a trace already relative to the scales; ``#`` lines are comments.

    Returns
    -------
    t, u : ndarray, shape (M,)
        The columns as given.
    t_unit, u_unit : str
        The units in the header ("T1" and "u1" for a relative trace).
    """
    import csv
    import re

    from softprop.errors import read_input_text

    text = read_input_text(path, "table", "CSV file")  # bounded, UTF-8, a regular or finite file
    try:
        rows = [r for r in csv.reader(line for line in text.splitlines() if line.strip()
                                      and not line.lstrip().startswith("#"))]
    except csv.Error as e:  # a field beyond csv's limit (131072 characters), an unterminated quote
        raise ParameterError("table", f"{path}: not a CSV table of time, velocity ({e})") from None
    if len(rows) < 4:
        raise ParameterError("table", f"{path}: needs a header and at least 3 rows of time, velocity")
    head = [h.strip() for h in rows[0]]
    if len(head) != 2:
        raise ParameterError("table", f"{path}: the header must name 2 columns (e.g. 't [ms], u [mm/s]'), got {head}")
    units = []
    for h, rel in zip(head, ("T1", "u1")):
        m = re.fullmatch(r"[^\[\]/]*\[(.+)\]", h)
        if m:
            units.append(m.group(1).strip())
        elif h.replace(" ", "").endswith("/" + rel):
            units.append(rel)
        else:
            raise ParameterError("table", f"{path}: column {h!r} needs a unit, e.g. 't [ms]' and 'u [mm/s]', or "
                                          "'t/T1' and 'u/u1' for a relative trace")
    if (units[0] == "T1") != (units[1] == "u1"):
        raise ParameterError("table", f"{path}: give both columns relative (t/T1, u/u1) or both with units")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError:
        raise ParameterError("table", f"{path}: every row must hold two numbers") from None
    if data.ndim != 2 or data.shape[1] != 2:
        raise ParameterError("table", f"{path}: every row must hold two numbers")
    return data[:, 0], data[:, 1], units[0], units[1]


@dataclass(frozen=True)
class Steady(Waveform):
    """A constant amplitude for a time ``duration`` (one 'period'): the sudden onset of a steady flow.

    Its mean is not zero: it is a net flow by construction and only used where that is the point
    (Fig. 2's start-up, validation in shear).
    """

    amplitude: float
    duration: float
    name = "steady"

    def __post_init__(self):
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ParameterError("duration", f"must be in (0, inf), got {self.duration}")

    @property
    def period(self) -> float:
        return self.duration

    def __call__(self, t: float) -> float:
        return self.amplitude

    def sections(self) -> list[Section]:
        return [Section(0.0, self.duration, self.amplitude, 0)]


WAVEFORMS = {"rectangular": RectangularPulse, "smoothed": SmoothedPulse, "two_harmonic": TwoHarmonic,
             "piecewise": PiecewiseConstant, "table": Tabulated, "steady": Steady}


#: the waveforms a run config can name, and the parameters each one uses (beside u1 and T1)
WAVEFORM_PARAMS = {"rectangular": ("A", "u2"), "smoothed": ("A", "tau_s"), "two_harmonic": ("A",),
                   "piecewise": ("levels", "durations"), "table": ("table_t", "table_u")}


def make_waveform(kind: str, u1: float, T1: float, *, A: float | None = None, u2: float | None = None,
                  tau_s: float | None = None, levels=None, durations=None, table_t=None, table_u=None,
                  allow_net_flow: bool = False) -> Waveform:
    """The waveform ``kind`` from the parameters it uses (:data:`WAVEFORM_PARAMS`); a parameter of another kind
    that is given (not None) is refused, so that conflicting options never pass silently.

    ``two_harmonic`` has the rectangular pulse's period T1 (1 + A) and amplitude u1.
    """
    given = {"A": A, "u2": u2, "tau_s": tau_s, "levels": levels, "durations": durations, "table_t": table_t,
             "table_u": table_u}
    if kind not in WAVEFORM_PARAMS:
        raise ParameterError("waveform", f"must be one of {', '.join(WAVEFORM_PARAMS)}, got {kind!r}")
    for k, v in given.items():
        if v is not None and k not in WAVEFORM_PARAMS[kind]:
            users = [w for w, ks in WAVEFORM_PARAMS.items() if k in ks]
            raise ParameterError(k, f"is not used by waveform={kind} (only by {', '.join(users)}); remove it")
    if kind == "rectangular":
        return RectangularPulse(u1, 2.0 if A is None else A, T1, u2, allow_net_flow)
    if kind == "smoothed":
        if not tau_s:
            raise ParameterError("tau_s", f"must be in (0, T1/2 = {0.5 * T1}) for waveform=smoothed")
        return SmoothedPulse(u1, 2.0 if A is None else A, T1, tau_s)
    if kind == "two_harmonic":
        return TwoHarmonic(u1, T1 * (1 + (2.0 if A is None else A)))
    if kind == "piecewise":
        if levels is None or durations is None:
            raise ParameterError("levels" if levels is None else "durations",
                                 "is required for waveform=piecewise (levels in units of u1, durations in units of "
                                 "T1, one per section)")
        return PiecewiseConstant(u1, T1, tuple(levels), tuple(durations), allow_net_flow)
    if table_t is None or table_u is None:
        raise ParameterError("table", "is required for waveform=table (a CSV file 't/T1, u/u1', or table_t and "
                                      "table_u)")
    return Tabulated(u1, T1, tuple(table_t), tuple(table_u), allow_net_flow)

