"""The config models: one pydantic model per concern, the presets, and the resolution of flat values into them.

:class:`RunConfig` assembles the concerns (:class:`FluidConfig`, :class:`FlowConfig`, a particle config of
:data:`PARTICLE_CONFIGS`, :class:`NumericsConfig`, :class:`OutputConfig`) of one Stokesian model and resolves a
flat ``{key: value}`` mapping into them (:meth:`RunConfig.from_flat`); :class:`RbcLbmConfig` is the walled RBC run
(lattice units; :func:`resolve_rbc_lbm` applies its presets and groups, ``engine`` picks the hydrodynamics), and
:class:`WalledSection` the lattice of a Stokesian model on a walled engine. Fields are made with
:func:`softprop.config.fields.P`.
"""
from __future__ import annotations

import math
import sys
import warnings
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, field_serializer, model_validator

from softprop.config.fields import (MAX_SAMPLES, MAX_SAMPLES_PER_PERIOD, P, SoftpropWarning, Validated, coerce,
                                    number_text, short_value)
from softprop.engines import DEFAULT_WALLED, engine_keys, walled_engines
from softprop.engines import get as engine_spec
from softprop.errors import ParameterError, did_you_mean
from softprop.flows.domain import DOMAINS
from softprop.config.lattice import CS, GROUPS, MACH_MAX, MAX_AXIS, MAX_STEPS, apply_groups, lattice_viscosity

#: a fixed-step scheme's dt must give every section of the waveform at least this many steps (a dt beyond a
#: section ran it in one truncated step: `run minimal --set periods=1 --set dt=5` reported v/u~ = -240)
MIN_STEPS_PER_SECTION = 10


class FluidConfig(Validated):
    eta: float = P(1.0, "viscosity", "dynamic viscosity of the suspending liquid", lo=0)


class FlowConfig(Validated):
    u1: float = P(40.0, "length/time", "forward centre-line velocity (the velocity scale of piecewise/table); its "
                  "sign sets the direction")
    A: float = P(2.0, "1", "oscillation asymmetry T2/T1 = -u1/u2 (rectangular, smoothed, two_harmonic)", lo=0)
    T1: float = P(0.6, "time", "duration of the forward section (the time scale of piecewise/table)", lo=0)
    w: float = P(3.0, "length", "channel half-width (walls at y = +-w; unbounded flow otherwise)", lo=0)
    waveform: str = P("rectangular", "-", "time dependence of the amplitude", choices="waveforms")
    tau_s: float = P(0.0, "time", "switch width of the 'smoothed' waveform", lo=0, lo_open=False)
    u2: float | None = P(None, "length/time", "backward velocity; default -u1/A (non-progressing)")
    levels: tuple[float, ...] | None = P(None, "u1", "piecewise: section amplitudes in units of u1")
    durations: tuple[float, ...] | None = P(None, "T1", "piecewise: section lengths in units of T1")
    table_t: tuple[float, ...] | None = P(None, "T1", "table: sample times in units of T1 from 0 to the period "
                                          "(or table = 'trace.csv' with columns t/T1, u/u1)")
    table_u: tuple[float, ...] | None = P(None, "u1", "table: centre-line velocities in units of u1")
    allow_net_flow: bool = Field(False, description="allow a waveform with a net flow (no zero-mean check)")

    def check(self) -> None:
        if self.u1 == 0:
            raise ParameterError("u1", "must be a finite non-zero velocity, got 0")
        if self.u2 is not None and not self.allow_net_flow and self.waveform == "rectangular":
            if not math.isclose(self.u2, -self.u1 / self.A, rel_tol=1e-12):
                raise ParameterError("u2", f"conflicts with u1 and A: a zero-mean flow needs u2 = -u1/A = "
                                     f"{-self.u1 / self.A:.6g}; set allow_net_flow=true for a net flow")
        if self.waveform != "smoothed" or self.tau_s > 0:
            self.make_waveform()  # refuses parameters of another waveform, a net flow, bad levels or samples
        if self.waveform not in ("piecewise", "table"):
            # each of u1, T1 and A finite, u2 = -u1/A or the period T1 (1 + A) can still be beyond a float
            if self.u2 is None and not math.isfinite(self.U2):
                raise ParameterError("A", f"must keep u2 = -u1/A finite, i.e. A > "
                                          f"{abs(self.u1) / sys.float_info.max:.3g} at u1 = {self.u1:.6g}, got "
                                          f"{self.A:.6g}")
            if not math.isfinite(self.period):
                raise ParameterError("A", f"must keep the period T1 (1 + A) finite, i.e. A < "
                                          f"{sys.float_info.max / self.T1 - 1:.3g} at T1 = {self.T1:.6g}, got "
                                          f"{self.A:.6g}")

    def make_waveform(self):
        from softprop.flows.waveforms import make_waveform

        kw = dict(u2=self.u2, levels=self.levels, durations=self.durations, table_t=self.table_t,
                  table_u=self.table_u, allow_net_flow=self.allow_net_flow)
        if self.waveform in ("rectangular", "smoothed", "two_harmonic"):
            kw["A"] = self.A
        if self.waveform == "smoothed" or self.tau_s > 0:
            kw["tau_s"] = self.tau_s
        return make_waveform(self.waveform, self.u1, self.T1, **kw)

    @property
    def T2(self) -> float:
        """Duration of everything after the forward section (A T1 for the rectangular pulse)."""
        return self.period - self.T1

    @property
    def period(self) -> float:
        if self.waveform in ("piecewise", "table"):
            return self.make_waveform().period
        return self.T1 * (1 + self.A)

    @property
    def U2(self) -> float:
        """Backward velocity: -u1/A, u2, or the strongest backward level of a piecewise/table waveform."""
        if self.waveform in ("piecewise", "table"):
            vals = self.levels if self.waveform == "piecewise" else self.table_u
            back = [v for v in vals if v < 0]
            return self.u1 * (min(back) if back else 0.0)
        return -self.u1 / self.A if self.u2 is None else self.u2

    @property
    def U1(self) -> float:
        """Forward velocity: u1, or the strongest forward level of a piecewise/table waveform."""
        if self.waveform in ("piecewise", "table"):
            vals = self.levels if self.waveform == "piecewise" else self.table_u
            return self.u1 * max(v for v in vals)
        return self.u1

    def make_profile(self):
        from softprop.flows.profiles import PlanePoiseuille

        return PlanePoiseuille(self.w)


class MinimalConfig(Validated):
    a: float = P(0.1, "length", "bead radius", lo=0)
    b: float = P(2.0, "length", "rest length of the short springs (d0 = 2b)", lo=0)
    k: float = P(60.0, "force/length", "spring constant", lo=0)

    def check(self) -> None:
        if not 2 * self.a < self.b:
            raise ParameterError("a", f"must be below b/2 = {self.b / 2:.4g} (beads of radius a would overlap at "
                                      f"the rest length b), got {self.a!r}")

    def make_particle(self):
        from softprop.models.particles.minimal import minimal_model

        return minimal_model(self.a, self.b, self.k)


class RingConfig(Validated):
    a: float = P(0.1, "length", "bead radius", lo=0)
    r0: float = P(3.0, "length", "radius of the initial circle (d0 = 2 r0)", lo=0)
    k: float = P(10.0, "force/length", "bond spring constant", lo=0)
    kappa: float = P(50.0, "energy", "bending rigidity", lo=0)
    N: int = P(10, "1", "number of beads", lo=3, lo_open=False, hi=10_000, hi_open=False)

    def check(self) -> None:
        spacing = 2 * self.r0 * math.sin(math.pi / self.N)
        if not 2 * self.a < spacing:
            raise ParameterError("a", f"must be below half the bead spacing 2 r0 sin(pi/N) = {spacing:.4g} (beads "
                                      f"of radius a would overlap), got {self.a!r}")

    def make_particle(self):
        from softprop.models.particles.ring import ring_polymer

        return ring_polymer(self.a, self.r0, self.k, self.kappa, int(self.N))


