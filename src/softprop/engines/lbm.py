"""The lattice-Boltzmann engine (``engine = lbm``): the membrane in the walled D3Q19 channel, coupled by the
immersed boundary, time step 1 (lattice units).

:class:`LatticeEngine` is the stepper; :func:`build` assembles it from an :class:`~softprop.config.RbcLbmConfig`
(channel, particle, waveform, drive, immersed boundary: the one place a lattice run is put together), and
:func:`measure_mlups` times its coupled step. The fluid's PDFs and velocity field are its resumable state beyond
:class:`~softprop.core.state.RunState` (``checkpoint_arrays``).
"""
from __future__ import annotations

import math

import numpy as np

from softprop.config import EngineSection, P
from softprop.engines.protocol import Built, SectionEnd, Step, StepFailure, relative_speed
from softprop.errors import ParameterError, SimulationError


class LbmSection(EngineSection):
    """The lattice engine's own keys (``engine = lbm``; ``--set collision=trt`` or a ``[lbm]`` table): the fluid's
    collision, streaming, driving, backend and start state. The lattice's Reynolds number ``Re`` is its own group
    (``EngineSpec.own_groups``)."""

    collision: str = P("bgk", "-", "collision operator: bgk (the paper's) or trt (magic 3/16: the wall at +-w "
                       "for every tau)", choices=("bgk", "trt"))
    streaming: str = P("aa", "-", "streaming pattern: aa (in place, one PDF array) or pull (two arrays); the same "
                       "flow to round-off, aa 1.1-1.6x faster here", choices=("aa", "pull"))
    start: str = P("rest", "-", "fluid at t = 0: rest (the paper's) or periodic (the periodic flow of the waveform: "
                   "no start-up transient)", choices=("rest", "periodic"))
    drive: str = P("force", "-", "driving of u~(t)", choices=("force", "pi"))
    backend: str = P("cpu", "-", "cpu, or gpu (needs cupy and a CUDA GPU)", choices=("cpu", "gpu"))

    def check_run(self, cfg) -> None:
        """A duct (walls in z too) runs on the CPU from rest: the GPU coupling wraps z over the box, and the
        periodic start is the slit's flow."""
        if cfg.make_domain().walled[2]:
            if self.backend == "gpu":
                raise ParameterError("domain", "duct runs on backend=cpu: the GPU coupling wraps z over the box")
            if self.start != "rest":
                raise ParameterError("start", f"{self.start} is the slit's periodic flow; a duct starts at rest "
                                              "(start=rest)")


