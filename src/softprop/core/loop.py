"""The one section-by-section loop that drives every engine.

An *engine* (one module per engine in :mod:`softprop.engines`) knows how to advance its particle by one step; this
loop owns everything else, identically for all engines: the flow protocol (periods and sections; no step crosses
a switch of the waveform), the uniform centre samples and snapshots, the minima of x_c(t), the phase
fast-forward, the blow-up checks, the period book-keeping, the writers with period triggers (checkpoints) and
progress.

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
    restore the engine's own resumable quantities from the state / store them into it (adaptive step, drive
    integral) at every period end. The run's counters (steps, rejected steps, rhs evaluations) are the loop's:
    an engine reports its share in what ``step`` and ``end_section`` return and keeps no reference to the state.
``begin_section(sec, ts, te)``
    start a constant (``sec.amplitude``) or time-dependent (``None``) section [ts, te].
``step(t, x, te) -> Step(h, x, xc, vcx, rejected, evaluations)``
    one accepted step of length h <= te - t to the positions x; xc and vcx are the centre x and the mean bead
    x-velocity at the step's start (t, x); ``rejected`` the trial steps it rejected, ``evaluations`` the
    right-hand-side evaluations since the engine's previous report (this step's and any that ``velocities``
    made before it). Raises :class:`StepFailure` (with the same two counts) when it cannot step.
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
``end_section(te, x) -> SectionEnd(v_end, evaluations)``
    the centre x-velocity at the section end, and the rhs evaluations since the previous report.

The loop itself (:func:`run`) is short; its parts are named: :class:`Minima` (the minima detector),
:class:`Guard` (the blow-up checks and the last good state), :class:`FastForward` (the phase fast-forward of a
constant section), :func:`run_section` (one section, step by step) and :class:`Progress`.
"""
from __future__ import annotations

import time


from softprop.core.state import (DriverOptions, LoopOptions, RunState, close_period, close_section, record_samples,
                                 steady_jump)
from softprop.engines.protocol import StepFailure
from softprop.errors import SimulationError


def count(state: RunState, step) -> None:
    """Add a step's (or a failed step's) rejected trials and rhs evaluations to the run's counters."""
    state.rejected += step.rejected
    state.n_eval += step.evaluations


class Minima:
    """The local minima of x_c(t): where the centre x-velocity crosses from < 0 to >= 0 between two samples.

    The minimum's time interpolates the velocity linearly between the samples; its position is the minimum of
    the parabola through the two velocity samples, bounded by the samples. ``prev``, the last sample
    (t, v_cx, x_c), is part of the run state, so that a resumed run finds a minimum at the first switch exactly
    as an uninterrupted one does.
    """

    def __init__(self, prev=None):
        self.prev = tuple(prev) if prev else None

    def sample(self, state: RunState, t: float, vcx: float, xc: float) -> None:
        """The sample (t, v_cx, x_c) at the start of a step; a minimum found is appended to the state."""
        if self.prev is not None and self.prev[1] < 0.0 <= vcx:
            t_a, v_a, x_a = self.prev
            w = v_a / (v_a - vcx) if vcx != v_a else 0.0
            tm = t_a + w * (t - t_a)
            xm = x_a + v_a * (tm - t_a) * 0.5
            state.minima_t.append(tm)
            state.minima_x.append(min(xm, x_a, xc))
        self.prev = (t, vcx, xc)

    def switch(self, te: float, v_end: float, xc: float) -> None:
        """The section end as the last sample: when the centre velocity is discontinuous at a switch (Stokes
        flow has no inertia), a minimum at the switch is then found exactly."""
        self.prev = (te, v_end, xc)


class Guard:
    """The blow-up checks: every ``check_every`` steps the particle's own check (inverted faces, volume drift)
    of the state, which then becomes the last good one; ``max_steps``; and the failures engines raise. A failure
    writes the last good state (``on_blowup``) and raises one :class:`~softprop.errors.SimulationError`."""

    def __init__(self, particle, opts: LoopOptions, state: RunState, on_blowup=None):
        self.particle = particle
        self.check_every = opts.check_every
        self.max_steps = opts.max_steps
        self.state = state
        self.on_blowup = on_blowup
        self.last_good = (state.x, state.t)

    def fail(self, why: str, good: tuple):
        state = self.state
        state.x, state.t = good
        path = self.on_blowup(state) if self.on_blowup is not None else None
        raise SimulationError(f"run stopped at t = {good[1]:.6g} (step {state.steps}): {why}", path)

    def step_failed(self, e: StepFailure, x, t: float):
        """An engine's :class:`StepFailure` in the step from (t, x)."""
        count(self.state, e)
        self.fail(e.why, self.last_good if e.last_good else (x, t))

    def after_step(self) -> None:
        s = self.state
        if s.steps % self.check_every == 0:
            why = self.particle.check(s.x) if self.particle.faces is not None else None
            if why is not None:
                self.fail(f"{why} at step {s.steps}", self.last_good)
            self.last_good = (s.x, s.t)
        if s.steps >= self.max_steps:
            self.fail(f"max_steps = {self.max_steps} reached", (s.x, s.t))