class NumericsConfig(Validated):
    dt: float = P(2e-5, "time", "time step (fixed-step schemes; first trial step for adaptive ones)", lo=0)
    integrator: str = P("euler", "-", "time-integration scheme", choices="integrators")
    mobility: str = P("oseen", "-", "hydrodynamic mobility tensor", choices="mobilities")
    rtol: float = P(1e-7, "1", "adaptive schemes: local error tolerance relative to d0", lo=0)
    fast_forward: float = P(0.0, "1", "phase fast-forward: error budget of a skipped section in units of d0 "
                            "(0 = off)", lo=0, lo_open=False, hi=1)
    periods: int = P(10, "1", "number of flow periods", lo=1, lo_open=False)
    max_steps: int = P(100_000_000, "1", "hard cap on accepted steps", lo=1, lo_open=False)



class OutputConfig(Validated):
    samples_per_period: int = P(400, "1", "centre samples recorded per period", lo=2, lo_open=False,
                                hi=MAX_SAMPLES_PER_PERIOD, hi_open=False)
    snapshot_every: int = P(10, "1", "bead positions stored every this many samples", lo=1, lo_open=False)


class CapsuleConfig(Validated):
    a: float = P(0.2, "length", "bead radius", lo=0)
    b: float = P(1.0, "length", "mean initial edge length of the icosphere (b = 1: r0 = 6.634); with r0 given it "
                                "follows r0", lo=0)
    r0: float | None = P(None, "length", "capsule radius: the mesh edge b follows it, so the cell is the same at "
                                         "every subdivisions (default: none, the radius of edge b)", lo=0)
    kS: float = P(0.2, "energy/area", "Neo-Hookean shear modulus kappa_S", lo=0)
    kB: float = P(0.1, "energy", "bending rigidity kappa_B of the dihedral bending energy", lo=0, lo_open=False)
    kV: float = P(3.0, "energy/volume", "volume modulus kappa_V", lo=0, lo_open=False)
    subdivisions: int = P(3, "1", "icosphere subdivisions (3: 642 nodes)", lo=0, lo_open=False, hi=5,
                          hi_open=False)

    @property
    def edge(self) -> float:
        """The mesh's mean edge length: b, or the edge that puts the nodes on the sphere of radius r0 (without r0
        and b, the paper's radius on every mesh: :func:`softprop.models.particles.capsule.mesh_radius`)."""
        from softprop.models.particles.capsule import edge_for_radius, mesh_radius

        r = mesh_radius(self.r0, "b" not in self.model_fields_set, int(self.subdivisions))
        return self.b if r is None else edge_for_radius(r, int(self.subdivisions))

    def check(self) -> None:
        default_b = type(self).model_fields["b"].default
        if self.r0 is not None and self.b != default_b:
            raise ParameterError("r0", f"and b = {self.b!r} both set the capsule's size; give one (r0: the mesh "
                                       "follows it at every subdivisions)")
        if not self.a < self.edge:
            raise ParameterError("a", f"must be below the mean edge length b = {self.edge:.6g} (the bead radius "
                                      f"would exceed the spring length), got {self.a!r}")

    def as_dict(self) -> dict[str, Any]:
        # r0 enters the parameters only when given, or when it is the paper's radius on another mesh (that run's
        # cell changed size with issue 37: a new hash, no stale checkpoint); every other run keeps its hash
        from softprop.models.particles.capsule import mesh_radius

        d = self.model_dump()
        if d["r0"] is None:
            r = mesh_radius(None, "b" not in self.model_fields_set, int(self.subdivisions))
            if r is None:
                del d["r0"]
            else:
                d["r0"] = r
        return d

    def make_particle(self):
        from softprop.models.particles.capsule import capsule

        return capsule(self.a, self.edge, self.kS, self.kB, self.kV, int(self.subdivisions))


#: the RBC's discretisations of the Helfrich bending energy (particles.rbc.BENDINGS; the first, the paper's, is the
#: default and is left out of the parameters, so that every earlier run keeps its hash)
BENDINGS = ("meyer", "juelicher", "juelicher_mixed")
BENDING_DOC = ("RBC bending, same kB: meyer (Meyer et al.'s force, the paper's; not an exact gradient), juelicher "
               "(Juelicher's edge-based energy, its exact gradient) or juelicher_mixed (the same with Meyer's "
               "mixed areas); docs/membranes.md")


def _without_default_bending(d: dict[str, Any]) -> dict[str, Any]:
    if d.get("bending") == BENDINGS[0]:
        del d["bending"]
    return d


class RbcStokesConfig(Validated):
    """The RBC membrane of the lattice runs (paper's moduli, lattice units) in the unbounded Stokesian flow."""

    a: float = P(0.0, "length", "bead radius (0: a fifth of the mean mesh edge, as for the capsule)", lo=0,
                 lo_open=False)
    r0: float = P(9.0, "length", "large radius of the biconcave shape (d0 = 2 r0)", lo=0)
    kS: float = P(6.51879e-4, "energy/area", "Skalak strain modulus (shear modulus kS/3)", lo=0)
    kalpha: float = P(6.51879e-2, "energy/area", "Skalak area-dilation modulus", lo=0)
    kB: float = P(2.08293e-4, "energy", "Helfrich bending modulus (E_B = 2 kB int H^2)", lo=0, lo_open=False)
    kV: float = P(6.51879e-2, "energy/volume", "volume modulus", lo=0, lo_open=False)
    subdivisions: int = P(3, "1", "icosphere subdivisions (3: 642 nodes)", lo=0, lo_open=False, hi=4,
                          hi_open=False)
    bending: str = P("meyer", "-", BENDING_DOC, choices=BENDINGS)

    def as_dict(self) -> dict[str, Any]:
        return _without_default_bending(self.model_dump())

    def make_particle(self):
        from softprop.models.particles.capsule import edge_for_radius
        from softprop.models.particles.rbc import red_blood_cell

        a = self.a or 0.2 * edge_for_radius(self.r0, int(self.subdivisions))
        return red_blood_cell(self.r0, a, self.kS, self.kalpha, self.kB, self.kV, int(self.subdivisions),
                              self.bending)


PARTICLE_CONFIGS = {"minimal": MinimalConfig, "ring": RingConfig, "capsule": CapsuleConfig,
                    "rbc_stokes": RbcStokesConfig}

#: the paper's values (parameter list `all_parameters` of the seed paper) where a model differs from the fields'
#: defaults: every particle config's own defaults are its paper values, and the shared flow, fluid and numerics
#: defaults are the minimal model's (its "d = 3" is read as the half-width w = 3, docs/decisions.md)
MODEL_DEFAULTS: dict[str, dict[str, Any]] = {
    "minimal": {},
    "ring": dict(u1=30.0, T1=10.0, w=6.0, dt=2e-4, periods=5),
    "capsule": dict(u1=1.5, T1=1250.0, w=20.0, dt=0.05, mobility="rpy"),
    # the lattice RBC run's parameters (eta = 1/6 at tau = 1, 2w = 47) in the unbounded Stokesian flow
    "rbc_stokes": dict(eta=1.0 / 6.0, u1=1.6e-3, A=4.0, T1=2e5, w=23.5, dt=1.0, periods=3, mobility="rpy",
                       integrator="dopri5", rtol=1e-6),
}

