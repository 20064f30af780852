"""Explicit time-integration schemes for dx/dt = f(t, x), in a registry.

Each scheme has ``order`` and ``adaptive``; :meth:`step` advances one step and
returns ``(x_new, err, k_first, k_last)``: ``err`` is the embedded error
estimate (an array like x) for adaptive schemes, else None; ``k_first`` is
f(t, x) (the bead velocities at the step start, which the driver uses for
event detection and the fast-forward); ``k_last`` is f(t+h, x_new) when the
scheme has it for free (first-same-as-last), else None.

The driver never steps across a discontinuity of the waveform: every section
boundary is a step boundary.
"""
from __future__ import annotations

import numpy as np


class Scheme:
    name = "scheme"
    order = 0
    #: right-hand sides per step (an adaptive scheme's per attempted step; RKC2's per instance)
    stages = 0
    adaptive = False
    #: the stability interval (-stability, 0] of h * lambda on the negative real axis (None: not a fixed bound)
    stability = None

    def step(self, f, t, x, h, k1=None):  # pragma: no cover - abstract
        raise NotImplementedError


class Euler(Scheme):
    """Explicit Euler, the paper's scheme (order 1)."""

    name = "euler"
    order = 1
    stages = 1
    stability = 2.0

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        return x + h * k1, None, k1, None


class Heun(Scheme):
    """Explicit trapezoidal rule (order 2)."""

    name = "heun"
    order = 2
    stages = 2
    stability = 2.0

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        k2 = f(t + h, x + h * k1)
        return x + 0.5 * h * (k1 + k2), None, k1, None


class RK4(Scheme):
    """Classical fourth-order Runge-Kutta."""

    name = "rk4"
    order = 4
    stages = 4
    stability = 2.785

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = f(t + h, x + h * k3)
        return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4), None, k1, None


class DormandPrince(Scheme):
    """Dormand-Prince 5(4) with embedded error estimate and FSAL (adaptive, order 5)."""

    name = "dopri5"
    order = 5
    stages = 7  # six new right-hand sides per accepted step (first same as last)
    adaptive = True
    c = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
    a = [
        [],
        [1 / 5],
        [3 / 40, 9 / 40],
        [44 / 45, -56 / 15, 32 / 9],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
        [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ]
    b = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
    b_low = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        ks = [k1]
        for s in range(1, 7):
            xs = x.copy()
            for j, aij in enumerate(self.a[s]):
                if aij != 0.0:
                    xs += (h * aij) * ks[j]
            ks.append(f(t + self.c[s] * h, xs))
        # stage 7 is evaluated at the 5th-order solution: x_new = xs of s = 6
        x_new = xs
        err = h * sum((self.b[j] - self.b_low[j]) * ks[j] for j in range(7) if self.b[j] != self.b_low[j])
        return x_new, err, k1, ks[6]


INTEGRATORS: dict[str, Scheme] = {s.name: s for s in (Euler(), Heun(), RK4(), DormandPrince())}


class RKC2(Scheme):
    """Second-order Runge-Kutta-Chebyshev with ``stages`` stages and damping 2/13 (Sommeijer, Shampine & Verwer
    1997, J. Comput. Appl. Math. 88, 315): a stabilised explicit scheme whose stability interval on the negative
    real axis grows as ~0.65 stages^2, for mildly stiff problems with real spectra (a membrane relaxing in Stokes
    flow). Not in :data:`INTEGRATORS`: its stage count follows from the problem's spectral radius (see
    :meth:`for_rate`)."""

    name = "rkc2"
    order = 2

    def __init__(self, stages: int):
        if not (isinstance(stages, int) and stages >= 2):
            raise ValueError(f"RKC2 needs at least 2 stages, got {stages!r}")
        self.stages = s = stages
        eps = 2.0 / 13.0
        w0 = 1.0 + eps / s**2
        T, dT, ddT = np.zeros(s + 1), np.zeros(s + 1), np.zeros(s + 1)
        T[0], T[1], dT[1] = 1.0, w0, 1.0
        for j in range(2, s + 1):
            T[j] = 2 * w0 * T[j - 1] - T[j - 2]
            dT[j] = 2 * T[j - 1] + 2 * w0 * dT[j - 1] - dT[j - 2]
            ddT[j] = 4 * dT[j - 1] + 2 * w0 * ddT[j - 1] - ddT[j - 2]
        w1 = dT[s] / ddT[s]
        b = np.zeros(s + 1)
        b[2:] = ddT[2:] / dT[2:] ** 2
        b[0] = b[1] = b[2]
        self.mu1 = b[1] * w1
        self.coef = []
        c_prev2, c_prev = 0.0, self.mu1
        for j in range(2, s + 1):
            mu = 2 * b[j] * w0 / b[j - 1]
            nu = -b[j] / b[j - 2]
            mut = 2 * b[j] * w1 / b[j - 1]
            gam = -(1 - b[j - 1] * T[j - 1]) * mut
            c = mu * c_prev + nu * c_prev2 + mut + gam
            self.coef.append((mu, nu, mut, gam, c_prev))
            c_prev2, c_prev = c_prev, c
        #: the stability interval (-beta, 0] of h * lambda
        self.beta = self.stability = (w0 + 1) * ddT[s] / dT[s]

    @classmethod
    def for_rate(cls, h: float, rate: float, safety: float = 1.2) -> "RKC2":
        """The scheme with the fewest stages stable at step h for a spectral radius ``rate`` (times ``safety``)."""
        s = 2
        while cls(s).beta < safety * h * rate:
            s += 1
        return cls(s)

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        y0 = x
        y2 = x
        y1 = x + (self.mu1 * h) * k1
        for mu, nu, mut, gam, c in self.coef:
            fy = f(t + c * h, y1)
            y = (1 - mu - nu) * y0 + mu * y1 + nu * y2 + (mut * h) * fy + (gam * h) * k1
            y2, y1 = y1, y
        return y1, None, k1, None
