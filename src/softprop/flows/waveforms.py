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

    def mean(self, n: int = 20001) -> float:
        """Mean amplitude over one period (composite Simpson on each section)."""
        total = 0.0
        for s in self.sections():
            if s.amplitude is not None:
                total += s.amplitude * (s.t1 - s.t0)
                continue
            m = n if n % 2 == 1 else n + 1
            t = np.linspace(s.t0, s.t1, m)
            # evaluate strictly inside the section: the value on its ends belongs to neighbours
            eps = 1e-12 * (s.t1 - s.t0)
            t[0] += eps
            t[-1] -= eps
            y = np.array([self(ti) for ti in t])
            h = (s.t1 - s.t0) / (m - 1)
            total += h / 3.0 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())
        return total / self.period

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
WAVEFORMS = {"rectangular": RectangularPulse, "smoothed": SmoothedPulse, "two_harmonic": TwoHarmonic, "steady": Steady}