class LatticeEngine:
    """A membrane particle in the lattice-Boltzmann channel (immersed boundary), time step 1.

    Step order (Krüger et al. 2011): (1) membrane forces at the node positions X(t); (2) force field = spread
    nodal forces (the previous step's supports cleared), the driving force density f(t) a kernel parameter;
    (3) collide and stream (Guo forcing; the fused kernel also outputs the velocity u(t) that entered this
    collision, half-force shift included); (4) interpolate u(t) to the nodes; (5) move X(t + 1) = X(t) + U. A
    node moving more than 0.5 dx in a step, NaN or Mach > 0.1 stops the run (last good state written).

    Phase fast-forward: the walled channel is invariant under lattice translations along x, so once the particle
    (and with it the flow around it) is steady in a constant section, advancing m steps equals shifting the fluid
    and the particle by an integer n = v m lattice sites. The engine picks n = floor(v * remaining) and
    m = round(n / v); the position error of a jump is at most v/2 (< 1e-3 dx at the paper's velocities).
    Steadiness is paced by max(t_R, 5 tau_visc), tau_visc = 4 w^2 / (pi^2 nu).

    Parameters
    ----------
    particle : ParticleType or Suspension
    channel : softprop.lbm.channel.Channel
    waveform : Waveform
        Integer section lengths (time steps).
    drive : softprop.lbm.drive.Drive
    ib : softprop.lbm.ibm.ImmersedBoundary
    origin : (3,) or None
        Where the particle's centre starts (lattice units); None for a suspension (its own placement).
    rotation : (3, 3) or None
        The particle's orientation at the start (its reference turned about its centre); None: as the reference.
    check_every : int
        Steps between the channel's NaN/Mach checks.
    start : {'rest', 'periodic'}
        The fluid at t = 0: at rest (the paper's), or in the periodic flow of the waveform
        (:func:`softprop.lbm.channel.periodic_profile` of the drive's body forces), which removes the start-up
        transient of the fluid (a one-off forward shift of the cell in the first period).
    frozen : bool
        Move the membrane rigidly: the node velocities' rigid-body projection
        (:func:`softprop.hydro.rigid.rigid_projection`), and the start shape placed nearest to the moved nodes
        (:func:`~softprop.hydro.rigid.rigid_fit`), so the shape cannot change (the kinematic-reversibility floor,
        docs/slit.md). The membrane forces of the frozen shape still act on the fluid.
    """

    name = "lbm"
    method = "lbm"
    counts_rhs = False
    switch_resets_minima = False
    #: periodic along x and z, walls in y
    boundary = ("periodic", "none", "periodic")

    def __init__(self, particle, channel, waveform, drive, ib, origin=None, check_every: int = 50,
                 start: str = "rest", rotation=None, frozen: bool = False):
        T = waveform.period
        if abs(T - round(T)) > 1e-9 or any(abs(s.t1 - round(s.t1)) > 1e-9 for s in waveform.sections()):
            raise ParameterError("T1", "lattice runs need integer section lengths (in time steps)")
        self.particle = particle
        self.channel = channel
        self.waveform = waveform
        self.drive = drive
        self.ib = ib
        self.origin = origin
        self.rotation = rotation
        self.check_every = check_every
        if start not in ("rest", "periodic"):
            raise ParameterError("start", f"must be 'rest' or 'periodic', got {start!r}")
        if start == "periodic" and any(s.amplitude is None for s in waveform.sections()):
            raise ParameterError("start", "periodic needs a piecewise-constant waveform (rectangular)")
        self.start = start
        self.frozen = bool(frozen)
        self._shape = particle.instance(origin, rotation) if self.frozen else None
        cfg = channel.cfg
        self.t_relax = max(particle.relaxation_time(cfg.eta), 5 * 4 * cfg.w**2 / (math.pi**2 * cfg.nu))
        self._F = None
        self._U = None
        self._amp = None
        self._support = None

    def initial_positions(self) -> np.ndarray:
        # called once, for a fresh run: the fluid's initial state belongs to the same moment
        if self.start == "periodic":
            from softprop.lbm.channel import periodic_profile, poiseuille_force

            cfg = self.channel.cfg
            secs = self.waveform.sections()
            forces = [poiseuille_force(s.amplitude, cfg.w, cfg.eta) for s in secs]
            self.channel.set_velocity_profile(periodic_profile(self.channel.y, forces, [s.t1 - s.t0 for s in secs],
                                                               cfg.w, cfg.eta, cfg.rho))
        return self.particle.instance(self.origin, self.rotation)

    def begin(self, state) -> None:
        self.drive.integral = state.drive_integral
        self._F = np.zeros_like(state.x)
        self._U = np.zeros_like(state.x)
        # from here on the force field holds only this engine's spread forces
        self.channel.force[...] = 0.0
        self._support = None

    def save(self, state) -> None:
        state.drive_integral = self.drive.integral

    def checkpoint_arrays(self) -> dict:
        """The fluid part of the state (views of the channel's arrays, ghost layers included: the in-place
        pattern keeps PDFs there between steps; the PI drive reads the velocity; ``phase`` is the streaming
        parity and whether the ghost copies are done)."""
        ch = self.channel
        host = ch.state_arrays(("src", "u"))
        return {"pdfs": host["src"], "velocity": host["u"], "phase": ch.phase}

    def restore(self, arrays: dict, t: float) -> None:
        """Load the fluid part of a checkpoint (``arrays`` as written from :meth:`checkpoint_arrays`)."""
        mine = self.checkpoint_arrays()
        if "phase" not in arrays and self.channel.cfg.streaming == "pull":
            # checkpoints written before the in-place pattern existed: the pull pattern has no phase
            mine.pop("phase")
        for k, dst in mine.items():
            if k not in arrays:
                raise ValueError(f"the checkpoint has no lattice array {k}")
            if arrays[k].shape != dst.shape:
                raise ValueError(f"lattice array {k} {arrays[k].shape} does not match this run's {dst.shape}")
        for k, dst in mine.items():
            dst[...] = arrays[k]
        self.channel.state_loaded(("src", "u"))
        self.channel.time = int(t)

    def begin_section(self, sec, ts: float, te: float) -> None:
        self._amp = sec.amplitude

    def step(self, t: float, x: np.ndarray, te: float):
        n = int(round(t))
        amp = self._amp if self._amp is not None else self.waveform(n)
        F, U, ch = self._F, self._U, self.channel
        self.particle.forces(x, F)
        ch.body_force = self.drive.force(ch, amp)
        # the force field holds only the last step's spread forces: clear their supports, not the whole field;
        # the kernel weights at x serve spreading now, interpolation after the fluid step and the next clearing
        sup = self.ib.support(x, ch.force.shape)
        if self._support is not None:
            self.ib.clear(None, ch.force, support=self._support)
        self.ib.spread(F, x, ch.force, support=sup)
        self._support = sup
        try:
            ch.step(1, check_every=self.check_every)
        except SimulationError as e:
            raise StepFailure(str(e), last_good=True) from None
        self.ib.interpolate(ch.velocity, x, U, support=sup)
        umax = float(np.abs(U).max())
        if not umax <= 0.5:
            raise StepFailure(f"a membrane node moved {umax:.3g} dx (> 0.5) in step {n}", last_good=True)
        if self.frozen:
            from softprop.hydro.rigid import rigid_fit, rigid_projection

            U[...] = rigid_projection(x, U)
            return Step(1.0, rigid_fit(self._shape, x + U), float(x[0].mean()), float(U[0].mean()))
        return Step(1.0, np.ascontiguousarray(x + U), float(x[0].mean()), float(U[0].mean()))

    def velocities(self, x: np.ndarray) -> np.ndarray:
        return self._U

    def deformation(self, x: np.ndarray, v: np.ndarray, t_skip: float) -> float:
        # a membrane's shape changes only through the normal velocity of its surface relative to the centre:
        # tank-treading (nodes sliding along a steady surface, which the flow past a walled cell keeps up) is
        # steady; without faces every relative velocity counts. Over the whole skip: the walled cell's shape
        # relaxes over tens of t_R (docs/lbm.md), and a drift that is small over t_relax adds up over the skip
        faces = getattr(self.particle, "faces", None)
        if faces is None:
            speed = relative_speed(v)
        else:
            from softprop.analysis.shape import shape_change_speed

            speed = shape_change_speed(x, v, faces)
        return speed * max(t_skip, self.t_relax)

    def jump(self, t: float, x: np.ndarray, te: float, disp: np.ndarray):
        v = float(self._U[0].mean())
        if v == 0:
            return None
        shift = int(math.floor(abs(v) * (te - t))) * (1 if v > 0 else -1)
        m = int(round(shift / v)) if shift else 0
        if not (shift and 0 < m <= te - t):
            return None
        self.channel.shift_x(shift)
        x_new = x.copy()
        x_new[0] += shift
        return t + m, np.ascontiguousarray(x_new), float(m)

    def end_section(self, te: float, x: np.ndarray) -> SectionEnd:
        return SectionEnd(float(self._U[0].mean()))


