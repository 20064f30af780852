"""The slit engine (``engine = slit``): the membrane between two walls without a fluid lattice, the Stokesian
engine's schemes over the steady slit Stokes right-hand side (:class:`softprop.hydro.slit.SlitSystem`: forces ->
spread -> steady slit solve -> interpolate + Poiseuille).

:class:`SlitEngine` is the stepper; :func:`build` assembles it from an :class:`~softprop.config.RbcLbmConfig`
(the lattice run's grid, particle, kernel, box and placement). Quasi-steady: a resume needs only the node
positions and time.
"""
from __future__ import annotations

import math

import numpy as np

from softprop.config import SLIT_INTEGRATORS, EngineSection, P
from softprop.engines.protocol import Built, StepFailure
from softprop.engines.stokes import StokesianEngine
from softprop.errors import ParameterError


class SlitSection(EngineSection):
    """The quasi-steady walled engines' own keys (``engine = slit``, and bim's :class:`~softprop.engines.bim.BimSection`
    extends it; ``--set integrator=heun`` or a ``[slit]`` table): the time scheme of the node positions and its
    step."""

    integrator: str = P("auto", "-", "engine=slit or bim: time-integration scheme of the node positions (auto: heun "
                        "where its stable step is >= 0.1 t_R, else rkc2; docs/slit.md)", choices=SLIT_INTEGRATORS)
    dt_over_tR: float = P(0.0, "t_R", "engine=slit or bim: time step in units of t_R (0: heun/euler/rk4 at 80% of the "
                          "scheme's stability limit, from the membrane's largest relaxation rate at the start; rkc2 "
                          "at 0.25 t_R, its stages from that rate; either at most a wall shear strain of 0.1 per "
                          "step)", lo=0, lo_open=False, hi=10, hi_open=False)