#: the concerns of every Stokesian model's run config besides its particle (table name: model)
CONCERNS = {"fluid": FluidConfig, "flow": FlowConfig, "numerics": NumericsConfig, "output": OutputConfig}


def expand_table(values: dict[str, Any] | None) -> dict[str, Any]:
    """``table = "trace.csv"`` (a relative trace, columns ``t/T1, u/u1``) read into ``table_t``/``table_u``.

    A trace in physical units needs the SI scales of ``softprop sort``/``softprop design``; a run config is in
    simulation units, so there it is refused with a pointer.
    """
    values = dict(values or {})
    path = values.pop("table", None)
    if path is None:
        return values
    if not isinstance(path, str):
        raise ParameterError("table", f"must be the path of a CSV file, got {short_value(path)}")
    if "table_t" in values or "table_u" in values:
        raise ParameterError("table", "give either table (a CSV file) or table_t and table_u, not both")
    from softprop.flows.waveforms import read_trace

    t, u, tu, uu = read_trace(path)
    if (tu, uu) != ("T1", "u1"):
        raise ParameterError("table", f"{path} is in physical units ({tu}, {uu}); a run config is in simulation "
                                      "units: give the columns as t/T1, u/u1, or use softprop sort/design, which "
                                      "convert SI traces")
    values.setdefault("waveform", "table")
    values["table_t"], values["table_u"] = tuple(map(float, t)), tuple(map(float, u))
    return values


class RunConfig(BaseModel):
    """A complete, resolved run description for one model (its concerns, each validated)."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    model: str
    fluid: FluidConfig
    flow: FlowConfig
    particle: Any
    numerics: NumericsConfig
    output: OutputConfig
    #: the SI meaning of the simulation units (``units.length`` ...; :mod:`softprop.config.physical`) and whether
    #: it was given (else the lab default): not a parameter of the physics, so not in the hash, the flat
    #: parameters nor the dump
    scale: Any = Field(default=None, exclude=True)
    scale_given: bool = Field(default=False, exclude=True)

    @field_serializer("particle")
    def _particle_params(self, particle):
        # the particle's own parameter form (a capsule without r0 leaves it out: the hashes of the points stay)
        return particle.as_dict()

    @classmethod
    def valid_keys(cls, model: str) -> list[str]:
        keys = []
        for c in (*CONCERNS.values(), PARTICLE_CONFIGS[model]):
            keys += list(c.model_fields)
        return keys

    @classmethod
    def from_flat(cls, model: str, values: dict[str, Any] | None = None, check_steps: bool = True) -> "RunConfig":
        """The resolved config of ``model`` with the flat ``values`` applied; ``check_steps=False`` skips the
        time-step check (:func:`check_dt`) for callers that do not integrate (``softprop theory``)."""
        if model not in PARTICLE_CONFIGS:
            raise ParameterError("MODEL", f"must be one of {', '.join(PARTICLE_CONFIGS)}, got {model!r}"
                                 + did_you_mean(model, PARTICLE_CONFIGS))
        merged = dict(MODEL_DEFAULTS[model])
        from softprop.config.physical import split_scale, to_numbers

        values, scale, scale_given = split_scale(values)
        values = expand_table(values)
        shaped = (values or {}).get("waveform") in ("piecewise", "table")
        for k in ("A", "u2", "tau_s"):
            if shaped and k in values:
                raise ParameterError(k, f"is not used by waveform={values['waveform']} (its levels/samples and "
                                        "durations set the shape); remove it")
        if shaped:
            merged.pop("A", None)
        for k, v in (values or {}).items():
            if k == "model":
                if v != model:
                    raise ParameterError("model", f"is {model!r} for this run, got {v!r}")
                continue
            merged[k] = v
        concerns = dict(CONCERNS, particle=PARTICLE_CONFIGS[model])
        owner = {}
        for cname, c in concerns.items():
            for name, info in c.model_fields.items():
                owner[name] = (cname, info.annotation)
        kwargs: dict[str, dict] = {c: {} for c in concerns}
        fields = {name: info for c in concerns.values() for name, info in c.model_fields.items()}
        merged = to_numbers(fields, merged, scale)
        for k, v in merged.items():
            if k not in owner:
                raise ParameterError(k or "''", f"unknown parameter for model {model!r}; valid keys: "
                                     + ", ".join(sorted(owner)) + did_you_mean(k, owner))
            cname, typ = owner[k]
            kwargs[cname][k] = coerce(k, v, typ)
        built = {c: concerns[c](**kw) for c, kw in kwargs.items()}
        n = built["numerics"].periods * built["output"].samples_per_period
        if n > MAX_SAMPLES:
            raise ParameterError("samples_per_period", f"times periods must be at most {MAX_SAMPLES:.3g} (the "
                                 f"samples are kept in memory), got {number_text(n)}")
        if check_steps:
            check_dt(built["numerics"], built["flow"], given=set(values or {}))
        return cls(model=model, scale=scale, scale_given=scale_given, **built)

    def param_fields(self) -> dict:
        """key -> pydantic FieldInfo of every parameter of this run's concerns."""
        return {name: info for part in (self.fluid, self.flow, self.particle, self.numerics, self.output)
                for name, info in type(part).model_fields.items()}

    @property
    def engine(self) -> str:
        """The engine of every Stokesian model's run (the registry's unbounded one)."""
        from softprop.engines import DEFAULT_UNBOUNDED

        return DEFAULT_UNBOUNDED

    def run_identity(self) -> tuple[str, dict[str, Any], int]:
        """(model, parameters, periods) of the run: the summary's ``model``, the parameters that key its checkpoint,
        and its length (the run core's :func:`softprop.core.execute.run_config`)."""
        return self.model, self.flat(), self.numerics.periods

    def flat(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.model}
        for part in (self.fluid, self.flow, self.particle, self.numerics, self.output):
            out.update(part.as_dict())
        out["u2"] = self.flow.U2
        out["T2"] = self.flow.T2
        return out

    def warn_regime(self, t_R: float, stiffness: float, zeta: float) -> list[str]:
        """Warnings for the paper's conditions T1, T2 >> t_R and an explicit-dt stability margin."""
        msgs = []
        for name, T in (("T1", self.flow.T1), ("T2", self.flow.T2)):
            if T < 10 * t_R:
                msgs.append(f"{name} = {T:.4g} is not much larger than t_R = {t_R:.4g} (the quasi-static "
                            "picture of the paper needs T >> t_R)")
        from softprop.hydro.integrators import INTEGRATORS

        if not INTEGRATORS[self.numerics.integrator].adaptive:
            # largest relaxation rate of the free-draining spring network
            lam = stiffness / zeta
            if self.numerics.dt * lam > 0.5:
                msgs.append(f"dt = {self.numerics.dt:.3g} is large for the stiffest mode (rate {lam:.3g}; "
                            f"explicit schemes need dt << {1 / lam:.3g}); use a smaller dt or integrator=dopri5")
        for m in msgs:
            warnings.warn(m, SoftpropWarning, stacklevel=2)
        return msgs


#: the waveform keys that set the sections' lengths (named when a section is too short for the default dt)
_SECTION_KEYS = ("A", "T1", "durations", "table_t", "u2")


