"""What the walled engines share: the loop's settings, the step-count check, the regime, the summary's shape and SI
blocks, and the time step of the quasi-steady engines (slit, bim) with their summary block.

Every function takes an :class:`~softprop.config.RbcLbmConfig` (lattice units) and asks nothing of an engine's
name: an engine module (:mod:`softprop.engines.slit`, ...) composes them in its ``build``.
"""
from __future__ import annotations

from softprop.config import HEUN_MIN_DT_OVER_TR, RKC_DT_OVER_TR, SLIT_MAX_WALL_STRAIN, RbcLbmConfig
from softprop.engines.protocol import Built

#: steps between the fluid's NaN/Mach checks and the membrane checks of a walled run
CHECK_EVERY = 50


def loop_options(cfg: RbcLbmConfig, check_every: int = CHECK_EVERY):
    """The loop's settings of a walled run, the same for every engine (samples, snapshots, fast-forward and the
    steps between the membrane checks)."""
    from softprop.core.state import LoopOptions

    return LoopOptions(samples_per_period=cfg.samples_per_period, snapshot_every=cfg.snapshot_every,
                       fast_forward=cfg.fast_forward, check_every=check_every)


def check_step_cap(cfg: RbcLbmConfig, wf, dt: float, key: str) -> None:
    """Refuse, before anything is computed, a walled run whose fixed step ``dt`` (lattice time units) needs more
    steps than the loop's ``max_steps`` over its periods: one line naming ``key`` (the user's knob of the step
    count: ``dt_over_tR`` on the slit engine, ``T1`` on the lattice), instead of a run of days stopped by the
    loop's guard."""
    from softprop.core.state import LoopOptions
    from softprop.errors import ParameterError

    cap = LoopOptions().max_steps
    secs = wf.sections()
    planned = cfg.periods * (secs[-1].t1 - secs[0].t0) / dt
    if not planned <= cap:
        raise ParameterError(key, f"gives {planned:.4g} steps over {cfg.periods} periods (a step of {dt:.4g}), more "
                                  f"than the step cap {cap:.4g}: use fewer periods or a larger step")


def walled_regime(cfg: RbcLbmConfig, particle, wf):
    """The dimensionless regime of a walled run (:class:`softprop.core.summary.Regime`): the section amplitudes'
    peaks, the half-gap ny/2, t_R of the config."""
    from softprop.core.summary import Regime

    amps = [sec.amplitude for sec in wf.sections()]
    return Regime(d0=particle.d0, r0=cfg.r0, t_R=cfg.t_R, w=0.5 * cfg.ny,
                  u1=max(abs(a) for a in amps if a * cfg.u1 > 0),
                  u2=max((abs(a) for a in amps if a * cfg.u1 < 0), default=0.0), T1=float(cfg.T1), period=wf.period)


def shape_block(state, particle) -> dict | None:
    """The summary's ``lattice.shape`` of a walled run: volume and area at the section ends and their drift per
    period (:func:`softprop.core.summary.section_shapes`); None for a particle without faces."""
    from softprop.core.summary import section_shapes

    faces = getattr(particle, "faces", None)
    return None if faces is None else section_shapes(state, faces, particle.reference)


def slit_workers() -> int:
    """Threads of the slit solver's FFTs: ``$SOFTPROP_SLIT_THREADS`` (default 1; a runtime setting, not part of
    a run's configuration: the result does not depend on it beyond round-off)."""
    from softprop.errors import env_int

    return env_int("SOFTPROP_SLIT_THREADS", 1, 1, 1024)


def si_scale_of(cfg: RbcLbmConfig):
    """The summary's SI block of a walled run (``units.scale``, ``units.si``): its lattice units read through the
    scale keys radius, viscosity and modulus (:meth:`RbcLbmConfig.si_scale`, :func:`softprop.units.lattice_si_block`);
    ``source`` is ``default`` where the three are the defaults (the paper's healthy cell), ``model`` for the walled
    capsule (the three from its own radius, viscosity and kS at its scale), else ``given``."""
    from softprop.units import WALLED_SCALE_DIMENSIONS, lattice_si_block

    scale = cfg.si_scale()
    given = {k: getattr(cfg, k) for k in WALLED_SCALE_DIMENSIONS}
    source = "default" if all(v == RbcLbmConfig.model_fields[k].default for k, v in given.items()) else "given"
    if cfg.particle == "capsule":
        source = "model"
    extra = {"radius": f"{cfg.radius:.6g} um", "viscosity_fluid": f"{cfg.viscosity:.6g} mPa*s",
             "modulus": f"{cfg.modulus:.6g} uN/m"}
    return lambda summary: lattice_si_block(scale, source, summary["params"], summary, extra)