class SlitEngine(StokesianEngine):
    """A membrane in the walled slit without a fluid lattice: the Stokesian engine's schemes over the steady slit
    Stokes right-hand side (:class:`softprop.hydro.slit.SlitSystem`).

    The flow is quasi-steady (no fluid state): a resume needs only the node positions and time. The slit is
    periodic along x and z and its solve is translation invariant along x (Fourier), so the fast-forward's
    translation of the cell is exact up to the kernel's grid dependence.

    Parameters
    ----------
    system : SlitSystem
    integrator : str
        A key of ``INTEGRATORS`` or ``rkc2`` (the stabilised scheme, its stages from ``rate``).
    dt, rtol, fast_forward, blowup_factor : float
        As :class:`~softprop.engines.stokes.StokesianEngine`'s.
    origin : tuple of float, optional
        The cell's start centre (grid units, y from the channel centre).
    rotation : (3, 3) array, optional
        The start shape's rotation.
    rate : float, optional
        The membrane's largest relaxation rate at the start shape (1/time): rkc2's stage count and the
        stiffness recheck at each section start.
    frozen : bool
        Move the membrane rigidly (as :class:`~softprop.engines.lbm.LatticeEngine`'s ``frozen``): the system's node
        velocities are their rigid-body projection and every step ends with the start shape placed nearest to the
        nodes.
    """

    name = "slit"
    method = "slit"
    switch_resets_minima = True
    boundary = ("periodic", "none", "periodic")

    def __init__(self, system, integrator: str = "heun", dt: float = 1.0, rtol: float = 1e-7,
                 fast_forward: float = 0.0, blowup_factor: float = 1e3, origin=None, rotation=None,
                 rate: float | None = None, frozen: bool = False):
        from softprop.hydro.integrators import RKC2

        stabilised = integrator == "rkc2"
        super().__init__(system, "heun" if stabilised else integrator, dt, rtol, fast_forward, blowup_factor)
        if stabilised:
            if rate is None:
                raise ParameterError("integrator", "rkc2 needs the membrane's largest relaxation rate")
            # the stage count from the spectral radius at the start shape, with the scheme's 20% margin
            self.scheme = RKC2.for_rate(dt, rate)
        self._base_scheme = self.scheme
        self._radius = self.scheme.stability
        self._recheck = rate is not None and self._radius is not None and not self.scheme.adaptive
        self._first = False
        self.origin = origin
        self.rotation = rotation
        self.frozen = bool(frozen)
        system.frozen = self.frozen
        self._shape = self.particle.instance(origin, rotation) if self.frozen else None

    def initial_positions(self) -> np.ndarray:
        return self.particle.instance(self.origin, self.rotation)

    def begin_section(self, sec, ts: float, te: float) -> None:
        super().begin_section(sec, ts, te)
        self.scheme = self._base_scheme
        self._first = self._recheck

    def _stable_for_shape(self, t: float, x: np.ndarray, te: float) -> None:
        """The stiffness rechecked at the start of every section (the rate measured at the start shape can grow as
        the cell deforms): if the membrane's largest rate at x puts this section's step within 10% of the
        scheme's stability edge, take a smaller step (fixed-step schemes: 80% of the edge) or more stages (rkc2)
        for this section. A function of the section's start state only, so a resumed run decides the same."""
        from softprop.hydro.integrators import RKC2

        rate = self.system.max_rate(x, iterations=20)
        if rate * self._h <= 0.9 * self._radius:
            return
        if isinstance(self.scheme, RKC2):
            self.scheme = RKC2.for_rate(self._h, rate)
        else:
            n = max(1, math.ceil((te - t) / (0.8 * self._radius / rate) - 1e-9))
            self._h = (te - t) / n

    def step(self, t: float, x: np.ndarray, te: float):
        if self._first:
            self._first = False
            self._stable_for_shape(t, x, te)
        s = super().step(t, x, te)
        if self.frozen:
            from softprop.hydro.rigid import rigid_fit

            # the scheme's stages move the nodes rigidly to its order: the start shape, placed nearest, is exact
            s = s._replace(x=rigid_fit(self._shape, s.x))
        # a node that reaches the walls (|y| >= w) has left the fluid: the kernel then reads no flow there
        if not float(np.abs(s.x[1]).max()) < self.system.solver.w:
            raise StepFailure(f"a membrane node reached the wall at t = {t + s.h:.6g}", rejected=s.rejected,
                              evaluations=s.evaluations)
        return s

    def jump(self, t: float, x: np.ndarray, te: float, disp: np.ndarray):
        # the slit is translation invariant along x and z only: a jump carries no drift across the gap (the
        # section's y drift is then integrated by steps, which check the walls)
        return super().jump(t, x, te, np.array([disp[0], 0.0, disp[2]]))

    def deformation(self, x: np.ndarray, v: np.ndarray, t_skip: float) -> float:
        # as the lattice engine: only the membrane's normal velocity changes its shape, over the whole skip
        from softprop.analysis.shape import shape_change_speed

        return shape_change_speed(x, v, self.particle.faces) * max(t_skip, self.t_relax)


def make(cfg) -> SlitEngine:
    """The slit engine of ``cfg`` (steady slit Stokes on the lattice run's grid, the same RBC, kernel, box and
    placement). The time step: ``dt_over_tR`` t_R, or 80% of the scheme's stability limit from the membrane's
    largest relaxation rate at the start shape (deterministic: a resume gets the same)."""
    from softprop.engines.common import quasi_steady_engine, slit_workers
    from softprop.hydro.slit import SlitStokes, SlitSystem
    from softprop.lbm.ibm import ImmersedBoundary

    particle = cfg.make_particle()
    wf = cfg.make_waveform()
    solver = SlitStokes(cfg.Sx, cfg.ny, cfg.Sz, cfg.eta, precision=cfg.precision, workers=slit_workers())
    system = SlitSystem(particle, solver, ImmersedBoundary(cfg.ny, cfg.kernel), wf)
    return quasi_steady_engine(cfg, SlitEngine, system, particle, wf)


def build(cfg) -> Built:
    """The slit run of ``cfg`` (:func:`softprop.engines.common.quasi_steady_run` of :func:`make`)."""
    from softprop.engines.common import quasi_steady_run

    return quasi_steady_run(cfg, make(cfg), own={"kernel": cfg.kernel, "precision": cfg.precision})


__all__ = ["SlitEngine", "build", "make"]
