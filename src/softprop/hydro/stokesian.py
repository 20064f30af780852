r"""Stokesian bead dynamics in a time-periodic channel flow (paper eq. 4).

.. math:: \dot{\mathbf r}_i = \mathbf u(\mathbf r_i, t) + \sum_j \mathsf H_{ij}\mathbf F_j,
          \qquad \mathbf F_j = -\nabla_j E .

:class:`StokesianSystem` is the right-hand side (a pure function of t and x);
:func:`run` drives it over whole periods, section by section, so that no step
crosses a switch of the waveform, and records what the analysis needs: centre
samples, bead snapshots, local minima of x_c(t) (located from the sign change of
the centre velocity), per-section velocities and extensions, step counts.

Phase fast-forward
------------------
The flow does not depend on x and the mobility is translation invariant, so once
the shape is steady inside a constant section the rest of the section is a pure
translation. With ``fast_forward = tol > 0`` the driver samples the centre
velocity every t_R/4, estimates from the last three samples how much it will
still change (geometric/exponential approach), and jumps to the section end once
that change times the skipped time is below ``tol * d0``; the jump uses the
extrapolated steady velocity. ``tol`` is thus the error budget of the skipped
displacement per section in units of the particle diameter.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from softprop.errors import ParameterError, SimulationError
from softprop.flows.profiles import PlanePoiseuille
from softprop.flows.waveforms import Waveform
from softprop.hydro.integrators import INTEGRATORS
from softprop.hydro.mobility import Mobility
from softprop.particles.base import ParticleType


@numba.njit(cache=True)
def _step_stats(x, k1, x_new):
    """Centre x of x, mean velocity of k1, and the largest bead distance from the centre of x_new
    (inf if x_new is not finite): one pass instead of several numpy reductions per step."""
    n = x.shape[1]
    xc = 0.0
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    for i in range(n):
        xc += x[0, i]
        v0 += k1[0, i]
        v1 += k1[1, i]
        v2 += k1[2, i]
        c0 += x_new[0, i]
        c1 += x_new[1, i]
        c2 += x_new[2, i]
    c0 /= n
    c1 /= n
    c2 /= n
    spread = 0.0
    for i in range(n):
        d = max(abs(x_new[0, i] - c0), abs(x_new[1, i] - c1), abs(x_new[2, i] - c2))
        if not (d <= spread):
            spread = d if d == d else np.inf
    return xc / n, v0 / n, v1 / n, v2 / n, spread


class StokesianSystem:
    """Right-hand side dx/dt = u(x, t) + H(x) F(x) for one particle.

    Parameters
    ----------
    particle : ParticleType
    profile : PlanePoiseuille
    waveform : Waveform
    mobility : Mobility
    """

    def __init__(self, particle: ParticleType, profile: PlanePoiseuille, waveform: Waveform, mobility: Mobility):
        self.particle = particle
        self.profile = profile
        self.waveform = waveform
        self.mobility = mobility
        self._F = np.zeros((3, particle.n_beads))
        self.n_eval = 0

    def velocity(self, x: np.ndarray, amp: float) -> np.ndarray:
        """Bead velocities (3, N) at flow amplitude ``amp``."""
        self.n_eval += 1
        F = self.particle.forces(x, self._F)
        v = np.empty_like(x)
        self.mobility.apply(x, F, v)
        self.profile.add_velocity(x, amp, v)
        return v

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.velocity(x, self.waveform(t))


@dataclass
class RunState:
    """Everything a run accumulates; checkpointed at every period end."""

    t: float
    x: np.ndarray
    period: int = 0
    steps: int = 0
    rejected: int = 0
    skipped_time: float = 0.0
    skipped_steps: float = 0.0
    sample_t: list = field(default_factory=list)
    sample_c: list = field(default_factory=list)
    sample_dy: list = field(default_factory=list)
    snap_t: list = field(default_factory=list)
    snap_x: list = field(default_factory=list)
    minima_t: list = field(default_factory=list)
    minima_x: list = field(default_factory=list)
    strobe_x: list = field(default_factory=list)
    sections: list = field(default_factory=list)
    next_sample: int = 0
    wall_s: float = 0.0
    #: the minima detector's last centre-velocity sample (t, v_cx, x_c); empty before the first step
    minima_prev: list = field(default_factory=list)
    #: the adaptive step-size controller's next trial step (nan: none yet)
    h_adapt: float = math.nan
    #: right-hand-side evaluations (Stokesian) over every process that worked on this run
    n_eval: int = 0
    #: the PI drive's integral of the velocity error (lattice runs)
    drive_integral: float = 0.0

    def to_arrays(self) -> dict:
        return {
            "t": self.t, "x": self.x, "period": self.period, "steps": self.steps, "rejected": self.rejected,
            "skipped_time": self.skipped_time, "skipped_steps": self.skipped_steps,
            "sample_t": np.asarray(self.sample_t, float), "sample_c": np.asarray(self.sample_c, float).reshape(-1, 3),
            "sample_dy": np.asarray(self.sample_dy, float),
            "snap_t": np.asarray(self.snap_t, float),
            "snap_x": np.asarray(self.snap_x, float).reshape(-1, 3, self.x.shape[1]),
            "minima_t": np.asarray(self.minima_t, float), "minima_x": np.asarray(self.minima_x, float),
            "strobe_x": np.asarray(self.strobe_x, float),
            "sections": np.asarray(self.sections, float).reshape(-1, 8),
            "next_sample": self.next_sample, "wall_s": self.wall_s,
            "minima_prev": np.asarray(self.minima_prev, float).reshape(-1), "h_adapt": self.h_adapt,
            "n_eval": self.n_eval, "drive_integral": self.drive_integral,
        }

    @classmethod
    def from_arrays(cls, d: dict) -> "RunState":
        s = cls(t=float(d["t"]), x=np.ascontiguousarray(d["x"], float))
        for k in ("period", "steps", "rejected", "next_sample", "n_eval"):
            setattr(s, k, int(d[k]))
        for k in ("skipped_time", "skipped_steps", "wall_s", "h_adapt", "drive_integral"):
            setattr(s, k, float(d[k]))
        mp = np.asarray(d["minima_prev"], float).reshape(-1)
        if mp.size not in (0, 3):
            raise ValueError(f"minima_prev has {mp.size} values, expected 0 or 3")
        s.minima_prev = [float(v) for v in mp]
        s.sample_t = list(np.asarray(d["sample_t"]))
        s.sample_c = [np.asarray(r) for r in np.asarray(d["sample_c"])]
        s.sample_dy = list(np.asarray(d["sample_dy"]))
        s.snap_t = list(np.asarray(d["snap_t"]))
        s.snap_x = [np.asarray(r) for r in np.asarray(d["snap_x"])]
        s.minima_t = list(np.asarray(d["minima_t"]))
        s.minima_x = list(np.asarray(d["minima_x"]))
        s.strobe_x = list(np.asarray(d["strobe_x"]))
        s.sections = [list(r) for r in np.asarray(d["sections"])]
        return s


#: columns of RunState.sections
SECTION_COLUMNS = ("period", "index", "t0", "t1", "amplitude", "v_end", "v_mean", "dy_end")


@dataclass(frozen=True)
class DriverOptions:
    """Numerical options of :func:`run` (validated by softprop.config)."""

    integrator: str = "euler"
    dt: float = 1e-3
    rtol: float = 1e-7
    fast_forward: float = 0.0
    samples_per_period: int = 400
    snapshot_every: int = 10
    max_steps: int = 100_000_000
    blowup_factor: float = 1e3
    check_every: int = 50


def record_samples(state, opts, T, t0, x0, t1, x1):
    """Record centre samples (and snapshots) on the uniform grid inside (t0, t1]."""
    dts = T / opts.samples_per_period
    while True:
        ts = state.next_sample * dts
        if ts > t1 * (1 + 1e-13) + 1e-300:
            break
        if ts < t0 - 1e-12 * max(1.0, abs(t0)):
            state.next_sample += 1
            continue
        w = 0.0 if t1 == t0 else (ts - t0) / (t1 - t0)
        xs = (1.0 - w) * x0 + w * x1
        state.sample_t.append(ts)
        state.sample_c.append(xs.mean(axis=1))
        state.sample_dy.append(float(xs[1].max() - xs[1].min()))
        if state.next_sample % opts.snapshot_every == 0:
            state.snap_t.append(ts)
            state.snap_x.append(xs.copy())
        state.next_sample += 1


def run(system: StokesianSystem, periods: int, opts: DriverOptions, state: RunState | None = None,
        on_period=None, on_blowup=None, progress=None) -> RunState:
    """Integrate ``periods`` flow periods.

    Parameters
    ----------
    system : StokesianSystem
    periods : int
        Number of flow periods to run (in total, counting those in ``state``).
    opts : DriverOptions
    state : RunState, optional
        Resume from this state (checkpoint); default: the undeformed particle at
        the origin at t = 0.
    on_period : callable(RunState), optional
        Called after every completed period (checkpointing).
    on_blowup : callable(RunState) -> path, optional
        Called with the last good state when the run blows up; returns where it
        was written.
    progress : callable(float), optional
        Called with the completed fraction, at most every ~0.1 s.

    Returns
    -------
    RunState
    """
    if opts.integrator not in INTEGRATORS:
        raise ParameterError("integrator", f"must be one of {sorted(INTEGRATORS)}, got {opts.integrator!r}")
    scheme = INTEGRATORS[opts.integrator]
    wf = system.waveform
    T = wf.period
    sections = wf.sections()
    particle = system.particle
    d0 = particle.d0
    t_R = particle.relaxation_time(system.mobility.eta)
    if opts.fast_forward > 0 and any(s.amplitude is None for s in sections):
        raise ParameterError("fast_forward", "needs a piecewise-constant waveform (rectangular); set it to 0")
    if state is None:
        state = RunState(t=0.0, x=particle.instance())
        state.strobe_x.append(float(state.x[0].mean()))
        record_samples(state, opts, T, 0.0, state.x, 0.0, state.x)
    wall0 = time.perf_counter()
    wall_last = wall0
    x = state.x
    x_last_good, t_last_good = x, state.t
    # previous centre velocity sample, for minima detection: (t, vcx, xc); part of the state so that a
    # resumed run finds a minimum at the first switch exactly as an uninterrupted one does
    prev = tuple(state.minima_prev) if state.minima_prev else None
    h_adapt = state.h_adapt if math.isfinite(state.h_adapt) else None
    system.n_eval = state.n_eval
    for p in range(state.period, periods):
        for sec in sections:
            ts, te = p * T + sec.t0, p * T + sec.t1
            amp = sec.amplitude
            if amp is None:
                f = system.rhs
            else:
                def f(t, xx, _a=amp):
                    return system.velocity(xx, _a)
            t = ts
            x_sec0 = float(x[0].mean())
            k1 = None
            ff_hist = []
            ff_next = ts
            if scheme.adaptive:
                h = h_adapt if h_adapt is not None else min(te - ts, 1e-2 * t_R)
            else:
                n_steps = max(1, math.ceil((te - ts) / opts.dt - 1e-9))
                h = (te - ts) / n_steps
            while t < te - 1e-12 * max(1.0, abs(te)):
                h_try = min(h, te - t)
                x_new, err, k1, k_last = scheme.step(f, t, x, h_try, k1)
                if scheme.adaptive:
                    en = float(np.max(np.abs(err))) / (opts.rtol * d0)
                    if not math.isfinite(en) or en > 1.0:
                        state.rejected += 1
                        fac = 0.2 if not math.isfinite(en) else max(0.2, 0.9 * en ** (-0.2))
                        h = h_try * fac
                        if h < 1e-14 * max(1.0, T):
                            _blowup(state, x, t, on_blowup, "adaptive step size underflow")
                        continue
                    fac = 5.0 if en == 0 else min(5.0, max(0.2, 0.9 * en ** (-0.2)))
                    h = h_try * fac
                    if h_try < te - t:
                        h_adapt = h
                xc_now, vcx, _, _, spread = _step_stats(x, k1, x_new)
                # local minimum of x_c: centre x-velocity crosses from < 0 to >= 0
                if prev is not None and prev[1] < 0.0 <= vcx:
                    t_a, v_a, x_a = prev
                    w = v_a / (v_a - vcx) if vcx != v_a else 0.0
                    tm = t_a + w * (t - t_a)
                    # the minimum of a parabola through the two velocity samples
                    xm = x_a + v_a * (tm - t_a) * 0.5
                    state.minima_t.append(tm)
                    state.minima_x.append(min(xm, x_a, xc_now))
                prev = (t, vcx, xc_now)
                if not spread <= opts.blowup_factor * d0:
                    _blowup(state, x, t, on_blowup, f"non-finite or exploding bead positions at t = {t + h_try:.6g}")
                record_samples(state, opts, T, t, x, t + h_try, x_new)
                t += h_try
                x = x_new
                state.steps += 1
                state.t = t
                state.x = x
                k1 = k_last
                if particle.faces is not None and state.steps % opts.check_every == 0:
                    why = particle.check(x)
                    if why is not None:
                        _blowup(state, x_last_good, t_last_good, on_blowup, f"{why} at step {state.steps}")
                    x_last_good, t_last_good = x, t
                if state.steps >= opts.max_steps:
                    _blowup(state, x, t, on_blowup, f"max_steps = {opts.max_steps} reached")
                # phase fast-forward: sample the centre velocity every t_R/4; from the last three samples
                # estimate the geometric (exponential) approach to the steady velocity, and jump once
                # the error of the skipped displacement is below tol * d0
                if opts.fast_forward > 0 and t - ts > t_R and t < te and t >= ff_next:
                    ff_next = t + 0.25 * t_R
                    if k1 is None:
                        k1 = system.velocity(x, amp)
                    vnow = k1.mean(axis=1)
                    ff_hist.append(vnow)
                    # the shape must be steady too: the beads' velocities relative to the centre would
                    # deform the particle by more than tol * d0 within t_R otherwise (a transient such as
                    # the flip of the MM can hold the centre velocity momentarily stationary)
                    deforming = np.abs(k1 - vnow[:, None]).max() * t_R > opts.fast_forward * d0
                    if deforming:
                        ff_hist = []
                    elif len(ff_hist) >= 3:
                        jump = steady_jump(ff_hist[-3:], te - t, 0.25 * t_R, opts.fast_forward * d0)
                        if jump is not None:
                            x_jump = np.ascontiguousarray(x + jump[:, None])
                            record_samples(state, opts, T, t, x, te, x_jump)
                            state.skipped_time += te - t
                            state.skipped_steps += (te - t) / h_try
                            x, t = x_jump, te
                            state.t, state.x = t, x
                            k1 = None
                            break
                if progress is not None:
                    now = time.perf_counter()
                    if now - wall_last > 0.1:
                        wall_last = now
                        progress(t / (periods * T))
            t = te
            v_end = float(system.velocity(x, wf(te - 1e-12 * T) if amp is None else amp)[0].mean())
            # the centre velocity is discontinuous at a switch (Stokes flow has no inertia): the
            # last sample of a section is its end, so a minimum at the switch is found exactly
            prev = (te, v_end, float(x[0].mean()))
            close_section(state, p, sec, ts, te, x, x_sec0, v_end)
        state.h_adapt = math.nan if h_adapt is None else h_adapt
        state.n_eval = system.n_eval
        wall0 = close_period(state, p, x, wall0, on_period, prev)
    if progress is not None:
        progress(1.0)
    return state


def close_section(state, p, sec, ts, te, x, x_sec0, v_end) -> None:
    """Append the section record (columns SECTION_COLUMNS)."""
    amp = np.nan if sec.amplitude is None else sec.amplitude
    state.sections.append([p, sec.index, ts, te, amp, v_end, (float(x[0].mean()) - x_sec0) / (te - ts),
                           float(x[1].max() - x[1].min())])


def close_period(state, p, x, wall0, on_period, minima_prev) -> float:
    """Book-keeping after period p (stroboscopic sample, the minima detector's last sample ``minima_prev``,
    wall time, checkpoint); returns the new wall mark."""
    state.period = p + 1
    state.minima_prev = list(minima_prev) if minima_prev is not None else []
    state.strobe_x.append(float(x[0].mean()))
    state.wall_s += time.perf_counter() - wall0
    if on_period is not None:
        on_period(state)
    return time.perf_counter()


def steady_jump(v3, T_skip, dt_s, tol_len):
    """Displacement over the skipped time T_skip, or None if not yet steady enough.

    v3: centre velocities (3,) at three times spaced dt_s. With differences d1 = v1 - v0, d2 = v2 - v1 and
    ratio q = d2/d1 (|q| < 1 for a decaying transient), the velocity still changes by about
    |d2| |q|/(1 - |q|); that times T_skip must be below tol_len. The jump uses the Aitken-extrapolated steady
    velocity plus the remaining transient displacement (v2 - v_inf) tau, tau = -dt_s / ln|q|.
    """
    v0, v1, v2 = v3
    d1 = v1 - v0
    d2 = v2 - v1
    disp = np.empty(3)
    for c in range(3):
        if d2[c] == 0.0:
            disp[c] = v2[c] * T_skip
            continue
        if d1[c] == 0.0:
            return None
        q = d2[c] / d1[c]
        if not abs(q) < 0.95:
            return None
        rest = abs(d2[c]) * abs(q) / (1.0 - abs(q))
        if rest * T_skip > tol_len:
            return None
        v_inf = v2[c] + d2[c] * q / (1.0 - q)
        tau = -dt_s / np.log(abs(q)) if q > 0 else 0.0
        disp[c] = v_inf * T_skip + (v2[c] - v_inf) * tau * (1.0 - np.exp(-T_skip / tau) if tau > 0 else 0.0)
    return disp


def _blowup(state, x, t, on_blowup, why):
    state.x = x
    state.t = t
    path = on_blowup(state) if on_blowup is not None else None
    raise SimulationError(f"run stopped at t = {t:.6g} (step {state.steps}): {why}", path)