def check_step_cap(numerics: "NumericsConfig", flow: "FlowConfig") -> None:
    """A fixed-step run that needs more than ``max_steps`` steps is refused before it starts (one line naming
    ``dt`` and the smallest dt that fits), instead of running for hours until the loop's ``max_steps`` guard stops
    it. Adaptive schemes choose their steps, and a phase fast-forward skips some, so neither is checked."""
    from softprop.hydro.integrators import INTEGRATORS

    scheme = INTEGRATORS.get(numerics.integrator)
    if scheme is None or scheme.adaptive or numerics.fast_forward > 0:
        return
    from softprop.errors import checked, extreme_key

    secs = flow.make_waveform().sections()
    # a run length beyond a float is the flow's doing (T1, A, durations) or the periods', never dt's
    flows = {**flow.as_dict(), "periods": numerics.periods}
    span = checked(extreme_key(flows, ("T1", "A", "durations", "table_t", "periods")) or "T1",
                   lambda: numerics.periods * (secs[-1].t1 - secs[0].t0), "the run's length periods x period")
    planned = span / numerics.dt
    if not planned <= numerics.max_steps:
        raise ParameterError("dt", f"dt = {numerics.dt:.4g} gives {planned:.4g} steps over {numerics.periods} "
                                   f"periods, more than max_steps = {numerics.max_steps}: dt must be >= "
                                   f"{span / numerics.max_steps:.4g} (or raise max_steps, or use integrator=dopri5)")


def check_dt(numerics: "NumericsConfig", flow: "FlowConfig", given=()) -> None:
    """A fixed-step scheme's ``dt`` resolves the waveform: every section takes at least
    :data:`MIN_STEPS_PER_SECTION` steps (no step crosses a switch, so a larger dt ran a section in one or two
    truncated steps and reported nonsense). Adaptive schemes choose their own steps (dt is their first trial).

    The refusal names ``dt`` with its valid range, unless the user gave a waveform key that made a section short
    and left dt at its default (``given``: the keys the user set): then that key (``A = 1e-300`` makes T2 tiny).
    """
    from softprop.hydro.integrators import INTEGRATORS

    scheme = INTEGRATORS.get(numerics.integrator)
    if scheme is None or scheme.adaptive:
        return
    secs = flow.make_waveform().sections()
    i, shortest = min(enumerate(s.t1 - s.t0 for s in secs), key=lambda x: x[1])
    limit = shortest / MIN_STEPS_PER_SECTION
    if numerics.dt > limit:
        which = f"section {i + 1} of {len(secs)}" if len(secs) > 1 else "the period"
        cause = [k for k in _SECTION_KEYS if k in given]
        if cause and "dt" not in given:
            raise ParameterError(cause[0], f"gives a section of the waveform ({which}) of {shortest:.4g}, fewer "
                                           f"than {MIN_STEPS_PER_SECTION} steps of dt = {numerics.dt:.4g} "
                                           f"(integrator={numerics.integrator}); every section must last at least "
                                           f"{MIN_STEPS_PER_SECTION * numerics.dt:.4g} (or set a smaller dt, or "
                                           "integrator=dopri5)")
        raise ParameterError("dt", f"must be in (0, {limit:.4g}] for integrator={numerics.integrator}: the "
                                   f"shortest section of the waveform ({which}, {shortest:.4g} long) needs at "
                                   f"least {MIN_STEPS_PER_SECTION} steps; got {numerics.dt:.4g} (or use "
                                   "integrator=dopri5, which chooses its steps)")


# the walled RBC run (``softprop run rbc``), lattice units

#: the fixed-step schemes of the slit engine (their stability radii are in softprop.hydro.slit)
SLIT_INTEGRATORS = ("auto", "euler", "heun", "rk4", "rkc2")
#: the walled runs' default engine (the registry's first walled one), whose parameters leave out the others' keys
#: and ``engine`` itself; the engines and the keys only each one reads are the registry's, read when a config is
#: checked (softprop.engines.walled_engines, engine_keys), so an engine registered at run time is one too
DEFAULT_ENGINE = DEFAULT_WALLED


class EngineSection(Validated):
    """The config section of one walled engine: the keys that engine alone reads (its own fields, with units,
    ranges and docs), as a member of the walled config's discriminated union (decision 57).

    Each engine declares its section in its own module (:class:`softprop.engines.lbm.LbmSection`,
    :class:`softprop.engines.slit.SlitSection`, :class:`softprop.engines.bim.BimSection`) and names it in its
    registry entry (``EngineSpec.section``); :class:`RbcLbmConfig` holds the section of its ``engine`` (the
    discriminator) as ``engine_config``, takes the section's keys flat (``--set collision=trt``, or a ``[lbm]``
    table of a config file) and writes them flat into its parameters, so a run's hash is the one it had before the
    sections. An engine without keys of its own has this empty section.

    A config is frozen: a variant with another section value is resolved anew (``resolve_rbc_lbm`` of its
    parameters with the key changed); ``model_copy(update={"integrator": ...})`` would set no field of the run.
    The field is typed ``Any`` and its member checked against the registry when a config is validated (a static
    union could not hold an engine registered at run time).
    """

    #: keys added after runs with this engine were committed: written into the run's parameters only where they
    #: differ from their defaults, so that every earlier run's hash (and checkpoint) stays the same
    omit_at_default: ClassVar[tuple[str, ...]] = ()

    def check_run(self, cfg: "RbcLbmConfig") -> None:
        """The rules that tie this section to the rest of the run ``cfg`` (raise ParameterError); none by default."""


def engine_section(engine: str) -> type[EngineSection]:
    """The section class of walled engine ``engine`` (the registry's ``EngineSpec.section``; the empty
    :class:`EngineSection` for an engine without keys of its own)."""
    return engine_spec(engine).section_model() or EngineSection


def section_fields() -> dict[str, Any]:
    """``{key: field}`` of every walled engine's section, in registry order (a key two engines share, as slit and
    bim share the time scheme, is listed once, with the first engine's field)."""
    out: dict[str, Any] = {}
    for name in walled_engines():
        for k, info in engine_section(name).model_fields.items():
            out.setdefault(k, info)
    return out


def walled_fields() -> dict[str, Any]:
    """``{key: field}`` of every flat key of the walled config: :class:`RbcLbmConfig`'s own fields and every walled
    engine's section fields (:func:`section_fields`), as ``--set`` and a config file give them."""
    own = {k: v for k, v in RbcLbmConfig.model_fields.items() if k != "engine_config"}
    return {**own, **section_fields()}


def foreign_keys(engine: str) -> dict[str, str]:
    """The keys that ``engine`` does not read, each with the first engine that does (the registry's
    :func:`~softprop.engines.engine_keys`; two engines may share a key, as slit and bim share the time scheme)."""
    table = engine_keys()
    own = set(table.get(engine, ()))
    out: dict[str, str] = {}
    for owner, keys in table.items():
        for k in keys:
            if owner != engine and k not in own:
                out.setdefault(k, owner)
    return out
#: the default step of the slit engine's rkc2 scheme (t_R): accuracy-limited, docs/slit.md's accuracy table
RKC_DT_OVER_TR = 0.25
#: the largest wall shear strain 2 |u|max dt / w of one slit step (the step's accuracy limit from the flow; the
#: default step is the smaller of it and the relaxation's)
SLIT_MAX_WALL_STRAIN = 0.1
#: integrator = auto takes heun while 80% of its stability limit is at least this step (t_R), rkc2 below
HEUN_MIN_DT_OVER_TR = 0.1


#: the walled run's keys of the numerical-floor diagnostics (start shift, mesh roll, frozen shape): a run's
#: parameters hold them only where they differ from their defaults
FLOOR_KEYS = ("x0", "z0", "roll", "frozen")

#: the walled run's SI scale keys (numbers in um, mPa s, uN/m, or quantities): never in the run's parameters
WALLED_SCALE_KEYS = ("radius", "viscosity", "modulus")  # softprop.units.WALLED_SCALE_DIMENSIONS

#: the membranes a walled run carries (``particle``): the first is the default, whose parameters leave the key out
WALLED_PARTICLES = ("rbc", "capsule")

