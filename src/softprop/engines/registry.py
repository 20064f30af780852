"""One entry per hydrodynamic engine: what the rest of the package needs to know about an engine without naming it.

An engine is the solver that turns a membrane's forces into its node velocities (the Stokesian mobility of the
unbounded flow, the walled lattice-Boltzmann channel, the steady slit Stokes solver). Code elsewhere asks the
registry (``get(name).walls``, ``walled_engines()``, ``get(name).label``) instead of comparing names. The config's,
the planner's, the report's and the figures' engine tables are functions of the registry, read at each use: a
built-in engine is registered here, in this module, and an engine added at run time (:func:`register`, a test's
toy engine) is seen by every one of them (issue 39). Each engine is one module of this package
(:mod:`~softprop.engines.stokes`, :mod:`~softprop.engines.lbm`, :mod:`~softprop.engines.slit`,
:mod:`~softprop.engines.bim`): its step class and its ``build(cfg)``, which the spec's ``builder`` names and
:meth:`EngineSpec.build` imports on first use (the registry imports no solver).

>>> from softprop.engines import get, walled_engines
>>> walled_engines()
('lbm', 'slit', 'bim')
>>> get("slit").quasi_steady, get("lbm").quasi_steady
(True, False)
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Callable

from softprop.errors import ParameterError, did_you_mean


@dataclass(frozen=True)
class EngineSpec:
    """An engine's key, labels and capabilities.

    Parameters
    ----------
    name : str
        The key users set (``--set engine=NAME``, ``sort --method NAME``) and the summary's ``engine``.
    label : str
        Its name in the walled report's tables and figure legends.
    method_label : str
        Its name in a sorting plan's point labels.
    description : str
        One line for a plan's ``source`` and for ``--help``.
    walls : bool
        Runs the walled channel (the ``rbc`` and ``capsule`` models' walled runs, the planner's walled methods).
    fluid_lattice : bool
        Steps a fluid lattice: its runs are sized in node updates (softprop.config.lattice.plan) and its state carries the
        fluid's memory.
    quasi_steady : bool
        No fluid memory: the node positions at a period's start determine the period (``softprop orbit`` needs it).
    section : str or type, optional
        The engine's config section (``"module:Class"``, imported on first use, or the class): a
        :class:`softprop.config.EngineSection` whose fields are the keys only this engine reads, with their
        defaults, units, ranges and docs (decision 57). A walled run holds it as ``engine_config``; its keys are
        refused, naming an engine that reads them, with an engine that does not, and left out of that engine's
        parameters and hash. Two engines may share a key (bim's section extends slit's). None: no keys of its own.
    own_groups : tuple of str
        Dimensionless groups only this engine reads (the lattice's Reynolds number ``Re``): given with another
        engine, refused as its keys are.
    numerics_keys : tuple of str
        Keys that change the numerics, not the physics (the walled report compares such variants with their base
        as numerics checks).
    figure_presets : tuple of (str, str), optional
        The walled figures' ``softprop run rbc`` preset on this engine, (quick, full).
    markers : dict
        Figure style per confinement chi ('0.375', '0.500'): (colour, marker).
    filled : bool
        Filled markers in the walled figures (the other engines' are open).
    aliases : dict
        Models this engine runs as another model: ``{"rbc": "rbc_stokes"}`` makes ``run rbc --set engine=NAME``
        the run of ``rbc_stokes``.
    legacy_names : tuple of str
        Names older softprop versions wrote in checkpoints and summaries for this engine (read as ``name``).
    domains : tuple of str
        The walled geometries it runs (softprop.flows.domain: ``slit``, walls in y; ``duct``, walls in y and z).
    experimental : str
        Empty for a validated engine; else why its numbers are not yet trusted (the planner warns with it).
    builder : str or callable
        ``"module:function"`` (imported on first use) or the function itself: ``build(cfg) ->``
        :class:`softprop.engines.protocol.Built`, the engine, waveform, loop settings, regime and summary
        quantities of a config (an :class:`~softprop.config.RbcLbmConfig` for a walled engine, a
        :class:`~softprop.config.RunConfig` for the Stokesian one).
    """

    name: str
    label: str
    method_label: str
    description: str
    walls: bool
    fluid_lattice: bool = False
    quasi_steady: bool = True
    section: str | type | None = None
    own_groups: tuple[str, ...] = ()
    numerics_keys: tuple[str, ...] = ()
    figure_presets: tuple[str, str] | None = None
    markers: dict = field(default_factory=dict)
    filled: bool = False
    aliases: dict = field(default_factory=dict)
    legacy_names: tuple[str, ...] = ()
    domains: tuple[str, ...] = ()
    experimental: str = ""
    builder: str | Callable | None = None

    def build(self, cfg):
        """The run of ``cfg`` on this engine (:attr:`builder`)."""
        fn = self.builder
        if fn is None:
            raise ValueError(f"engine {self.name!r} has no builder")
        return _load(fn, "build")(cfg)

    def section_model(self) -> type | None:
        """The engine's config section class (:attr:`section`, imported now), or None where it has none."""
        return None if self.section is None else _load(self.section, "Section")

    @property
    def own_keys(self) -> tuple[str, ...]:
        """The keys only this engine reads: its section's fields and its own groups."""
        section = self.section_model()
        return (*(section.model_fields if section is not None else ()), *self.own_groups)


def _load(obj, default: str):
    """``obj`` itself, or the attribute a ``"module:attr"`` string names (imported now)."""
    if not isinstance(obj, str):
        return obj
    mod, _, attr = obj.partition(":")
    return getattr(importlib.import_module(mod), attr or default)


#: every engine, in the order the package lists them (the first walled one is the walled runs' default)
ENGINES: dict[str, EngineSpec] = {}


def register(spec: EngineSpec, replace: bool = False) -> EngineSpec:
    """Add ``spec`` to :data:`ENGINES` (a name already taken is refused unless ``replace``)."""
    if not isinstance(spec, EngineSpec):
        raise TypeError(f"register takes an EngineSpec, got {type(spec).__name__}")
    if spec.name in ENGINES and not replace:
        raise ValueError(f"engine {spec.name!r} is registered already")
    taken = {n: s.name for s in ENGINES.values() for n in s.legacy_names if s.name != spec.name}
    clash = [n for n in (spec.name, *spec.legacy_names) if n in taken]
    if clash:
        raise ValueError(f"engine name {clash[0]!r} is a legacy name of {taken[clash[0]]!r}")
    ENGINES[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove an engine (a test's toy engine); the built-in ones stay unless named."""
    ENGINES.pop(name, None)


def canonical(name: str) -> str:
    """The registered name of ``name`` (a legacy name, e.g. ``stokesian``, maps to its engine)."""
    if name in ENGINES:
        return name
    for s in ENGINES.values():
        if name in s.legacy_names:
            return s.name
    return name


def get(name, key: str = "engine") -> EngineSpec:
    """The spec of engine ``name`` (or a legacy name); an unknown one is a :class:`ParameterError` naming ``key``."""
    if not isinstance(name, str):
        raise ParameterError(key, f"must be one of {', '.join(ENGINES)}, got {name!r}")
    spec = ENGINES.get(canonical(name))
    if spec is None:
        raise ParameterError(key, f"must be one of {', '.join(ENGINES)}, got {name!r}" + did_you_mean(name, ENGINES))
    return spec


def walled_engines() -> tuple[str, ...]:
    """The names of the walled engines, in registry order (the first is :data:`DEFAULT_WALLED`)."""
    return tuple(n for n, s in ENGINES.items() if s.walls)


def engine_keys() -> dict[str, tuple[str, ...]]:
    """Each walled engine's own config keys (``{name: own_keys}``, registry order): a key set with another engine
    is refused naming one that reads it (:func:`softprop.config.foreign_keys`)."""
    return {n: s.own_keys for n, s in ENGINES.items() if s.walls}


def fluid_lattice_engines() -> tuple[str, ...]:
    """The walled engines that step a fluid lattice (their runs are sized in node updates)."""
    return tuple(n for n, s in ENGINES.items() if s.walls and s.fluid_lattice)


def model_aliases() -> dict[str, dict[str, str]]:
    """model -> {engine: the model it runs as}, merged over every engine's ``aliases`` (``run rbc --set
    engine=stokes`` is the run of ``rbc_stokes``)."""
    out: dict[str, dict[str, str]] = {}
    for name, spec in ENGINES.items():
        for model, target in spec.aliases.items():
            out.setdefault(model, {})[name] = target
    return out


register(EngineSpec(
    name="stokes", builder="softprop.engines.stokes:build", label="Stokesian", method_label="Stokes",
    description="RBC membrane in the unbounded Stokesian flow at the cell's own T1/t_R", walls=False,
    aliases={"rbc": "rbc_stokes", "capsule": "capsule"}, legacy_names=("stokesian",)))
register(EngineSpec(
    name="lbm", builder="softprop.engines.lbm:build", label="lattice", method_label="LBM",
    description="RBC in the walled lattice-Boltzmann channel at the preset's T1", walls=True, fluid_lattice=True,
    quasi_steady=False, section="softprop.engines.lbm:LbmSection", own_groups=("Re",),
    figure_presets=("quick", "paper"), domains=("slit", "duct"),
    markers={"0.375": ("tab:red", "o"), "0.500": ("tab:blue", "s")}))
register(EngineSpec(
    name="slit", builder="softprop.engines.slit:build", label="slit", method_label="slit Stokes",
    description="RBC in the walled slit (steady Stokes) channel at the preset's T1", walls=True,
    section="softprop.engines.slit:SlitSection", numerics_keys=("integrator", "dt_over_tR"),
    figure_presets=("half", "paper"),
    domains=("slit",),
    markers={"0.375": ("darkred", "^"), "0.500": ("navy", "v")}, filled=True))
register(EngineSpec(
    name="bim", builder="softprop.engines.bim:build", label="boundary integral", method_label="BIM",
    description="RBC between the slit walls by the boundary-integral method at the preset's T1", walls=True,
    section="softprop.engines.bim:BimSection",
    numerics_keys=("integrator", "dt_over_tR", "bim_alpha", "bim_grid"),
    figure_presets=("half", "paper"), markers={"0.375": ("darkgreen", "D"), "0.500": ("olive", "d")}, filled=True,
    domains=("slit",),
    experimental="its walled-study rows are at 162 nodes (the 642-node rows in progress; a period at 2562 nodes "
                 "costs hours), its mesh convergence is measured on the first forward section only, and its default "
                 "grid carries ~3% of the disturbance velocity (docs/bim.md 'The grid floor')"))

#: the walled runs' default engine (the paper's): its parameters leave out the others' keys and ``engine`` itself,
#: so every hash made before a second walled engine existed stays the same
DEFAULT_WALLED = walled_engines()[0]
#: the engine of the unbounded Stokesian models (every model's run without walls; the planner's default method)
DEFAULT_UNBOUNDED = next(n for n, s in ENGINES.items() if not s.walls)
#: the engine of the walled figures (Figs. 1 and 5, the sickle example's walled estimate) unless a figure's table
#: sets ``engine``: the slit engine runs the paper's T1 = 87 t_R at r0 = 4.5 in minutes per point (decision 41)
FIGURE_ENGINE = "slit"

__all__ = ["DEFAULT_UNBOUNDED", "DEFAULT_WALLED", "ENGINES", "FIGURE_ENGINE", "EngineSpec", "canonical", "engine_keys", "fluid_lattice_engines", "get", "model_aliases", "register",
           "unregister", "walled_engines"]
