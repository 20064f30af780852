"""The one section-by-section loop that drives every engine.

An *engine* (:mod:`softprop.core.engines`) knows how to advance its particle by one step; this loop owns
everything else, identically for all engines: the flow protocol (periods and sections; no step crosses a
switch of the waveform), the uniform centre samples and snapshots, the minima of x_c(t), the phase
fast-forward, the blow-up checks, the period book-keeping, the writers with period triggers (checkpoints)
and progress.

Engine protocol
---------------
``particle``
    the particle type (``d0``, ``faces``, ``check(x)``, ``instance(origin)``).
``t_relax``
    the relaxation time (simulation units) that paces the fast-forward's velocity samples.
``switch_resets_minima``
    True when the centre velocity is discontinuous at a switch (Stokes flow): the minima detector then takes
    the section end as its last sample.
``initial_positions()``
    (3, N) positions at t = 0.
``begin(state)`` / ``save(state)``
    restore the engine's own resumable quantities from the state / store them into it (adaptive step, rhs
    count, drive integral) at every period end.
``begin_section(sec, ts, te)``
    start a constant (``sec.amplitude``) or time-dependent (``None``) section [ts, te].
``step(t, x, te) -> (h, x_new, xc, vcx)``
    one accepted step of length h <= te - t; xc and vcx are the centre x and the mean bead x-velocity at
    (t, x). Raises :class:`StepFailure` when it cannot step.
``velocities(x)``
    (3, N) bead velocities at the current state (for the fast-forward's steadiness test).
``deformation(x, v, t_skip)``
    how much the shape would still change (a length) if the section's remaining time ``t_skip`` were skipped now:
    the Stokesian engine takes every bead velocity relative to the centre over t_relax (the criterion the
    Stokesian results were made with); the lattice engine only the membrane's normal velocity (tank-treading --
    nodes sliding along a steady surface -- is steady), over the whole skipped time (a walled cell's shape relaxes
    over tens of t_R, so a change that is small over t_relax still adds up over the skip).
``jump(t, x, te, disp) -> (t_new, x_new, skipped_steps) | None``
    the fast-forward: move by the steady displacement ``disp`` (3,) over [t, te] (or the engine's exact
    equivalent), None to decline.
``end_section(te, x) -> v_end``
    the centre x-velocity at the section end.
"""
from __future__ import annotations

import time

from softprop.core.state import DriverOptions, RunState, close_period, close_section, record_samples, steady_jump
from softprop.errors import SimulationError


class StepFailure(Exception):
    """Raised by an engine's ``step``: the run cannot go on.

    Parameters
    ----------
    why : str
        What went wrong (one line).
    last_good : bool
        Write the last checked state (True) or the state at the start of the failed step (False).
    """

    def __init__(self, why: str, last_good: bool = False):
        super().__init__(why)
        self.why = why
        self.last_good = last_good