#: the walled run's cross-sections (``domain``; softprop.flows.domain.DOMAINS, tested equal): the first is the
#: default, whose parameters leave out ``domain`` and ``aspect``
DUCT_DOMAINS = DOMAINS


class RbcLbmConfig(Validated):
    # the generated kernels index an axis with 32-bit integers (lattice.MAX_AXIS; the groups are bounded alike)
    Sx: int = P(128, "dx", "periodic box length along the flow", lo=8, lo_open=False, hi=MAX_AXIS, hi_open=False)
    ny: int = P(47, "dx", "fluid nodes across the channel (2w)", lo=4, lo_open=False, hi=MAX_AXIS, hi_open=False)
    Sz: int = P(128, "dx", "periodic box width", lo=8, lo_open=False, hi=MAX_AXIS, hi_open=False)
    tau: float = P(1.0, "dt", "BGK relaxation time", lo=0.5)
    # a cell below one lattice spacing is no cell the kernel can resolve (and r0 -> 0 divides by zero downstream)
    r0: float = P(9.0, "dx", "resolution: cell radius in lattice spacings (d0 = 2 r0); the physical radius is "
                  "`radius`", lo=1, lo_open=False)
    kS: float = P(6.51879e-4, "lattice", "Skalak strain modulus", lo=0)
    kalpha: float = P(6.51879e-2, "lattice", "Skalak area-dilation modulus", lo=0)
    kB: float = P(2.08293e-4, "lattice", "Helfrich bending modulus", lo=0, lo_open=False)
    kV: float = P(6.51879e-2, "lattice", "volume modulus", lo=0, lo_open=False)
    subdivisions: int = P(3, "1", "icosphere subdivisions of the mesh (3: 642 nodes)", lo=0, lo_open=False, hi=4,
                          hi_open=False)
    bending: str = P("meyer", "-", BENDING_DOC, choices=BENDINGS)
    u1: float = P(1.6e-3, "dx/dt", "forward centre-line velocity amplitude")
    A: float = P(4.0, "1", "asymmetry T2/T1 = -u1/u2 (rectangular)", lo=0)
    T1: int = P(200000, "dt", "forward section length (steps); the time scale of piecewise", lo=1, lo_open=False,
                hi=MAX_STEPS, hi_open=False)
    waveform: str = P("rectangular", "-", "rectangular (the paper's) or piecewise (levels, durations)",
                      choices=("rectangular", "piecewise"))
    levels: tuple[float, ...] | None = P(None, "u1", "piecewise: section amplitudes in units of u1")
    durations: tuple[float, ...] | None = P(None, "T1", "piecewise: section lengths in units of T1 (whole steps)")
    periods: int = P(3, "1", "flow periods", lo=1, lo_open=False)
    kernel: str = P("peskin4", "-", "immersed-boundary kernel", choices=("peskin4", "roma3", "hat2"))
    precision: str = P("double", "-", "floating point of the fluid: double, or single (float32, zero-centred "
                       "PDFs: 1.6x faster, ~4e-6 d0 error per period on the step, docs/lbm.md)",
                       choices=("double", "single"))
    y0: float = P(0.0, "dx", "start of the cell's centre off the mid-plane, along the wall normal y (|y0| + r0 < "
                  "ny/2)")
    tilt: float = P(0.0, "deg", "start orientation: the cell's axis (the flow direction x at 0) turned about z "
                    "towards y", lo=-90, hi=90, lo_open=False, hi_open=False)
    # the numerical-floor diagnostics (docs/slit.md, "The numerical floor"): left out of the parameters at their
    # defaults (FLOOR_KEYS), so every earlier run's hash stays the same
    x0: float = P(0.0, "dx", "start of the cell's centre along x, off the box centre Sx/2 (a sub-grid shift)")
    z0: float = P(0.0, "dx", "start of the cell's centre along z, off the box centre Sz/2 (a sub-grid shift)")
    roll: float = P(0.0, "deg", "start orientation: the mesh turned about the cell's axis (x) before the tilt (the "
                    "same shape, another mesh orientation)", lo=-180, hi=180, lo_open=False, hi_open=False)
    frozen: bool = P(False, "-", "move the membrane rigidly (the rigid-body projection of its node velocities): "
                     "the shape cannot change (the kinematic-reversibility floor)")
    # the cross-section (softprop.flows.domain.DOMAINS; docs/lbm.md "The rectangular duct", decision 49): the slit
    # is left out of the parameters, so every earlier run's hash stays the same
    domain: str = P(DUCT_DOMAINS[0], "-", "the channel's cross-section: slit (walls in y, periodic in z: the paper's) or duct "
                    "(walls in y and z, width Sz = aspect * ny; engine=lbm, backend=cpu)", choices=DUCT_DOMAINS)
    aspect: float | None = P(None, "1", "domain=duct: the duct's width / height (along z / along y); sets Sz = "
                             "aspect * ny, a whole number of nodes", lo=0)
    samples_per_period: int = P(400, "1", "centre samples per period", lo=2, lo_open=False,
                                hi=MAX_SAMPLES_PER_PERIOD, hi_open=False)
    snapshot_every: int = P(40, "1", "bead positions stored every this many samples", lo=1, lo_open=False)
    fast_forward: float = P(0.0, "1", "phase fast-forward error budget per section in d0 (0 = off)", lo=0,
                            lo_open=False, hi=1)
    particle: str = P("rbc", "-", "the membrane: rbc (biconcave, Skalak strain, Helfrich bending) or capsule (the "
                      "sphere of model capsule: neo-Hookean strain, dihedral bending; kalpha unused), set by "
                      "`softprop run capsule --set engine=...`", choices=WALLED_PARTICLES)
    engine: str = P(DEFAULT_WALLED, "-", "hydrodynamic engine: lbm (lattice Boltzmann, the paper's), slit (steady "
                    "slit Stokes on the same grid, no fluid lattice: docs/slit.md) or bim (the slit walls by the "
                    "boundary-integral method, no kernel: docs/bim.md)", choices="walled_engines")
    # the engine's own keys (its EngineSection, the discriminated union over the registry): built from the flat keys
    # by _engine_section, written flat by as_dict
    engine_config: Any = Field(default=None, description="the section of `engine`: the keys only that engine reads "
                               "(softprop.engines: LbmSection, SlitSection, BimSection)")
    # the SI scale (SCALE_KEYS): what dx, dt and the lattice viscosity stand for; never in the parameters (the
    # physics is in the groups, docs/decisions.md 48), as a Stokesian run's units.length, ...
    radius: float = P(4.0, "length", "SI scale: the cell's physical radius, which r0 lattice spacings stand for (dx = "
                      "radius / r0; default the paper's healthy cell, d0 = 8 um)", lo=0)
    viscosity: float = P(1.0, "viscosity", "SI scale: the fluid's viscosity, which the lattice viscosity (tau - 1/2)/3 "
                         "stands for", lo=0)
    modulus: float = P(7.0, "energy/area", "SI scale: the membrane's strain modulus, which the lattice kS stands for "
                       "(sets dt; default the paper's healthy cell)", lo=0)

    def run_identity(self) -> tuple[str, dict[str, Any], int]:
        """(model, parameters, periods) of the run (as :meth:`RunConfig.run_identity`): the particle's model
        name, :meth:`as_dict` and ``periods``."""
        return self.particle, self.as_dict(), self.periods

    def as_dict(self) -> dict[str, Any]:
        """The run's parameters: the fields as a plain dict with the engine's section written flat (the only
        engine keys it holds are its engine's); a lattice run also without ``engine`` (so that its hash, and every
        checkpoint and cache key made before the slit engine existed, stays the same)."""
        d = self.flat_dump()  # the section's keys flat, as before the sections: every hash stays
        if self.engine == DEFAULT_ENGINE:
            d.pop("engine")
        if self.particle == WALLED_PARTICLES[0]:
            d.pop("particle")  # the RBC's parameters (and hashes) as before the capsule could be walled
        else:
            d.pop("kalpha")  # the capsule's strain has no area-dilation term
        for k in FLOOR_KEYS:
            if d[k] == RbcLbmConfig.model_fields[k].default:
                d.pop(k)  # the diagnostics' keys at their defaults: the parameters (and hashes) as before them
        section = type(self.engine_config)
        for k in section.omit_at_default:
            if d[k] == section.model_fields[k].default:
                d.pop(k)  # a later section key at its default: the parameters (and hashes) as before it
        if self.domain == DUCT_DOMAINS[0]:
            d.pop("domain")  # the slit's parameters (and hashes) as before the duct
            d.pop("aspect")
        for k in WALLED_SCALE_KEYS:
            d.pop(k)  # the SI scale is no parameter of the physics: every hash and checkpoint stays
        return _without_default_bending(d)

    @field_serializer("engine_config")
    def _section_params(self, section):
        return section.model_dump()

    def flat_dump(self) -> dict[str, Any]:
        """Every field with the engine's section written flat (its keys beside the others, as ``--set`` gives
        them)."""
        d = self.model_dump()
        d.update(d.pop("engine_config"))
        return d

    @model_validator(mode="before")
    @classmethod
    def _engine_section(cls, data):
        """The section of ``engine`` (:class:`EngineSection`) from the flat keys it owns, or as given
        (``engine_config``: the section, or a mapping of its keys); a key of another engine is refused naming
        the engine that reads it."""
        if not isinstance(data, dict):
            return data
        engine = data.get("engine", cls.model_fields["engine"].default)
        if not isinstance(engine, str):
            return data  # the field's own check names it
        section = engine_section(engine)  # an unknown engine: one line naming `engine`
        data = dict(data)
        given = data.pop("engine_config", None)
        mine = {k: data.pop(k) for k in section.model_fields if k in data}
        for k, owner in foreign_keys(engine).items():
            if k in data:
                raise ParameterError(k, f"belongs to engine={owner}; this run has engine={engine} (remove {k}, or "
                                        f"set engine={owner})")
        if isinstance(given, EngineSection):
            if type(given) is not section:
                raise ParameterError("engine_config", f"is a {type(given).__name__}; engine={engine} takes its "
                                                      f"{section.__name__}")
            if mine:
                raise ParameterError(next(iter(mine)), "is given twice: as a key and in engine_config (give one)")
            data["engine_config"] = given
        elif given is not None and not isinstance(given, dict):
            raise ParameterError("engine_config", f"must be the {section.__name__} of engine={engine} or a mapping "
                                                  f"of its keys, got {short_value(given)}")
        else:
            twice = sorted(set(mine) & set(given or {}))
            if twice:
                raise ParameterError(twice[0], "is given twice: as a key and in engine_config (give one)")
            data["engine_config"] = section(**{**(given or {}), **mine})
        return data

    def si_scale(self):
        """The SI meaning of the lattice units (:func:`softprop.units.lattice_units`): dx = radius / r0, the
        lattice viscosity the fluid's ``viscosity``, the lattice kS the membrane's ``modulus``."""
        from softprop.units import lattice_units

        return lattice_units(self.radius, self.r0, self.viscosity, self.eta, self.modulus, self.kS)

    def make_particle(self):
        """The membrane of this run (``particle``) at its lattice values: the one place a walled run's particle
        type is built (every engine uses it)."""
        if self.particle == "capsule":
            from softprop.models.particles.capsule import capsule, edge_for_radius

            b = edge_for_radius(self.r0, self.subdivisions)
            # a bead radius of a fifth of the edge as in model capsule; the walled engines spread node forces with
            # the kernel and do not use it
            return capsule(a=0.2 * b, b=b, kS=self.kS, kB=self.kB, kV=self.kV, subdivisions=self.subdivisions)
        from softprop.models.particles.rbc import red_blood_cell

        return red_blood_cell(r0=self.r0, a=0.5, kS=self.kS, kalpha=self.kalpha, kB=self.kB, kV=self.kV,
                              subdivisions=self.subdivisions, bending=self.bending)

    @model_validator(mode="before")
    @classmethod
    def _duct_width(cls, data):
        """domain=duct: the box's z extent Sz is the duct's width aspect * ny (a whole number of nodes)."""
        if not (isinstance(data, dict) and str(data.get("domain", "")).lower() == DUCT_DOMAINS[1]):
            return data
        aspect, ny = data.get("aspect"), data.get("ny", cls.model_fields["ny"].default)
        if not (isinstance(aspect, float) and aspect > 0 and isinstance(ny, int) and not isinstance(ny, bool)):
            return data  # the fields' own checks name what is wrong
        width = aspect * ny
        n = round(width)
        if abs(width - n) > 1e-9 * width or n < 1:
            raise ParameterError("aspect", f"must make the duct's width aspect * ny a whole number of nodes, got "
                                           f"{aspect!r} * {ny} = {width:.6g} (e.g. aspect = {max(n, 1) / ny:.12g}, "
                                           f"{max(n, 1)}/{ny})")
        return {**data, "Sz": int(n)}

    def make_domain(self):
        """The :class:`~softprop.flows.domain.Domain` of this run (lattice units): a slit of height ny periodic
        over Sx and Sz, or a duct of height ny and width Sz = aspect * ny periodic over Sx."""
        from softprop.flows.domain import make_domain

        return make_domain(self.domain, float(self.ny), float(self.Sx), float(self.Sz), aspect=self.aspect)

    def _check_groups(self) -> None:
        """The dimensionless groups (what the run is: its summary, the sweep's tables) are finite normal floats,
        else one line naming the input farthest from the lattice's scale (kalpha = 1e308: kalpha_over_kS = inf)."""
        from softprop.errors import checked, extreme_key
        from softprop.config.lattice import groups_of

        key = extreme_key(self.flat_dump()) or "tau"
        try:
            groups = groups_of(self)
        except (OverflowError, ZeroDivisionError) as e:
            raise ParameterError(key, f"gives dimensionless groups beyond a float's range ({type(e).__name__}); "
                                      "use a value nearer the lattice's scale") from None
        for g, v in groups.items():
            checked(key, v, f"the group {g}", zero=g in ("kB_over_kS_r0sq", "kV_over_kS"))

    def check(self) -> None:
        if type(self.engine_config) is not engine_section(self.engine):
            raise ParameterError("engine_config", f"must be the {engine_section(self.engine).__name__} of "
                                                  f"engine={self.engine}, got {type(self.engine_config).__name__}")
        self.si_scale()  # a scale that is no finite normal number: one line naming the key
        if self.particle != WALLED_PARTICLES[0] and self.bending != BENDINGS[0]:
            raise ParameterError("bending", f"chooses the RBC's bending; the {self.particle} has its dihedral "
                                            f"bending, got {self.bending!r}")
        if self.u1 == 0:
            raise ParameterError("u1", "must be non-zero")
        self._check_groups()
        n = self.periods * self.samples_per_period
        if n > MAX_SAMPLES:  # the same memory guard as the Stokesian runs' (RunConfig.from_flat)
            raise ParameterError("samples_per_period", f"times periods must be at most {MAX_SAMPLES:.3g} (the "
                                 f"samples are kept in memory), got {number_text(n)}")
        # the runtime stop is Mach > 0.1 anywhere; the centre-line velocity u1 alone must stay below it
        if abs(self.u1) >= MACH_MAX * CS:
            raise ParameterError("u1", f"must be below Mach {MACH_MAX} in magnitude, |u1| < {MACH_MAX * CS:.4g} "
                                       f"(lattice units), got {self.u1!r}")
        if self.r0 * 2 >= self.ny:
            raise ParameterError("r0", f"must be below ny/2 = {self.ny / 2} (the cell must fit the channel)")
        # every node of the reference RBC lies within r0 of its centre, whatever its orientation
        if abs(self.y0) + self.r0 >= 0.5 * self.ny:
            raise ParameterError("y0", f"must satisfy |y0| < ny/2 - r0 = {0.5 * self.ny - self.r0:.4g} (the cell "
                                       f"must start inside the channel), got {self.y0!r}")
        for key, size in (("x0", self.Sx), ("z0", self.Sz)):
            if not abs(getattr(self, key)) <= 0.5 * size:
                raise ParameterError(key, f"must be within half the box, |{key}| <= {0.5 * size:.4g}, got "
                                          f"{getattr(self, key)!r}")
        if self.domain == DUCT_DOMAINS[1]:
            self._check_duct()
        elif self.aspect is not None:
            raise ParameterError("aspect", "is the duct's width/height: set domain=duct, or remove aspect (a slit is "
                                           "periodic in z)")
        self.engine_config.check_run(self)  # the engine's own rules against the run (a duct's backend, ...)
        wf = self.make_waveform()
        if wf.peak() >= MACH_MAX * CS:
            if self.levels is None:  # u1 alone passed above: the backward velocity u1/A is the fast one
                raise ParameterError("A", f"must keep the backward velocity |u1|/A below Mach {MACH_MAX}, i.e. "
                                          f"A > {abs(self.u1) / (MACH_MAX * CS):.4g} at u1 = {self.u1:.4g}, got "
                                          f"{self.A:.4g}")
            raise ParameterError("levels", f"the largest section velocity {wf.peak():.4g} must stay below Mach "
                                           f"{MACH_MAX} ({MACH_MAX * CS:.4g} lattice units)")
        for sec in wf.sections():
            name = "A" if self.waveform == "rectangular" else "durations"
            if not sec.t1 <= MAX_STEPS:
                raise ParameterError(name, f"must keep every section end <= 2^53 steps (exact in float64 time) at "
                                           f"T1 = {self.T1}, got "
                                           f"{self.A if self.waveform == 'rectangular' else self.durations}")
            if abs(sec.t1 - round(sec.t1)) > 1e-6:
                what = "A * T1" if self.waveform == "rectangular" else "every section end T1 * sum(durations[:i])"
                raise ParameterError(name, f"{what} must be an integer number of steps, got {sec.t1}")

    def _check_duct(self) -> None:
        """The duct's rules: an aspect, an engine with walls in z, the cell inside the side walls."""
        if self.aspect is None:
            raise ParameterError("aspect", "is needed with domain=duct: the width/height of the duct, in (0, inf) "
                                           "(1: square)")
        if self.domain not in engine_spec(self.engine).domains:
            # the slit engine's steady solve is periodic in z (hydro/slit.py: Fourier in x and z)
            able = " or ".join(f"engine={n}" for n in walled_engines() if self.domain in engine_spec(n).domains)
            raise ParameterError("domain", f"{self.domain} needs {able} (walls in z by bounce-back); "
                                           f"engine={self.engine} is periodic in z (remove domain, or change engine)")
        if self.Sz != round(self.aspect * self.ny):
            raise ParameterError("Sz", f"is the duct's width aspect * ny = {self.aspect * self.ny:.6g} with "
                                       f"domain=duct, got {self.Sz}")
        # every node of the reference RBC lies within r0 of its centre, whatever its orientation
        if not abs(self.z0) + self.r0 < 0.5 * self.Sz:
            raise ParameterError("z0", f"must satisfy |z0| < Sz/2 - r0 = {0.5 * self.Sz - self.r0:.4g} (the cell "
                                       f"must start inside the duct of width {self.Sz}), got {self.z0!r}")

    def start_rotation(self):
        """The (3, 3) rotation of the cell at the start (``roll`` about x, then ``tilt`` about z), or None at
        tilt = roll = 0."""
        if self.tilt == 0 and self.roll == 0:
            return None
        import numpy as np

        a = np.radians(self.tilt)
        R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        if self.roll == 0:
            return R
        b = np.radians(self.roll)
        return R @ np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), -np.sin(b)], [0.0, np.sin(b), np.cos(b)]])

    def start_origin(self) -> tuple[float, float, float]:
        """Where the cell's centre starts (grid units): the box centre shifted by (x0, y0, z0); y (and z in a
        duct) measured from the centre line."""
        z = self.z0 if self.domain == DUCT_DOMAINS[1] else 0.5 * self.Sz + self.z0
        return (0.5 * self.Sx + self.x0, self.y0, z)

    def make_waveform(self):
        """The rectangular pulse (u1, A, T1), or the piecewise waveform (levels, durations relative to u1, T1)."""
        from softprop.flows.waveforms import make_waveform

        if self.waveform == "rectangular":
            return make_waveform("rectangular", self.u1, float(self.T1), A=self.A, levels=self.levels,
                                 durations=self.durations)
        return make_waveform("piecewise", self.u1, float(self.T1), levels=self.levels, durations=self.durations)

    @property
    def period(self) -> float:
        """Steps per period."""
        return self.make_waveform().period

    @property
    def eta(self) -> float:
        """Lattice dynamic viscosity (density 1): the lattice's kinematic viscosity."""
        return lattice_viscosity(self.tau)

    @property
    def t_R(self) -> float:
        from softprop.analysis.observables import membrane_relaxation_time

        return membrane_relaxation_time(self.eta, self.r0, self.kS)


