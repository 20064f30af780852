"""The boundary-integral engine (``engine = bim``): the walled membrane without a kernel length scale, the slit
engine's stepping over :class:`softprop.hydro.bim_slit.SlitBimSystem` (the exact plane Poiseuille flow at the nodes
plus the slit single layer of the membrane's force density; docs/bim.md "The engine").
"""
from __future__ import annotations

import numpy as np

from softprop.config import P
from softprop.engines.protocol import Built, StepFailure
from softprop.engines.slit import SlitEngine, SlitSection


#: the finest smooth-part grid ``bim_grid`` allows (spacing 1/4 dx: 64 times the cells of the lattice grid)
BIM_GRID_MAX = 4
#: ``bim_local``: the local part's far-rule sums a run may take (hydro/bim_slit.LOCAL_METHODS less the cell list,
#: which is the flat sum's slower equal)
BIM_LOCAL_METHODS = ("flat", "ewald")
#: ``bim_local = ewald``: the second split parameter times the rest mesh's mean edge (inside the broad optimum of
#: scans at 2562 and 10242 nodes, alpha2 1.6-2.3 and 3.3-3.9; the rule gives 1.89 and 3.77: docs/bim.md "The local
#: part split once more"), and at least twice bim_alpha
EWALD_ALPHA_EDGE = 0.55


class BimSection(SlitSection):
    """The boundary-integral engine's own keys (``engine = bim``; a ``[bim]`` table): the slit engine's time scheme
    and step, the split parameter of the slit single layer and the refinement of its smooth part's grid."""

    bim_alpha: float = P(0.0, "1/dx", "engine=bim: the split parameter of the slit single layer (the Gaussian's "
                         "width is 1/bim_alpha; 0: 4 / (ny/2 - 1.3 r0), the shortest local part that fits between "
                         "the wall and the cell; at most bim_grid, one per spacing of the smooth part's grid; "
                         "docs/bim.md)", lo=0, lo_open=False, hi=BIM_GRID_MAX, hi_open=False)
    bim_grid: int = P(1, "-", "engine=bim: the smooth part's grid spacing is 1/bim_grid lattice spacings (the same box, "
                      "walls and split: the grid's own error alone changes; docs/bim.md \"The grid floor\")",
                      lo=1, lo_open=False, hi=BIM_GRID_MAX, hi_open=False)

    bim_local: str = P("flat", "-", "engine=bim: the local part's far-rule sum: flat (every pair, O(N^2)) or ewald "
                       "(split once more at a larger alpha: the short part by cells, the smooth band on a Gaussian-"
                       "gridded box; the same sum to 2e-7, the faster from 2562 nodes, benchmarks/bim_cost.py; "
                       "docs/bim.md \"The local part split once more\")", choices=BIM_LOCAL_METHODS)

    # bim_grid and bim_local came after the bim rows were committed: at their defaults they stay out of a run's
    # parameters (and hash)
    omit_at_default = ("bim_grid", "bim_local")


class BimEngine(SlitEngine):
    """The walled membrane by the boundary-integral method (``engine = bim``; docs/bim.md "The engine"): the slit
    engine's stepping, fast-forward and checks on :class:`softprop.hydro.bim_slit.SlitBimSystem`, the slit single
    layer of the membrane's force density instead of the immersed boundary (no kernel, no grid at the membrane).

    A step that would bring a node within the split's local range of a wall (``cutoff / alpha``, where the
    local part would leak through it) stops the run as a numerical failure naming ``bim_alpha``. With the system's
    volume correction on (its default) every step ends on the volume it started with.
    """

    name = "bim"
    method = "bim"

    def step(self, t: float, x: np.ndarray, te: float):
        from softprop.errors import ParameterError

        op = self.system.op
        try:
            s = super().step(t, x, te)
        except ParameterError as e:
            # the operator refuses a state whose membrane is within cutoff/alpha of a wall (or wider than the
            # box); met inside a step (a stage, or a start state such as an orbit search's trial) that is the
            # state failing, not the user's parameter: the run stops as a numerical failure with its last state
            if e.name not in ("alpha", "x"):
                raise
            raise StepFailure(f"in the step from t = {t:.6g} a stage's membrane left the split's admissible region "
                              f"({e}): set a larger bim_alpha (at most 1 per grid spacing)") from None
        metric = self.system.volume_correction
        if metric is not None and not self.frozen:
            from softprop.hydro.bim_slit import restore_volume
            from softprop.models.particles.mesh import volume

            # the velocity projection makes the discrete volume rate zero; what a step still changes is the time
            # scheme's error (first order in the step): projected back onto the step's start volume (Hairer,
            # Lubich & Wanner IV.4; docs/bim.md "Volume correction")
            s = s._replace(x=restore_volume(s.x, op.faces, volume(x, op.faces), metric))
        if float(np.abs(s.x[1]).max()) + op.rc > op.W:
            raise StepFailure(f"a membrane node came within the local range cutoff/alpha = {op.rc:.3g} of a wall at "
                              f"t = {t + s.h:.6g}: set a larger bim_alpha (at most 1 per grid spacing)",
                              rejected=s.rejected, evaluations=s.evaluations)
        return s