def make(cfg, particle=None, origin=None, waveform=None, threads: int | None = None) -> LatticeEngine:
    """The lattice engine of ``cfg`` (channel, particle, waveform, drive, immersed boundary): the one place a walled
    lattice run is assembled (the run, the MLUPS measurement, Fig. S1's suspension, the capsule cross-check of
    :mod:`softprop.apps.experiments.validation` and ``benchmarks/bench_lbm.py`` use it).

    Parameters
    ----------
    cfg : RbcLbmConfig
    particle : particle type, optional
        Instead of ``cfg``'s (its ``make_particle``): a particle placed at ``origin`` (None: as it is, no
        rotation), e.g. Fig. S1's :class:`~softprop.models.particles.suspension.Suspension` of four cells.
    origin : (3,) array_like, optional
        Where ``particle`` is placed (dx; y from the mid-plane); only with ``particle``.
    waveform : Waveform, optional
        Instead of ``cfg``'s (e.g. a steady flow, :class:`softprop.flows.waveforms.Steady`).
    threads : int, optional
        OpenMP threads of the fluid kernel (default: ``SOFTPROP_LBM_THREADS``, else 1).
    """
    from softprop.engines.common import CHECK_EVERY, check_step_cap
    from softprop.lbm.channel import WALLS, Channel, ChannelConfig, gpu_array_module, lbm_threads
    from softprop.lbm.drive import Drive
    from softprop.lbm.ibm import ImmersedBoundary

    if origin is not None and particle is None:
        raise ValueError("origin places a particle given to make(); cfg's own is placed by y0, x0, z0")
    wf = cfg.make_waveform() if waveform is None else waveform
    check_step_cap(cfg, wf, 1.0, "T1")  # one lattice step per time unit
    opts = cfg.engine_config
    if not isinstance(opts, LbmSection):
        raise ParameterError("engine", f"must be a fluid-lattice engine to build the lattice channel; this run has "
                                       f"engine={cfg.engine}")
    gpu = opts.backend == "gpu"
    if gpu:
        gpu_array_module("backend")  # a one-line error when cupy or a device is missing
    # a duct (domain=duct) has walls in z too: bounce-back there, and an immersed boundary that does not wrap z
    domain = cfg.make_domain()
    duct = domain.walled[2]
    ch = Channel(ChannelConfig(Sx=cfg.Sx, ny=cfg.ny, Sz=cfg.Sz, tau=cfg.tau, collision=opts.collision,
                               streaming=opts.streaming, precision=cfg.precision,
                               threads=1 if gpu else (lbm_threads() if threads is None else threads),
                               target="gpu" if gpu else "cpu",
                               walls=WALLS[1] if duct else WALLS[0]))
    placed = particle is None
    particle = cfg.make_particle() if placed else particle
    engine = LatticeEngine(particle, ch, wf, Drive(opts.drive),
                           ImmersedBoundary(cfg.ny, cfg.kernel, nz=cfg.Sz if duct else None),
                           origin=cfg.start_origin() if placed else origin, check_every=CHECK_EVERY, start=opts.start,
                           rotation=cfg.start_rotation() if placed else None, frozen=cfg.frozen)
    engine.boundary = domain.h5md_boundary  # the trajectory's box: z is no periodic axis in a duct
    return engine