#: the Stokesian membrane models a walled engine also runs (``rbc`` is the walled config itself)
WALLED_MODELS = ("capsule",)


class WalledSection(Validated):
    """The lattice a walled engine runs a Stokesian membrane model on (its groups are the model's)."""

    r0: float = P(3.0, "dx", "walled engines: resolution, the capsule's radius in lattice spacings", lo=1,
                  lo_open=False)
    tau: float = P(2.0, "dt", "walled engines: lattice relaxation time; the lattice viscosity (tau - 1/2)/3 sets "
                   "the time step at fixed groups", lo=0.5)
    Re: float = P(0.5, "1", "walled engines: channel Reynolds number |u1| 2w / nu of the lattice run (the "
                  "Stokesian model's is 0)", lo=0, hi=5, hi_open=False)
    box: float = P(3.0, "d0", "walled engines: periodic box length along x and along z, in units of d0", lo=1,
                   lo_open=False, hi=100, hi_open=False)


#: defaults of the walled capsule's lattice: TRT, whose wall sits at +-w for every tau
CAPSULE_WALLED_DEFAULTS = {"collision": "trt"}


def walled_passed_keys() -> tuple[str, ...]:
    """Keys of the walled config that a walled capsule run takes as given: kernel, precision, tilt and every walled
    engine's own keys (the registry's, read now: an engine registered at run time passes its keys too) but Re."""
    return ("kernel", "precision", "tilt", *dict.fromkeys(k for keys in engine_keys().values() for k in keys
                                                          if k != "Re"))