def ewald_alpha(alpha: float, particle) -> float:
    """``bim_local = ewald``'s second split parameter (1/length): max(2 alpha, :data:`EWALD_ALPHA_EDGE` / the mean
    edge of ``particle``'s rest mesh). From the rest mesh, not a state: a resumed run takes the same split as the
    uninterrupted one."""
    from softprop.models.particles.mesh import mean_edge_length

    return max(2.0 * alpha, EWALD_ALPHA_EDGE / mean_edge_length(particle.instance(), particle.faces))


def make(cfg) -> BimEngine:
    """The boundary-integral engine of ``cfg``: the same RBC, box, placement, waveform and time stepping as the
    slit engine, the membrane's flow the slit single layer of its force density
    (:class:`softprop.hydro.bim_slit.SlitSingleLayer` on the lattice run's grid refined ``bim_grid`` times, dx =
    1/bim_grid; split parameter ``bim_alpha``, 0 for :func:`softprop.hydro.bim_slit.default_alpha`)."""
    from softprop.engines.common import quasi_steady_engine
    from softprop.errors import ParameterError
    from softprop.hydro.bim_slit import SlitBimSystem, SlitSingleLayer, default_alpha

    particle = cfg.make_particle()
    wf = cfg.make_waveform()
    sec = cfg.engine_config
    alpha = sec.bim_alpha if sec.bim_alpha > 0 else default_alpha(0.5 * cfg.ny, cfg.r0)
    if alpha > sec.bim_grid:
        grid = "1 per grid spacing" if sec.bim_grid == 1 else f"bim_grid = {sec.bim_grid} per lattice spacing"
        raise ParameterError("bim_alpha", f"must be <= {grid} (the grid resolves the Gaussian), got {alpha:.4g}"
                                          + ("" if sec.bim_alpha > 0 else
                                             f": the channel's {cfg.ny} spacings leave too little room for r0 = "
                                             f"{cfg.r0:g}; use a wider channel, a smaller r0 or a larger bim_grid"))
    try:
        # the smooth part's grid refines the lattice's by bim_grid: the same box and walls (lattice units), a
        # spacing 1/bim_grid
        local = {}
        if sec.bim_local == "ewald":
            local = {"local_method": "ewald", "ewald_alpha": ewald_alpha(alpha, particle)}
        op = SlitSingleLayer(particle.faces, half_gap=0.5 * cfg.ny, box=(cfg.Sx, cfg.Sz), dx=1.0 / sec.bim_grid,
                             alpha=alpha, mu=cfg.eta, **local)
        op.check_margin(particle.instance(cfg.start_origin(), cfg.start_rotation()))
    except ParameterError as e:
        if e.name != "alpha":
            raise
        # the operator's split parameter is this run's bim_alpha: the user's key, with the operator's range
        raise ParameterError("bim_alpha", str(e).split(": ", 1)[1]) from None
    system = SlitBimSystem(particle, op, wf)
    return quasi_steady_engine(cfg, BimEngine, system, particle, wf)


def build(cfg) -> Built:
    """The boundary-integral run of ``cfg``; its summary's ``lattice`` block adds the split (``bim_alpha``,
    ``bim_cutoff``) and the grid's refinement (``bim_grid``), its ``engine_info`` the split and the local part's
    range (``alpha``, ``cutoff``, ``local_range``), the volume correction's metric (None: off) and the local sum
    (``local_method``; ``ewald_alpha``, its second split parameter, None for the flat sum)."""
    from softprop.engines.common import quasi_steady_run

    engine = make(cfg)
    op = engine.system.op
    return quasi_steady_run(cfg, engine, {"bim_alpha": op.alpha, "bim_cutoff": op.cutoff,
                                          "bim_grid": cfg.engine_config.bim_grid},
                            own={"alpha": op.alpha, "cutoff": op.cutoff, "local_range": op.rc,
                                 "volume_correction": engine.system.volume_correction,
                                 "local_method": op.local_method, "ewald_alpha": op.ewald_alpha},
                            own_dims={"alpha": "length-1", "cutoff": "1", "local_range": "length",
                                       "volume_correction": None, "local_method": None, "ewald_alpha": "length-1"})


__all__ = [
    "BIM_GRID_MAX", "BIM_LOCAL_METHODS", "EWALD_ALPHA_EDGE", "BimEngine", "BimSection", "build", "ewald_alpha",
    "make",
]
