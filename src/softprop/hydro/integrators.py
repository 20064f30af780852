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
    adaptive = False

    def step(self, f, t, x, h, k1=None):  # pragma: no cover - abstract
        raise NotImplementedError


class Euler(Scheme):
    """Explicit Euler, the paper's scheme (order 1)."""

    name = "euler"
    order = 1

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        return x + h * k1, None, k1, None


class Heun(Scheme):
    """Explicit trapezoidal rule (order 2)."""

    name = "heun"
    order = 2

    def step(self, f, t, x, h, k1=None):
        if k1 is None:
            k1 = f(t, x)
        k2 = f(t + h, x + h * k1)
        return x + 0.5 * h * (k1 + k2), None, k1, None


class RK4(Scheme):
    """Classical fourth-order Runge-Kutta."""

    name = "rk4"
    order = 4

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