def walled_keys() -> dict[str, Any]:
    """The keys a walled run of a Stokesian model (:data:`WALLED_MODELS`) takes besides the model's:
    ``{key: field info}`` (softprop.config.walled_models maps the model onto the walled config)."""
    fields = dict(WalledSection.model_fields)
    every = walled_fields()
    fields.update({k: every[k] for k in walled_passed_keys()})
    return fields


#: named presets of the lattice RBC run (``preset = ...``)
RBC_LBM_PRESETS = {
    "paper": {},
    "quick": dict(Sx=48, ny=24, Sz=48, r0=4.5, subdivisions=2, T1=11600, snapshot_every=40),
    "chi05": dict(ny=36),
}
#: presets defined by their physics: every group of the named lattice preset, at another resolution and tau (the
#: lattice values follow from the groups, softprop.config.lattice); ``half`` is the paper's point at half the resolution
#: (r0 = 4.5: 64 x 24 x 64, chi 0.375 after rounding ny), TRT at tau = 2 (3x fewer steps than tau = 1)
RBC_LBM_GROUP_PRESETS = {
    "half": dict(groups="paper", r0=4.5, tau=2.0, collision="trt", subdivisions=3, snapshot_every=40),
}


def resolve_rbc_lbm(values: dict) -> RbcLbmConfig:
    """The validated walled RBC config of flat ``values`` (``preset`` plus overrides; ``engine`` picks the
    hydrodynamics, and a key of the other engine given by the user is refused naming the engine it belongs to)."""
    values = dict(values)
    from softprop.config.physical import refuse_quantities
    from softprop.units import WALLED_SCALE_DIMENSIONS, has_unit, lab_units

    for k in WALLED_SCALE_KEYS:  # the SI scale: a quantity, or a number in um, mPa s, uN/m
        if has_unit(values.get(k)):
            values[k] = lab_units().to_sim(values[k], WALLED_SCALE_DIMENSIONS[k], k)
    refuse_quantities(values, walled_fields())
    # a duct's width is aspect * ny: Sz or box_z given too must be that width (a run's own parameters), else refused
    duct = str(values.get("domain", "")).strip().lower() == DUCT_DOMAINS[1]
    widths = {k: values.pop(k) for k in ("Sz", "box_z") if k in values} if duct else {}
    if coerce("particle", values.get("particle", WALLED_PARTICLES[0]), str) != WALLED_PARTICLES[0]:
        raise ParameterError("particle", "is rbc for model rbc (the walled capsule: softprop run capsule --set "
                                         "engine=lbm or engine=slit)")
    engine = coerce("engine", values.get("engine", DEFAULT_ENGINE), str)
    if engine not in walled_engines():
        from softprop.engines import DEFAULT_UNBOUNDED, model_aliases

        unbounded = model_aliases().get("rbc", {}).get(DEFAULT_UNBOUNDED, "rbc_stokes")
        raise ParameterError("engine", f"must be one of {', '.join(walled_engines())} (or {DEFAULT_UNBOUNDED}: the "
                                       f"RBC in unbounded Stokesian flow, model {unbounded}), got "
                                       f"{short_value(engine)}")
    fields = walled_fields()
    foreign = {k: owner for k, owner in foreign_keys(engine).items() if k in values}
    if foreign:
        # a key that changes nothing is accepted: its default (a complete template from `softprop config rbc`), or
        # the value its engine's run of the same keys has (the preset's: half sets collision = trt)
        rest = {k: v for k, v in values.items() if k not in foreign}
        sections: dict[str, Any] = {}  # the preset's section per owning engine, resolved once
        for k, owner in foreign.items():
            if owner not in sections:
                try:
                    sections[owner] = _resolve_rbc({"preset": values.get("preset", "paper"),
                                                    "engine": owner}).engine_config
                except ParameterError:
                    sections[owner] = None  # the preset refused (an unknown one is named by the run's own resolve)
            preset = getattr(sections[owner], k, None)
            same = k in fields and coerce(k, values[k], fields[k].annotation) in (fields[k].default, preset)
            if not same:
                raise ParameterError(k, f"belongs to engine={owner}; this run has engine={engine} (remove {k}, or "
                                        f"set engine={owner})")
        values = rest
    cfg = _resolve_rbc(values)
    for k, v in widths.items():
        have = cfg.Sz if k == "Sz" else cfg.Sz / (2.0 * cfg.r0)
        if coerce(k, v, float) != have:
            raise ParameterError(k, f"is the duct's width with domain=duct (Sz = aspect * ny = {cfg.Sz}, box_z = "
                                    f"{cfg.Sz / (2.0 * cfg.r0):.6g}): set aspect, or remove {k}")
    return cfg