def quasi_steady_engine(cfg: RbcLbmConfig, engine_cls, system, particle, wf):
    """The engine of a quasi-steady walled run (slit, bim) over the right-hand side ``system``, at its step:
    ``dt_over_tR`` t_R, or 80% of the scheme's stability limit from the membrane's largest relaxation rate at the
    start shape (deterministic: a resume gets the same), at most the flow's wall-strain limit."""
    from softprop.hydro.integrators import INTEGRATORS

    origin = cfg.start_origin()
    rotation = cfg.start_rotation()
    rate = None
    opts = cfg.engine_config  # the quasi-steady engines' section: integrator, dt_over_tR
    scheme = opts.integrator
    if opts.dt_over_tR == 0 or scheme in ("rkc2", "auto"):
        rate = system.max_rate(particle.instance(origin, rotation))
        system.n_eval = 0  # the estimate's solves are not part of the run
    # the flow's own time scale: a step shears the cell by at most SLIT_MAX_WALL_STRAIN at the wall (binding for
    # soft cells, C1 >~ 0.3 at chi 0.375, and the capsule's C1 1.65; the relaxation limits the stiff ones)
    flow_dt = SLIT_MAX_WALL_STRAIN * 0.5 * cfg.ny / (2.0 * wf.peak())
    if scheme == "auto":
        # heun while its stable step resolves the relaxation (>= HEUN_MIN_DT_OVER_TR t_R) or the flow's limit and,
        # for a step given, is at least that step; else the stabilised scheme
        heun_dt = 0.8 * INTEGRATORS["heun"].stability / rate
        if opts.dt_over_tR > 0:
            need = opts.dt_over_tR * cfg.t_R  # the step given is the step taken
        else:
            need = min(max(HEUN_MIN_DT_OVER_TR * cfg.t_R, heun_dt), flow_dt)
        scheme = "heun" if heun_dt >= need else "rkc2"
    if opts.dt_over_tR > 0:
        dt = opts.dt_over_tR * cfg.t_R
    elif scheme == "rkc2":
        dt = min(RKC_DT_OVER_TR * cfg.t_R, flow_dt)
    else:
        dt = min(0.8 * INTEGRATORS[scheme].stability / rate, flow_dt)
    check_step_cap(cfg, wf, min(dt, float(cfg.T1)), "dt_over_tR" if opts.dt_over_tR > 0 else "periods")
    return engine_cls(system, scheme, dt=min(dt, float(cfg.T1)), fast_forward=cfg.fast_forward,
                      origin=origin, rotation=rotation, rate=rate, frozen=cfg.frozen)


#: the dimensions of the ``engine_info`` keys every quasi-steady walled engine reports (:func:`quasi_steady_run`)
QUASI_STEADY_INFO_DIMS = {"integrator": None, "stages": "1", "dt": "time", "dt_over_tR": "1", "grid": "length",
                          "rhs_evaluations": "1", "rhs_per_period": "1"}


def quasi_steady_run(cfg: RbcLbmConfig, engine, info: dict | None = None, own: dict | None = None,
                     own_dims: dict | None = None) -> Built:
    """The run of a quasi-steady walled engine: the loop settings, the regime, the summary's ``lattice`` block
    (the groups without Re, t_R, the grid's nodes, the step and scheme, the shape at the section ends, and
    ``info``, as schema 3 had it; ``mlups`` does not apply) and its ``engine_info`` (the scheme, its stages and
    step, the grid, the right-hand sides in all and per period, and the engine's ``own`` quantities with their
    dimensions ``own_dims``)."""
    from softprop.config.lattice import groups_of

    particle = engine.particle
    wf = engine.system.waveform
    scheme = engine.scheme
    step = {"dt": engine.dt, "dt_over_tR": engine.dt / cfg.t_R, "integrator": scheme.name}
    # schema 3's block names the stages of the stabilised scheme only (null for heun, euler, rk4)
    block = {"groups": {k: v for k, v in groups_of(cfg).items() if k != "Re"}, "t_R_steps": cfg.t_R,
             "nodes": cfg.Sx * cfg.ny * cfg.Sz, **step, "stages": scheme.stages if scheme.name == "rkc2" else None,
             **(info or {})}

    def extras(st) -> dict:
        return {"volume_change": particle.volume_change(st.x), "lattice": {**block, "shape": shape_block(st, particle)}}

    def report(st) -> dict:
        # the scheme at the run's end: the stability recheck may have added RKC stages on the way
        return {**step, "integrator": engine.scheme.name, "stages": engine.scheme.stages,
                "grid": [cfg.Sx, cfg.ny, cfg.Sz], "rhs_evaluations": int(st.n_eval),
                "rhs_per_period": st.n_eval / st.period if st.period > 0 else None, **(own or {})}

    return Built(engine, wf, loop_options(cfg), walled_regime(cfg, particle, wf), extras=extras,
                 units={"length": "dx", "time": "dt"}, scale=si_scale_of(cfg), info=report,
                 info_dims={**QUASI_STEADY_INFO_DIMS, **(own_dims or {})})


__all__ = ["CHECK_EVERY", "QUASI_STEADY_INFO_DIMS", "check_step_cap", "loop_options", "quasi_steady_engine", "quasi_steady_run",
           "shape_block", "si_scale_of", "slit_workers", "walled_regime"]