class FastForward:
    """The phase fast-forward of one section [ts, te] of constant amplitude (off for others, or with
    ``fast_forward = 0``).

    After the first t_relax it samples the centre velocity every t_relax/4; from the last three samples it
    estimates the geometric (exponential) approach to the steady velocity (:func:`steady_jump`) and jumps to the
    section end once the error of the skipped displacement is below ``fast_forward`` d0. The shape must be steady
    too (the engine's ``deformation`` below the same length): a transient such as the flip of the minimal model
    can hold the centre velocity momentarily stationary.
    """

    def __init__(self, engine, opts: LoopOptions, sec, ts: float, te: float):
        self.engine = engine
        self.on = opts.fast_forward > 0 and sec.amplitude is not None
        self.tol = opts.fast_forward * engine.particle.d0
        self.ts, self.te = ts, te
        self.hist: list = []
        self.next = ts

    def jump(self, t: float, x):
        """``(t_new, x_new, skipped_steps)`` when the rest of the section is skipped from (t, x), else None."""
        e, te = self.engine, self.te
        if not (self.on and t - self.ts > e.t_relax and t < te and t >= self.next):
            return None
        self.next = t + 0.25 * e.t_relax
        v = e.velocities(x)
        vnow = v.mean(axis=1)
        if e.deformation(x, v, te - t) > self.tol:
            self.hist = []
            return None
        self.hist.append(vnow)
        disp = steady_jump(self.hist[-3:], te - t, 0.25 * e.t_relax, self.tol) if len(self.hist) >= 3 else None
        jumped = e.jump(t, x, te, disp) if disp is not None else None
        if jumped is not None:
            self.hist = []
        return jumped


class Progress:
    """Reports the completed fraction of the run to ``progress`` (if any), at most every ~0.1 s."""

    def __init__(self, progress, t_end: float):
        self.progress = progress
        self.t_end = t_end
        self.last = time.perf_counter()

    def __call__(self, t: float) -> None:
        if self.progress is not None:
            now = time.perf_counter()
            if now - self.last > 0.1:
                self.last = now
                self.progress(t / self.t_end)

    def done(self) -> None:
        if self.progress is not None:
            self.progress(1.0)


def run_section(engine, state: RunState, opts: LoopOptions, T: float, p: int, sec, guard: Guard, minima: Minima,
                report: Progress) -> None:
    """Section ``sec`` of period ``p`` (period length T), step by step from the state; no step crosses its end."""
    ts, te = p * T + sec.t0, p * T + sec.t1
    engine.begin_section(sec, ts, te)
    x = state.x
    x_sec0 = float(x[0].mean())
    ff = FastForward(engine, opts, sec, ts, te)
    t = ts
    while t < te - 1e-12 * max(1.0, abs(te)):
        try:
            s = engine.step(t, x, te)
        except StepFailure as e:
            guard.step_failed(e, x, t)
        count(state, s)
        minima.sample(state, t, s.vcx, s.xc)
        record_samples(state, opts, T, t, x, t + s.h, s.x)
        t += s.h
        x = s.x
        state.steps += 1
        state.t, state.x = t, x
        guard.after_step()
        jumped = ff.jump(t, x)
        if jumped is not None:
            t_new, x_jump, skipped = jumped
            record_samples(state, opts, T, t, x, t_new, x_jump)
            state.skipped_time += t_new - t
            state.skipped_steps += skipped
            x, t = x_jump, t_new
            state.t, state.x = t, x
            continue
        report(t)
    end = engine.end_section(te, x)
    count(state, end)
    if engine.switch_resets_minima:
        minima.switch(te, end.v_end, float(x[0].mean()))
    close_section(state, p, sec, ts, te, x, x_sec0, end.v_end)


def run(engine, waveform, periods: int, opts: LoopOptions, state: RunState | None = None, writers=(),
        on_blowup=None, progress=None) -> RunState:
    """Integrate ``periods`` flow periods of ``waveform`` with ``engine``.

    Parameters
    ----------
    engine : engine (see the module docstring)
    waveform : softprop.flows.waveforms.Waveform
    periods : int
        Number of flow periods in total, counting those already in ``state``.
    opts : LoopOptions
        (or a :class:`~softprop.core.state.DriverOptions`, which holds them.)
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
    if isinstance(opts, DriverOptions):
        opts = opts.loop  # the loop reads its own settings only (the engine was built with the others)
    T = waveform.period
    sections = waveform.sections()
    if state is None:
        state = RunState(t=0.0, x=engine.initial_positions())
        state.strobe_x.append(float(state.x[0].mean()))
        record_samples(state, opts, T, 0.0, state.x, 0.0, state.x)
    engine.begin(state)
    guard = Guard(engine.particle, opts, state, on_blowup)
    minima = Minima(state.minima_prev)
    report = Progress(progress, periods * T)

    def on_period(s: RunState) -> None:
        for w in writers:
            if w.trigger(s.period, False):
                w.write(s, engine)

    wall0 = time.perf_counter()
    for p in range(state.period, periods):
        for sec in sections:
            run_section(engine, state, opts, T, p, sec, guard, minima, report)
        engine.save(state)
        wall0 = close_period(state, p, state.x, wall0, on_period, minima.prev)
    report.done()
    return state
