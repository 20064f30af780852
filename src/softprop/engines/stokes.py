"""The Stokesian engine (``engine = stokes``): bead dynamics in the unbounded (or walled-profile) Stokes flow.

:class:`StokesianEngine` integrates the bead equation dx/dt = u(x, t) + H F (paper eq. 4) with a scheme of the
integrator registry (fixed step or adaptive), one accepted step per :meth:`StokesianEngine.step`; :func:`build`
assembles it from a :class:`~softprop.config.RunConfig` (the run of every Stokesian model: minimal, ring,
capsule, rbc_stokes). It keeps what a resume needs in :class:`~softprop.core.state.RunState` (``save``/``begin``);
the run's counters are the loop's (``step`` and ``end_section`` return their share).
"""
from __future__ import annotations

import math

import numpy as np

from softprop.config import RunConfig, check_step_cap
from softprop.core.state import DriverOptions
from softprop.core.summary import Regime
from softprop.engines.protocol import Built, SectionEnd, Step, StepFailure, relative_speed
from softprop.errors import ParameterError
from softprop.hydro.integrators import INTEGRATORS
from softprop.hydro.mobility import Mobility
from softprop.hydro.stokesian import StokesianSystem, step_stats


class StokesianEngine:
    """Bead dynamics in Stokes flow: one accepted step of the chosen scheme per :meth:`step`.

    Parameters
    ----------
    system : StokesianSystem
    integrator : str
        A key of ``INTEGRATORS``.
    dt : float
        Fixed step (simulation time units); a section of length L takes ceil(L/dt) equal steps.
    rtol : float
        Adaptive schemes: local error tolerance per step, in units of d0.
    fast_forward : float
        > 0 needs a piecewise-constant waveform.
    blowup_factor : float
        A step whose beads spread beyond this many d0 from their centre stops the run.

    Notes
    -----
    The right-hand side counts its own evaluations (``system.n_eval``); each step and section end reports those
    made since the previous report.
    """

    name = "stokes"
    method = "stokes"
    counts_rhs = True
    switch_resets_minima = True
    #: the flow domain per axis (H5MD box boundary): the unbounded (or walled) Stokesian flow is not periodic
    boundary = ("none", "none", "none")

    def __init__(self, system: StokesianSystem, integrator: str = "euler", dt: float = 1e-3, rtol: float = 1e-7,
                 fast_forward: float = 0.0, blowup_factor: float = 1e3):
        if integrator not in INTEGRATORS:
            raise ParameterError("integrator", f"must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
        if fast_forward > 0 and any(s.amplitude is None for s in system.waveform.sections()):
            raise ParameterError("fast_forward", "needs a piecewise-constant waveform (rectangular); set it to 0")
        self.system = system
        self.scheme = INTEGRATORS[integrator]
        self.dt = dt
        self.rtol = rtol
        self.blowup_factor = blowup_factor
        self.particle = system.particle
        self.t_relax = self.particle.relaxation_time(system.eta)
        self._period = system.waveform.period
        self._h_adapt = None
        self._amp = None
        self._f = system.rhs
        self._k1 = None
        self._h = 0.0
        self._h_try = 0.0
        self._reported = system.n_eval

    @classmethod
    def from_options(cls, system: StokesianSystem, opts) -> "StokesianEngine":
        """The engine for :class:`~softprop.core.state.DriverOptions` ``opts`` (its Stokesian settings and the
        loop's ``fast_forward``, which this engine checks against the waveform)."""
        so = opts.stokesian
        return cls(system, so.integrator, so.dt, so.rtol, opts.fast_forward, so.blowup_factor)

    def initial_positions(self) -> np.ndarray:
        return self.particle.instance()

    def begin(self, state) -> None:
        self._h_adapt = state.h_adapt if math.isfinite(state.h_adapt) else None
        self._reported = self.system.n_eval  # evaluations before the run (a rate estimate) are not the run's

    def save(self, state) -> None:
        state.h_adapt = math.nan if self._h_adapt is None else self._h_adapt

    def _evaluations(self) -> int:
        """The right-hand-side evaluations since the previous report."""
        n = self.system.n_eval
        done, self._reported = n - self._reported, n
        return done

    def begin_section(self, sec, ts: float, te: float) -> None:
        amp = sec.amplitude
        self._amp = amp
        if amp is None:
            self._f = self.system.rhs
        else:
            velocity = self.system.velocity

            def f(t, xx):
                return velocity(xx, amp)

            self._f = f
        self._k1 = None
        if self.scheme.adaptive:
            self._h = self._h_adapt if self._h_adapt is not None else min(te - ts, 1e-2 * self.t_relax)
        else:
            n_steps = max(1, math.ceil((te - ts) / self.dt - 1e-9))
            self._h = (te - ts) / n_steps

    def step(self, t: float, x: np.ndarray, te: float):
        scheme = self.scheme
        d0 = self.particle.d0
        k1 = self._k1
        rejected = 0
        while True:
            h_try = min(self._h, te - t)
            x_new, err, k1, k_last = scheme.step(self._f, t, x, h_try, k1)
            if not scheme.adaptive:
                break
            en = float(np.max(np.abs(err))) / (self.rtol * d0)
            if not math.isfinite(en) or en > 1.0:
                fac = 0.2 if not math.isfinite(en) else max(0.2, 0.9 * en ** (-0.2))
                self._h = h_try * fac
                rejected += 1
                if self._h < 1e-14 * max(1.0, self._period):
                    raise StepFailure("adaptive step size underflow", rejected=rejected,
                                      evaluations=self._evaluations())
                continue
            fac = 5.0 if en == 0 else min(5.0, max(0.2, 0.9 * en ** (-0.2)))
            self._h = h_try * fac
            if h_try < te - t:
                self._h_adapt = self._h
            break
        xc_now, vcx, _, _, spread = step_stats(x, k1, x_new)
        if not spread <= self.blowup_factor * d0:
            raise StepFailure(f"non-finite or exploding bead positions at t = {t + h_try:.6g}", rejected=rejected,
                              evaluations=self._evaluations())
        self._k1 = k_last
        self._h_try = h_try
        return Step(h_try, x_new, xc_now, vcx, rejected, self._evaluations())

    def velocities(self, x: np.ndarray) -> np.ndarray:
        if self._k1 is None:
            self._k1 = self.system.velocity(x, self._amp)
        return self._k1

    def deformation(self, x: np.ndarray, v: np.ndarray, t_skip: float) -> float:
        # every bead's velocity relative to the centre (beads have no surface to slide along), over t_relax
        return relative_speed(v) * self.t_relax

    def jump(self, t: float, x: np.ndarray, te: float, disp: np.ndarray):
        self._k1 = None
        return te, np.ascontiguousarray(x + disp[:, None]), (te - t) / self._h_try

    def end_section(self, te: float, x: np.ndarray) -> SectionEnd:
        wf = self.system.waveform
        amp = wf(te - 1e-12 * wf.period) if self._amp is None else self._amp
        return SectionEnd(float(self.system.velocity(x, amp)[0].mean()), self._evaluations())


def build_system(cfg: RunConfig) -> StokesianSystem:
    """The right-hand side of ``cfg``: particle type, flow profile and waveform, mobility."""
    particle = cfg.particle.make_particle()
    waveform = cfg.flow.make_waveform()
    waveform.check_zero_mean(cfg.flow.allow_net_flow)
    mobility = Mobility(cfg.numerics.mobility, cfg.fluid.eta, particle.radius)
    return StokesianSystem(particle, cfg.flow.make_profile(), waveform, mobility)


def driver_options(cfg: RunConfig) -> DriverOptions:
    n = cfg.numerics
    return DriverOptions(integrator=n.integrator, dt=n.dt, rtol=n.rtol, fast_forward=n.fast_forward,
                         samples_per_period=cfg.output.samples_per_period,
                         snapshot_every=cfg.output.snapshot_every, max_steps=n.max_steps)


def regime(cfg: RunConfig, system: StokesianSystem) -> Regime:
    """The dimensionless regime of ``cfg`` (capillary numbers from the peak centre-line velocities)."""
    particle = system.particle
    return Regime(d0=particle.d0, r0=particle.r0, t_R=particle.relaxation_time(cfg.fluid.eta), w=cfg.flow.w,
                  u1=abs(cfg.flow.U1), u2=abs(cfg.flow.U2), T1=cfg.flow.T1, period=cfg.flow.period)


#: the shortest sample spacing and section (simulation time) a run accepts: the loop's time comparisons carry
#: absolute slacks of 1e-300 (core/state.record_samples), which must stay negligible against every time step
TIME_FLOOR = 1e-200


def check_time_scales(waveform, samples_per_period: int) -> None:
    """Refuse degenerate time scales before the run (issue 30, item 4): a sample spacing T / samples_per_period
    or a section shorter than :data:`TIME_FLOOR`, or a period that is not finite. ``T1 = 1e-310`` made
    ``record_samples`` append samples without end (unbounded memory); the message names ``T1`` and the limit."""
    import math

    from softprop.errors import ParameterError

    T = float(waveform.period)
    secs = waveform.sections()
    shortest = min((s.t1 - s.t0 for s in secs), default=T)
    dts = T / samples_per_period if samples_per_period else math.inf
    if not (math.isfinite(T) and T > 0) or not dts >= TIME_FLOOR or not shortest >= TIME_FLOOR:
        raise ParameterError("T1", f"gives a period of {T:.4g}, a shortest section of {shortest:.4g} and a sample "
                                   f"spacing T / samples_per_period of {dts:.4g} (simulation time); each must be at "
                                   f"least {TIME_FLOOR:g}: use a longer T1 (or a larger A, longer durations)")


def prepare(cfg: RunConfig):
    """Everything a run of ``cfg`` derives from its parameters before its first step, each checked, without
    running: the step count against ``max_steps`` (:func:`softprop.config.check_step_cap`), the particle, flow
    and mobility, the time scales and sample spacing (:func:`check_time_scales`), the regime and its groups
    (:func:`derived`), the snapshots' memory (:func:`softprop.core.execute.check_snapshot_memory`). The
    validation path of ``softprop run`` and :func:`softprop.api.run`: a value that would overflow, divide by
    zero or underflow later is one ParameterError here, naming the key.

    Returns
    -------
    (StokesianSystem, DriverOptions, Regime)
        What :func:`build` hands the run core (:func:`softprop.core.simulate.execute_config`).
    """
    from softprop.core.execute import check_snapshot_memory

    check_step_cap(cfg.numerics, cfg.flow)
    system = build_system(cfg)
    check_time_scales(system.waveform, cfg.output.samples_per_period)
    groups = derived(cfg, system)
    particle = system.particle
    cfg.warn_regime(groups["t_R"], particle.max_stiffness(), system.mobility.zeta)
    opts = driver_options(cfg)
    check_snapshot_memory(particle.n_beads, cfg.numerics.periods, opts.samples_per_period, opts.snapshot_every)
    return system, opts, regime(cfg, system)


def derived(cfg: RunConfig, system: StokesianSystem) -> dict:
    """The quantities a run's summary derives from its parameters (d0, t_R, C1, C2, chi, T1/t_R, the period, the
    stiffest spring's rate, the mobility), each through :func:`softprop.errors.checked`: an overflow, a nan, a
    zero or a subnormal result is one ParameterError naming the input farthest from the model's scale
    (:func:`softprop.errors.extreme_key`) instead of an OverflowError or ZeroDivisionError in the summary."""
    from softprop.analysis.observables import capillary_number, confinement
    from softprop.errors import checked, extreme_key

    params = cfg.flat()
    particle = system.particle
    key = extreme_key(params, [k for k in params if k not in ("periods", "max_steps", "samples_per_period",
                                                              "snapshot_every", "N", "subdivisions")])
    key = key or "u1"
    reg = regime(cfg, system)
    out = {"d0": checked(key, reg.d0, "the particle's diameter d0", sign=False),
           "r0": checked(key, reg.r0, "the particle's radius r0", sign=False),
           "t_R": checked(key, lambda: particle.relaxation_time(cfg.fluid.eta), "the relaxation time t_R",
                          sign=False),
           "period": checked(key, reg.period, "the flow period", sign=False)}
    out["C1"] = checked(key, lambda: capillary_number(reg.u1, reg.r0, out["t_R"], reg.w), "the capillary number C1")
    out["C2"] = checked(key, lambda: capillary_number(reg.u2, reg.r0, out["t_R"], reg.w), "the capillary number "
                        "C2", zero=True)
    out["chi"] = checked(key, lambda: confinement(0.5 * reg.d0, reg.w), "the confinement chi = d0/2w")
    out["T1_over_tR"] = checked(key, lambda: reg.T1 / out["t_R"], "T1/t_R")
    out["stiffness"] = checked(key, particle.max_stiffness, "the stiffest spring constant", zero=True)
    out["zeta"] = checked(key, lambda: system.mobility.zeta, "the bead drag coefficient zeta = 6 pi eta a")
    checked(key, lambda: 1.0 / out["zeta"], "the bead mobility 1/zeta")
    return out


def scale_of(cfg: RunConfig):
    """The summary's SI block of ``cfg`` (its scale, else the lab default; :mod:`softprop.config.physical`)."""
    from softprop.config.physical import si_block
    from softprop.units import lab_units

    source = "given" if cfg.scale_given else "default"
    return lambda summary: si_block(cfg.scale or lab_units(), source, summary["params"], cfg.param_fields(), summary)


def build(cfg: RunConfig) -> Built:
    """The Stokesian run of ``cfg`` (a :class:`~softprop.config.RunConfig`), every input checked first
    (:func:`prepare`: step count, particle, flow, mobility, time scales, regime, snapshot memory); its
    ``engine_info``: the scheme, step, tolerance, mobility, bead radius and count, right-hand sides."""
    system, opts, reg = prepare(cfg)
    particle = system.particle
    mob = system.mobility

    def info(st) -> dict:
        return {"integrator": opts.integrator, "dt": opts.dt, "rtol": opts.rtol, "mobility": mob.kind,
                "bead_radius": mob.a, "beads": int(particle.n_beads), "rhs_evaluations": int(st.n_eval)}

    return Built(StokesianEngine.from_options(system, opts), system.waveform, opts, reg,
                 extras=lambda s: {"volume_change": particle.volume_change(s.x)}, scale=scale_of(cfg), info=info,
                 info_dims=STOKESIAN_INFO_DIMS)


#: the dimensions of the Stokesian engine's ``engine_info`` keys (:func:`build`; ``dt`` is the fixed schemes'
#: step and the adaptive ones' first trial)
STOKESIAN_INFO_DIMS = {"integrator": None, "dt": "time", "rtol": "1", "mobility": None, "bead_radius": "length",
                       "beads": "1", "rhs_evaluations": "1"}


__all__ = ["STOKESIAN_INFO_DIMS", "TIME_FLOOR", "StokesianEngine", "build", "build_system", "check_time_scales", "derived",
           "driver_options", "prepare", "regime", "relative_speed", "scale_of"]
