r"""A membrane particle in the lattice-Boltzmann channel (immersed boundary), driven by a time-dependent
body force.

Step order (documented, as in Krüger et al. 2011): (1) membrane forces at the node positions X(t);
(2) force field = driving force density f(t) + spread nodal forces; (3) collide and stream (Guo forcing; the
fused kernel also outputs the velocity u(t) that entered this collision, half-force shift included);
(4) interpolate u(t) to the nodes; (5) move X(t + 1) = X(t) + U. A node moving more than 0.5 dx in a step, NaN
or Mach > 0.1 stops the run (last good state written).

Driving (:class:`Drive`): ``force`` applies f = 2 eta u~(t) / w^2, the force density whose steady plane
Poiseuille flow has centre-line velocity u~ (the fluid follows a switch on the viscous time
4 w^2 / (pi^2 nu), 1343 steps for 2w = 47, against T1 = 2e5 in the paper); ``pi`` adds a PI correction on the
measured cross-section mean velocity so that it tracks (2/3) u~(t) (sharper switches, and it compensates the
particle's drag).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from softprop.errors import ParameterError, SimulationError
from softprop.hydro.stokesian import (DriverOptions, RunState, close_period, close_section, record_samples,
                                      steady_jump)
from softprop.lbm.channel import Channel
from softprop.lbm.ibm import ImmersedBoundary


@dataclass
class Drive:
    """Body-force driver of u~(t).

    kind : 'force' (feed-forward 2 eta u~ / w^2) or 'pi' (plus PI control of the mean velocity)
    """

    kind: str = "force"
    kp: float = 2.0
    ki_steps: float = 0.0  # integral time in steps (0: the slowest viscous mode time)

    def __post_init__(self):
        if self.kind not in ("force", "pi"):
            raise ParameterError("drive", f"must be 'force' or 'pi', got {self.kind!r}")
        #: running sum of the mean-velocity error (PI); saved in the run state so that a resume is exact
        self.integral = 0.0

    def force(self, channel: Channel, target_centre: float) -> float:
        cfg = channel.cfg
        base = 2.0 * cfg.eta * target_centre / cfg.w**2
        if self.kind == "force":
            return base
        err = (2.0 / 3.0) * target_centre - float(channel.velocity[..., 0].mean())
        Ti = self.ki_steps or 4 * cfg.w**2 / (math.pi**2 * cfg.nu)
        self.integral += err
        return base + 2.0 * cfg.eta / cfg.w**2 * 1.5 * (self.kp * err + self.integral / Ti)


def run_lbm(particle, channel: Channel, waveform, periods: int, drive: Drive, opts: DriverOptions,
            ib: ImmersedBoundary, origin, state: RunState | None = None, on_period=None, on_blowup=None,
            progress=None) -> RunState:
    """Run ``periods`` flow periods (time step 1); sections as in the Stokesian driver.

    Phase fast-forward (``opts.fast_forward = tol > 0``): the walled channel is invariant under lattice
    translations along x, so once the particle (and with it the flow around it) is steady in a constant
    section, advancing m steps equals shifting the fluid and the particle by an integer n = v m lattice sites.
    The driver picks n = floor(v * remaining) and m = round(n / v); the position error of a jump is at most
    v/2 (< 1e-3 dx at the paper's velocities). Steadiness uses the Stokesian criteria with the relaxation time
    max(t_R, 5 tau_visc), tau_visc = 4 w^2 / (pi^2 nu).
    """
    T = waveform.period
    if abs(T - round(T)) > 1e-9 or any(abs(s.t1 - round(s.t1)) > 1e-9 for s in waveform.sections()):
        raise ParameterError("T1", "lattice runs need integer section lengths (in time steps)")
    d0 = particle.d0
    if state is None:
        state = RunState(t=0.0, x=particle.instance(origin))
        state.strobe_x.append(float(state.x[0].mean()))
        record_samples(state, opts, T, 0.0, state.x, 0.0, state.x)
    X = state.x
    F = np.zeros_like(X)
    U = np.zeros_like(X)
    prev = tuple(state.minima_prev) if state.minima_prev else None
    drive.integral = state.drive_integral
    last_good = (X.copy(), state.t)
    cfg = channel.cfg
    t_relax = max(particle.relaxation_time(cfg.eta), 5 * 4 * cfg.w**2 / (math.pi**2 * cfg.nu))
    wall0 = time.perf_counter()
    tick = wall0
    for p in range(state.period, periods):
        for sec in waveform.sections():
            ts, te = int(round(p * T + sec.t0)), int(round(p * T + sec.t1))
            x_sec0 = float(X[0].mean())
            ff_hist, ff_next = [], ts + t_relax
            n = ts
            while n < te:
                amp = sec.amplitude if sec.amplitude is not None else waveform(n)
                particle.forces(X, F)
                channel.force[...] = 0.0
                channel.force[..., 0] = drive.force(channel, amp)
                ib.spread(F, X, channel.force)
                try:
                    channel.step(1, check_every=opts.check_every)
                except SimulationError as e:
                    _fail(state, last_good, on_blowup, str(e))
                ib.interpolate(channel.velocity, X, U)
                umax = float(np.abs(U).max())
                if not umax <= 0.5:
                    _fail(state, last_good, on_blowup, f"a membrane node moved {umax:.3g} dx (> 0.5) in step {n}")
                vcx = float(U[0].mean())
                if prev is not None and prev[1] < 0.0 <= vcx:
                    w = prev[1] / (prev[1] - vcx)
                    state.minima_t.append(prev[0] + w)
                    state.minima_x.append(prev[2] + 0.5 * prev[1] * w)
                xc = float(X[0].mean())
                prev = (float(n), vcx, xc)
                X_new = X + U
                record_samples(state, opts, T, float(n), X, float(n + 1), X_new)
                X = np.ascontiguousarray(X_new)
                state.steps += 1
                n += 1
                state.t, state.x = float(n), X
                if opts.fast_forward > 0 and sec.amplitude is not None and n >= ff_next and n < te:
                    ff_next = n + 0.25 * t_relax
                    vnow = U.mean(axis=1)
                    if np.abs(U - vnow[:, None]).max() * t_relax > opts.fast_forward * d0:
                        ff_hist = []
                    else:
                        ff_hist.append(vnow)
                        if len(ff_hist) >= 3 and steady_jump(ff_hist[-3:], te - n, 0.25 * t_relax,
                                                          opts.fast_forward * d0) is not None and vnow[0] != 0:
                            shift = int(math.floor(abs(vnow[0]) * (te - n))) * (1 if vnow[0] > 0 else -1)
                            m = int(round(shift / vnow[0])) if shift else 0
                            if shift and 0 < m <= te - n:
                                channel.shift_x(shift)
                                X_new = X.copy()
                                X_new[0] += shift
                                record_samples(state, opts, T, float(n), X, float(n + m), X_new)
                                X = np.ascontiguousarray(X_new)
                                state.skipped_time += m
                                state.skipped_steps += m
                                n += m
                                state.t, state.x = float(n), X
                                ff_hist = []
                if state.steps % opts.check_every == 0 and n < te:
                    why = particle.check(X) if particle.faces is not None else None
                    if why is not None:
                        _fail(state, last_good, on_blowup, f"{why} at step {n}")
                    last_good = (X.copy(), state.t)
                if progress is not None and time.perf_counter() - tick > 0.2:
                    tick = time.perf_counter()
                    progress(state.t / (periods * T))
            close_section(state, p, sec, ts, te, X, x_sec0, float(U[0].mean()))
        state.drive_integral = drive.integral
        wall0 = close_period(state, p, X, wall0, on_period, prev)
    return state


def _fail(state, last_good, on_blowup, why):
    state.x, state.t = last_good
    path = on_blowup(state) if on_blowup is not None else None
    raise SimulationError(f"lattice Boltzmann run stopped: {why}", path)