def _resolve_rbc(values: dict) -> RbcLbmConfig:
    values = dict(values)
    preset = values.pop("preset", "paper")
    names = (*RBC_LBM_PRESETS, *RBC_LBM_GROUP_PRESETS)
    if not isinstance(preset, str) or preset not in names:
        raise ParameterError("preset", f"must be one of {', '.join(names)}, got {preset!r}")
    if preset in RBC_LBM_GROUP_PRESETS:
        from softprop.config.lattice import GROUP_SETS, groups_of

        for g, key in GROUP_SETS.items():
            if key in values:
                raise ParameterError(key, f"preset {preset!r} is defined by its groups: set {g} instead")
        spec = dict(RBC_LBM_GROUP_PRESETS[preset])
        source = spec.pop("groups")
        engine = values.get("engine", DEFAULT_ENGINE)
        if isinstance(engine, str) and engine in walled_engines():
            # the presets are the lattice's: a key of theirs (half's collision) that this run's engine does not read
            # is not this run's; a user's such key is refused (resolve_rbc_lbm has kept those that change nothing)
            spec = {k: v for k, v in spec.items() if k not in foreign_keys(engine)}
        groups = {g: v for g, v in groups_of(_resolve_rbc({"preset": source})).items() if g not in values}
        return _resolve_rbc({"preset": source, **spec, **groups, **values})
    types = {name: info.annotation for name, info in walled_fields().items()}
    engine = values.get("engine", DEFAULT_ENGINE)
    # as the group presets': the lattice preset's keys that this run's engine does not read are not this run's
    foreign = foreign_keys(engine) if isinstance(engine, str) and engine in walled_engines() else {}

    def typed(d: dict, drop=()) -> dict:
        kw = {}
        for k, v in d.items():
            if k not in types:
                raise ParameterError(k or "''", "unknown parameter for model 'rbc'; valid keys: preset, "
                                     + ", ".join(sorted(types)) + "; groups: " + ", ".join(GROUPS))
            if k not in drop:
                kw[k] = coerce(k, v, types[k])
        return kw

    given = {k: coerce(k, values.pop(k), float) for k in GROUPS if k in values}
    explicit = typed(values)
    if not given:
        return RbcLbmConfig(**{**typed(RBC_LBM_PRESETS[preset], foreign), **explicit})
    # groups given: the other groups are those of the preset with the explicit lattice values applied (at the
    # preset's tau), and the lattice values follow from the groups at this run's tau (softprop.config.lattice): tau is
    # the knob that rescales a run at fixed physics
    base = RbcLbmConfig(**{**typed(RBC_LBM_PRESETS[preset], foreign), **{k: v for k, v in explicit.items() if k != "tau"}})
    derived = apply_groups(base, given, explicit)
    try:
        return RbcLbmConfig(**{**base.as_dict(), **explicit, **derived})
    except ParameterError as e:
        # a lattice value the groups derived (ny from chi, u1 from Re) is not what the user must change: name the
        # group or value they set that is farthest from its scale (chi = 1e308 makes ny = 4, "r0 must be below 2")
        from softprop.errors import extreme_key

        user = extreme_key({**given, **explicit})
        if e.name not in {**given, **explicit} and user:
            raise ParameterError(user, f"{({**given, **explicit})[user]} gives a lattice that is refused ({e})") \
                from None
        raise