def build(cfg) -> Built:
    """The lattice run of ``cfg``: the engine, its loop settings (the fluid's and the membrane's checks at one
    interval), the regime, the summary's ``mlups`` and ``lattice`` block (groups, Mach number, node updates,
    the shape at the section ends) and its ``engine_info`` (the fluid's layout, collision, kernel, drive, Mach
    number and node updates)."""
    from softprop.engines.common import loop_options, shape_block, si_scale_of, walled_regime
    from softprop.config.lattice import plan

    engine = make(cfg)
    wf = engine.waveform
    particle = engine.particle
    nodes = cfg.Sx * cfg.ny * cfg.Sz
    p = plan(cfg)
    lattice = {k: p[k] for k in ("groups", "mach", "t_R_steps", "nodes", "node_updates")}

    def mlups(st) -> float:
        return nodes * st.steps / max(st.wall_s, 1e-9) / 1e6

    def extras(st) -> dict:
        return {"volume_change": particle.volume_change(st.x), "mlups": mlups(st),
                "lattice": {**lattice, "shape": shape_block(st, particle)}}

    ch = engine.channel.cfg
    # what the run computed, not how fast or on how many threads (a resumed run's engine_info is the
    # uninterrupted one's; the speed is the top-level mlups)
    layout = {"collision": ch.collision, "tau": ch.tau, "streaming": ch.streaming, "precision": ch.precision,
              "target": ch.target, "kernel": cfg.kernel, "drive": cfg.engine_config.drive, "grid": [cfg.Sx, cfg.ny, cfg.Sz],
              "mach": p["mach"]}

    def info(st) -> dict:
        return {**layout, "node_updates": nodes * st.steps}

    return Built(engine, wf, loop_options(cfg, engine.check_every), walled_regime(cfg, particle, wf), extras=extras,
                 units={"length": "dx", "time": "dt"}, scale=si_scale_of(cfg), info=info, info_dims=LATTICE_INFO_DIMS)


#: the dimensions of the lattice engine's ``engine_info`` keys (:func:`build`)
LATTICE_INFO_DIMS = {"collision": None, "tau": "time", "streaming": None, "precision": None, "target": None,
                     "kernel": None, "drive": None, "grid": "length", "mach": "1", "node_updates": "1"}


def measure_mlups(cfg, steps: int = 40, threads: int | None = None) -> float:
    """Lattice updates per second of the coupled step (fluid + this config's cell) on this machine: ``steps``
    steps after two warm-up steps (kernel generation and compilation excluded: the in-place pattern's odd kernel
    and its bounce-back are first used, and compiled, in the second step); ``threads`` as :func:`make`."""
    import time

    from softprop.core.state import RunState

    eng = make(cfg, threads=threads)
    wf = eng.waveform
    x = eng.initial_positions()
    eng.begin(RunState(t=0.0, x=x))
    eng.begin_section(wf.sections()[0], 0.0, float(cfg.T1))
    try:
        for n in range(2):
            x = eng.step(float(n), x, float(cfg.T1)).x
        eng.channel.synchronize()
        t0 = time.perf_counter()
        for n in range(2, steps + 2):
            x = eng.step(float(n), x, float(cfg.T1)).x
        eng.channel.synchronize()  # a GPU's kernels run asynchronously: time them to their end
    except StepFailure as e:
        # the explicit membrane update is unstable for these lattice moduli (they grow as nu^2 at fixed groups)
        raise SimulationError(f"these lattice values are unstable ({e}) within the {steps + 2} steps of the "
                              "measurement: lower tau or the moduli (kS, kB), or refine r0") from None
    return cfg.Sx * cfg.ny * cfg.Sz * steps / (time.perf_counter() - t0) / 1e6


__all__ = ["LATTICE_INFO_DIMS", "LatticeEngine", "build", "make", "measure_mlups"]