def run(engine, waveform, periods: int, opts: DriverOptions, state: RunState | None = None, writers=(),
        on_blowup=None, progress=None) -> RunState:
    """Integrate ``periods`` flow periods of ``waveform`` with ``engine``.

    Parameters
    ----------
    engine : engine (see the module docstring)
    waveform : softprop.flows.waveforms.Waveform
    periods : int
        Number of flow periods in total, counting those already in ``state``.
    opts : DriverOptions
    state : RunState, optional
        Resume from this state (a checkpoint); default: the particle at ``engine.initial_positions()`` at t = 0.
    writers : sequence of writers, optional
        Objects with ``trigger(period, final)`` and ``write(state)``; those whose trigger fires for a completed
        period are written after it (checkpoints). Writers of the final result are the caller's
        (:func:`softprop.core.execute.execute`).
    on_blowup : callable(RunState) -> path, optional
        Called with the last good state when the run fails; returns where it was written.
    progress : callable(float), optional
        Called with the completed fraction, at most every ~0.1 s.

    Returns
    -------
    RunState

    Raises
    ------
    SimulationError
        A step failed, a bead position is not finite or exploded, the membrane check failed or ``max_steps``
        was reached; the message says which and where the last good state went.
    """
    T = waveform.period
    sections = waveform.sections()
    particle = engine.particle
    d0 = particle.d0
    t_relax = engine.t_relax
    if state is None:
        state = RunState(t=0.0, x=engine.initial_positions())
        state.strobe_x.append(float(state.x[0].mean()))
        record_samples(state, opts, T, 0.0, state.x, 0.0, state.x)
    engine.begin(state)
    wall0 = time.perf_counter()
    wall_last = wall0
    x = state.x
    last_good = (x, state.t)
    # the minima detector's previous sample (t, v_cx, x_c): part of the state, so that a resumed run finds a
    # minimum at the first switch exactly as an uninterrupted one does
    prev = tuple(state.minima_prev) if state.minima_prev else None

    def fail(why: str, good: tuple) -> None:
        state.x, state.t = good
        path = on_blowup(state) if on_blowup is not None else None
        raise SimulationError(f"run stopped at t = {good[1]:.6g} (step {state.steps}): {why}", path)

    def on_period(s: RunState) -> None:
        for w in writers:
            if w.trigger(s.period, False):
                w.write(s, engine)

    for p in range(state.period, periods):
        for sec in sections:
            ts, te = p * T + sec.t0, p * T + sec.t1
            engine.begin_section(sec, ts, te)
            t = ts
            x_sec0 = float(x[0].mean())
            ff_hist: list = []
            ff_next = ts
            while t < te - 1e-12 * max(1.0, abs(te)):
                try:
                    h, x_new, xc_now, vcx = engine.step(t, x, te)
                except StepFailure as e:
                    fail(e.why, last_good if e.last_good else (x, t))
                # local minimum of x_c: the centre x-velocity crosses from < 0 to >= 0
                if prev is not None and prev[1] < 0.0 <= vcx:
                    t_a, v_a, x_a = prev
                    w = v_a / (v_a - vcx) if vcx != v_a else 0.0
                    tm = t_a + w * (t - t_a)
                    # the minimum of the parabola through the two velocity samples, bounded by the samples
                    xm = x_a + v_a * (tm - t_a) * 0.5
                    state.minima_t.append(tm)
                    state.minima_x.append(min(xm, x_a, xc_now))
                prev = (t, vcx, xc_now)
                record_samples(state, opts, T, t, x, t + h, x_new)
                t += h
                x = x_new
                state.steps += 1
                state.t = t
                state.x = x
                if state.steps % opts.check_every == 0:
                    why = particle.check(x) if particle.faces is not None else None
                    if why is not None:
                        fail(f"{why} at step {state.steps}", last_good)
                    last_good = (x, t)
                if state.steps >= opts.max_steps:
                    fail(f"max_steps = {opts.max_steps} reached", (x, t))
                # phase fast-forward: sample the centre velocity every t_relax/4; from the last three samples
                # estimate the geometric (exponential) approach to the steady velocity, and jump once the
                # error of the skipped displacement is below tol * d0
                if (opts.fast_forward > 0 and sec.amplitude is not None and t - ts > t_relax and t < te
                        and t >= ff_next):
                    ff_next = t + 0.25 * t_relax
                    v = engine.velocities(x)
                    vnow = v.mean(axis=1)
                    # the shape must be steady too (the engine's deformation estimate below tol * d0): a
                    # transient such as the flip of the MM can hold the centre velocity momentarily stationary
                    if engine.deformation(x, v, te - t) > opts.fast_forward * d0:
                        ff_hist = []
                    else:
                        ff_hist.append(vnow)
                        disp = (steady_jump(ff_hist[-3:], te - t, 0.25 * t_relax, opts.fast_forward * d0)
                                if len(ff_hist) >= 3 else None)
                        jumped = engine.jump(t, x, te, disp) if disp is not None else None
                        if jumped is not None:
                            t_new, x_jump, skipped = jumped
                            record_samples(state, opts, T, t, x, t_new, x_jump)
                            state.skipped_time += t_new - t
                            state.skipped_steps += skipped
                            x, t = x_jump, t_new
                            state.t, state.x = t, x
                            ff_hist = []
                            continue
                if progress is not None:
                    now = time.perf_counter()
                    if now - wall_last > 0.1:
                        wall_last = now
                        progress(t / (periods * T))
            t = te
            v_end = engine.end_section(te, x)
            if engine.switch_resets_minima:
                # the centre velocity is discontinuous at a switch (Stokes flow has no inertia): the last
                # sample of a section is its end, so a minimum at the switch is found exactly
                prev = (te, v_end, float(x[0].mean()))
            close_section(state, p, sec, ts, te, x, x_sec0, v_end)
        engine.save(state)
        wall0 = close_period(state, p, x, wall0, on_period, prev)
    if progress is not None:
        progress(1.0)
    return state

