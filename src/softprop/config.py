"""Validated, frozen configuration: one dataclass per concern.

Every field carries its unit, a one-line description and its valid range in
``metadata``; construction validates and raises :class:`ParameterError` naming
the parameter and its range. :class:`RunConfig` assembles the concerns for one
model and resolves a flat ``{key: value}`` mapping (the CLI's ``--set`` and TOML
files) into them, refusing unknown keys and conflicting drivers.

All values are in simulation units (see :mod:`softprop.units` for SI).
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
import warnings
from dataclasses import dataclass, field, fields
from typing import Any

from softprop.errors import ParameterError


#: the samples of a run are kept in memory: at most this many per period, and MAX_SAMPLES in all
MAX_SAMPLES_PER_PERIOD = 100_000
MAX_SAMPLES = 20_000_000


class SoftpropWarning(UserWarning):
    """A run is valid but outside the regime where the paper's reasoning holds."""


def P(default, unit: str, doc: str, lo=None, hi=None, lo_open=True, hi_open=True, choices=None):
    """A documented, range-checked config field."""
    return field(default=default, metadata=dict(unit=unit, doc=doc, lo=lo, hi=hi, lo_open=lo_open,
                                                hi_open=hi_open, choices=choices))


def _range_text(m) -> str:
    if m["choices"] is not None:
        return "one of " + ", ".join(map(str, m["choices"]() if callable(m["choices"]) else m["choices"]))
    lo = "-inf" if m["lo"] is None else m["lo"]
    hi = "inf" if m["hi"] is None else m["hi"]
    lb = "(" if (m["lo"] is None or m["lo_open"]) else "["
    rb = ")" if (m["hi"] is None or m["hi_open"]) else "]"
    return f"in {lb}{lo}, {hi}{rb}"


def _finite(v) -> bool:
    """A finite float, or an int a float can hold (beyond 1e308 an int is out of every range)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _validate(obj) -> None:
    for f in fields(obj):
        m = f.metadata
        if not m:
            continue
        v = getattr(obj, f.name)
        if v is None:
            continue
        if m["choices"] is not None:
            ch = m["choices"]() if callable(m["choices"]) else m["choices"]
            if v not in ch:
                raise ParameterError(f.name, f"must be {_range_text(m)}, got {_short(v)}")
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise ParameterError(f.name, f"must be a finite number {_range_text(m)}, got {_short(v)}")
        if str(f.type) == "int" and not isinstance(v, int):
            raise ParameterError(f.name, f"must be a whole number {_range_text(m)}, got {_short(v)}")
        lo, hi = m["lo"], m["hi"]
        bad = (lo is not None and (v <= lo if m["lo_open"] else v < lo)) or \
              (hi is not None and (v >= hi if m["hi_open"] else v > hi))
        if bad:
            raise ParameterError(f.name, f"must be {_range_text(m)}, got {_short(v)}")


class Validated:
    """Base of the frozen config dataclasses: fields made with :func:`P` are checked on construction."""

    def __post_init__(self):
        _validate(self)


def _mobilities():
    from softprop.hydro.mobility import MOBILITIES
    return sorted(MOBILITIES)


def _integrators():
    from softprop.hydro.integrators import INTEGRATORS
    return sorted(INTEGRATORS)


@dataclass(frozen=True)
class FluidConfig(Validated):
    eta: float = P(1.0, "viscosity", "dynamic viscosity of the suspending liquid", lo=0)


@dataclass(frozen=True)
class FlowConfig(Validated):
    u1: float = P(40.0, "length/time", "forward centre-line velocity; its sign sets the direction")
    A: float = P(2.0, "1", "oscillation asymmetry T2/T1 = -u1/u2", lo=0)
    T1: float = P(0.6, "time", "duration of the forward section", lo=0)
    w: float = P(3.0, "length", "channel half-width (walls at y = +-w; unbounded flow otherwise)", lo=0)
    waveform: str = P("rectangular", "-", "time dependence of the amplitude",
                      choices=("rectangular", "smoothed", "two_harmonic"))
    tau_s: float = P(0.0, "time", "switch width of the 'smoothed' waveform", lo=0, lo_open=False)
    u2: float | None = P(None, "length/time", "backward velocity; default -u1/A (non-progressing)")
    allow_net_flow: bool = field(default=False, metadata={})

    def __post_init__(self):
        super().__post_init__()
        if self.u1 == 0:
            raise ParameterError("u1", "must be a finite non-zero velocity, got 0")
        if self.u2 is not None and not self.allow_net_flow:
            if not math.isclose(self.u2, -self.u1 / self.A, rel_tol=1e-12):
                raise ParameterError("u2", f"conflicts with u1 and A: a zero-mean flow needs u2 = -u1/A = "
                                     f"{-self.u1 / self.A:.6g}; set allow_net_flow=true for a net flow")

    @property
    def T2(self) -> float:
        return self.A * self.T1

    @property
    def period(self) -> float:
        return self.T1 + self.T2

    @property
    def U2(self) -> float:
        return -self.u1 / self.A if self.u2 is None else self.u2

    def make_waveform(self):
        from softprop.flows.waveforms import RectangularPulse, SmoothedPulse, TwoHarmonic

        if self.waveform == "rectangular":
            return RectangularPulse(self.u1, self.A, self.T1, self.u2, self.allow_net_flow)
        if self.waveform == "smoothed":
            if self.tau_s <= 0:
                raise ParameterError("tau_s", f"must be in (0, T1/2 = {0.5 * self.T1}) for waveform=smoothed")
            return SmoothedPulse(self.u1, self.A, self.T1, self.tau_s)
        # two_harmonic with the same period and peak scale as the rectangular pulse
        return TwoHarmonic(self.u1, self.period)

    def make_profile(self):
        from softprop.flows.profiles import PlanePoiseuille

        return PlanePoiseuille(self.w)


@dataclass(frozen=True)
class MinimalConfig(Validated):
    a: float = P(0.1, "length", "bead radius", lo=0)
    b: float = P(2.0, "length", "rest length of the short springs (d0 = 2b)", lo=0)
    k: float = P(60.0, "force/length", "spring constant", lo=0)

    def __post_init__(self):
        super().__post_init__()
        if not 2 * self.a < self.b:
            raise ParameterError("a", f"must be below b/2 = {self.b / 2:.4g} (beads of radius a would overlap at "
                                      f"the rest length b), got {self.a!r}")

    def make_particle(self):
        from softprop.particles.minimal import minimal_model

        return minimal_model(self.a, self.b, self.k)


@dataclass(frozen=True)
class RingConfig(Validated):
    a: float = P(0.1, "length", "bead radius", lo=0)
    r0: float = P(3.0, "length", "radius of the initial circle (d0 = 2 r0)", lo=0)
    k: float = P(10.0, "force/length", "bond spring constant", lo=0)
    kappa: float = P(50.0, "energy", "bending rigidity", lo=0)
    N: int = P(10, "1", "number of beads", lo=3, lo_open=False, hi=10_000, hi_open=False)

    def __post_init__(self):
        super().__post_init__()
        spacing = 2 * self.r0 * math.sin(math.pi / self.N)
        if not 2 * self.a < spacing:
            raise ParameterError("a", f"must be below half the bead spacing 2 r0 sin(pi/N) = {spacing:.4g} (beads "
                                      f"of radius a would overlap), got {self.a!r}")

    def make_particle(self):
        from softprop.particles.ring import ring_polymer

        return ring_polymer(self.a, self.r0, self.k, self.kappa, int(self.N))


@dataclass(frozen=True)
class NumericsConfig(Validated):
    dt: float = P(2e-5, "time", "time step (fixed-step schemes; first trial step for adaptive ones)", lo=0)
    integrator: str = P("euler", "-", "time-integration scheme", choices=_integrators)
    mobility: str = P("oseen", "-", "hydrodynamic mobility tensor", choices=_mobilities)
    rtol: float = P(1e-7, "1", "adaptive schemes: local error tolerance relative to d0", lo=0)
    fast_forward: float = P(0.0, "1", "phase fast-forward: error budget of a skipped section in units of d0 "
                            "(0 = off)", lo=0, lo_open=False, hi=1)
    periods: int = P(10, "1", "number of flow periods", lo=1, lo_open=False)
    max_steps: int = P(100_000_000, "1", "hard cap on accepted steps", lo=1, lo_open=False)

    def __post_init__(self):
        super().__post_init__()
        for name in ("periods", "max_steps"):
            if int(getattr(self, name)) != getattr(self, name):
                raise ParameterError(name, f"must be an integer in [1, inf), got {getattr(self, name)!r}")


@dataclass(frozen=True)
class OutputConfig(Validated):
    samples_per_period: int = P(400, "1", "centre samples recorded per period", lo=2, lo_open=False,
                                hi=MAX_SAMPLES_PER_PERIOD, hi_open=False)
    snapshot_every: int = P(10, "1", "bead positions stored every this many samples", lo=1, lo_open=False)


@dataclass(frozen=True)
class CapsuleConfig(Validated):
    a: float = P(0.2, "length", "bead radius", lo=0)
    b: float = P(1.0, "length", "mean initial edge length of the icosphere (b = 1: r0 = 6.634)", lo=0)
    kS: float = P(0.2, "energy/area", "Neo-Hookean shear modulus kappa_S", lo=0)
    kB: float = P(0.1, "energy", "bending rigidity kappa_B of the dihedral bending energy", lo=0, lo_open=False)
    kV: float = P(3.0, "energy/volume", "volume modulus kappa_V", lo=0, lo_open=False)
    subdivisions: int = P(3, "1", "icosphere subdivisions (3: 642 nodes)", lo=0, lo_open=False, hi=5,
                          hi_open=False)

    def __post_init__(self):
        super().__post_init__()
        if not self.a < self.b:
            raise ParameterError("a", f"must be below the mean edge length b = {self.b!r} (the bead radius would "
                                      f"exceed the spring length), got {self.a!r}")

    def make_particle(self):
        from softprop.particles.capsule import capsule

        return capsule(self.a, self.b, self.kS, self.kB, self.kV, int(self.subdivisions))


@dataclass(frozen=True)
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

    def make_particle(self):
        from softprop.particles.capsule import edge_for_radius
        from softprop.particles.rbc import red_blood_cell

        a = self.a or 0.2 * edge_for_radius(self.r0, int(self.subdivisions))
        return red_blood_cell(self.r0, a, self.kS, self.kalpha, self.kB, self.kV, int(self.subdivisions))


PARTICLE_CONFIGS = {"minimal": MinimalConfig, "ring": RingConfig, "capsule": CapsuleConfig,
                    "rbc_stokes": RbcStokesConfig}

#: paper defaults (parameter list `all_parameters` of the seed paper); the MM's
#: "d = 3" is read as the half-width w = 3 (docs/decisions.md)
MODEL_DEFAULTS: dict[str, dict[str, Any]] = {
    "minimal": dict(eta=1.0, u1=40.0, A=2.0, T1=0.6, w=3.0, a=0.1, b=2.0, k=60.0, dt=2e-5, periods=10,
                    mobility="oseen", integrator="euler"),
    "ring": dict(eta=1.0, u1=30.0, A=2.0, T1=10.0, w=6.0, a=0.1, r0=3.0, k=10.0, kappa=50.0, N=10,
                 dt=2e-4, periods=5, mobility="oseen", integrator="euler"),
    "capsule": dict(eta=1.0, u1=1.5, A=2.0, T1=1250.0, w=20.0, a=0.2, b=1.0, kS=0.2, kB=0.1, kV=3.0,
                    subdivisions=3, dt=0.05, periods=10, mobility="rpy", integrator="euler"),
    # the lattice RBC run's parameters (eta = 1/6 at tau = 1, 2w = 47) in the unbounded Stokesian flow
    "rbc_stokes": dict(eta=1.0 / 6.0, u1=1.6e-3, A=4.0, T1=2e5, w=23.5, dt=1.0, periods=3, mobility="rpy",
                       integrator="dopri5", rtol=1e-6),
}

_CONCERNS = {"fluid": FluidConfig, "flow": FlowConfig, "numerics": NumericsConfig, "output": OutputConfig}


def coerce(name: str, value: Any, typ) -> Any:
    """Convert a CLI/TOML value to the field's type (``int``, ``float``, ``bool``, ``str``, optional ``| None``),
    with a one-line error naming the parameter.

    Strict: a bool is only true/false (also as text: true/false, yes/no, on/off, 1/0), an int only a whole finite
    number (``3``, ``3.0``, ``"3e2"``), a float a finite number - an int given for a float field becomes a float,
    so that ``u1 = 40`` and ``u1 = 40.0`` are the same configuration (and hash alike).
    """
    t = str(typ).replace(" ", "")
    optional = t.endswith("|None") or t.startswith("None|")
    base = t.replace("|None", "").replace("None|", "")
    if value is None and optional:
        return None
    if base == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("1", "true", "yes", "on"):
            return True
        if isinstance(value, str) and value.strip().lower() in ("0", "false", "no", "off"):
            return False
        raise ParameterError(name, f"must be true or false, got {_short(value)}")
    if base == "str":
        if isinstance(value, str):
            return value.strip()
        raise ParameterError(name, f"must be a name, got {_short(value)}")
    if base not in ("int", "float"):
        return value
    kind = "a whole number" if base == "int" else "a finite number"
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(name, f"must be {kind}, got {_short(value)}")
    v = value
    if isinstance(value, str):
        text = value.strip()
        try:
            v = int(text) if base == "int" and text.lstrip("+-").isdigit() and len(text) < 30 else float(text)
        except ValueError:
            raise ParameterError(name, f"must be {kind}, got {_short(value)}") from None
    if base == "int":
        if isinstance(v, float):
            if not math.isfinite(v) or v != int(v):
                raise ParameterError(name, f"must be a whole number, got {_short(value)}")
            v = int(v)
        return v
    try:
        v = float(v)
    except OverflowError:
        raise ParameterError(name, f"must be a finite number, got {_short(value)}") from None
    if not math.isfinite(v):
        raise ParameterError(name, f"must be a finite number, got {_short(value)}")
    return v


@dataclass(frozen=True)
class RunConfig:
    """A complete, resolved run description for one model."""

    model: str
    fluid: FluidConfig
    flow: FlowConfig
    particle: Any
    numerics: NumericsConfig
    output: OutputConfig

    @classmethod
    def valid_keys(cls, model: str) -> list[str]:
        keys = []
        for c in (*_CONCERNS.values(), PARTICLE_CONFIGS[model]):
            keys += [f.name for f in fields(c)]
        return keys

    @classmethod
    def from_flat(cls, model: str, values: dict[str, Any] | None = None) -> "RunConfig":
        if model not in PARTICLE_CONFIGS:
            raise ParameterError("MODEL", f"must be one of {', '.join(PARTICLE_CONFIGS)}, got {model!r}")
        merged = dict(MODEL_DEFAULTS[model])
        for k, v in (values or {}).items():
            if k == "model":
                if v != model:
                    raise ParameterError("model", f"is {model!r} for this run, got {v!r}")
                continue
            merged[k] = v
        concerns = dict(_CONCERNS, particle=PARTICLE_CONFIGS[model])
        owner = {}
        for cname, c in concerns.items():
            for f in fields(c):
                owner[f.name] = (cname, f.type)
        kwargs: dict[str, dict] = {c: {} for c in concerns}
        for k, v in merged.items():
            if k not in owner:
                raise ParameterError(k or "''", f"unknown parameter for model {model!r}; valid keys: "
                                     + ", ".join(sorted(owner)))
            cname, typ = owner[k]
            kwargs[cname][k] = coerce(k, v, typ)
        built = {c: concerns[c](**kw) for c, kw in kwargs.items()}
        n = built["numerics"].periods * built["output"].samples_per_period
        if n > MAX_SAMPLES:
            raise ParameterError("samples_per_period", f"times periods must be at most {MAX_SAMPLES:.3g} (the "
                                 f"samples are kept in memory), got {n:.3g}")
        return cls(model=model, **built)

    def flat(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": self.model}
        for part in (self.fluid, self.flow, self.particle, self.numerics, self.output):
            out.update(dataclasses.asdict(part))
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


def read_toml(path) -> dict[str, Any]:
    """Read a TOML file as nested dicts (one-line errors for a missing, unreadable or malformed file)."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError("--config", f"file not found: {path}") from None
    except IsADirectoryError:
        raise ParameterError("--config", f"must be a TOML file, got the directory {path}") from None
    except OSError as e:
        raise ParameterError("--config", f"cannot read {path} ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ParameterError("--config", f"{path} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as e:
        raise ParameterError("--config", f"not valid TOML ({e})") from None


def table_keys(model: str) -> dict[str, set[str]]:
    """The tables a run config file of ``model`` may hold, and the keys each may hold."""
    if model == "rbc":
        from softprop.lbm.run import RbcLbmConfig

        return {"rbc": {f.name for f in fields(RbcLbmConfig)} | {"preset"}}
    tables = {name: {f.name for f in fields(c)} for name, c in _CONCERNS.items()}
    tables["particle"] = {f.name for f in fields(PARTICLE_CONFIGS[model])}
    return tables


def load_toml(path, model: str | None = None) -> dict[str, Any]:
    """Read a run config file into a flat {key: value} dict.

    Top-level keys and the tables ``[fluid] [flow] [particle] [numerics] [output]`` (``[rbc]`` for the lattice
    model) are read; with ``model`` given, a table of another name, a key in the wrong table, a key given twice
    or a ``model = ...`` naming another model is refused (one line naming the key).
    """
    data = read_toml(path)
    file_model = data.get("model")
    if model is not None and file_model is not None and file_model != model:
        raise ParameterError("model", f"the config file is for model {file_model!r}, the command runs {model!r}")
    tables = table_keys(model) if model is not None and model in (*PARTICLE_CONFIGS, "rbc") else None
    flat: dict[str, Any] = {}

    def put(k, v, where):
        if k in flat:
            raise ParameterError(k, f"is given twice in {path} (last in {where})")
        flat[k] = v

    for k, v in data.items():
        if k == "model":
            if model is None:
                flat["model"] = v
            continue
        if isinstance(v, dict):
            if tables is not None and k not in tables:
                raise ParameterError(k, f"is not a table of a {model} config; valid tables: " + ", ".join(tables))
            for kk, vv in v.items():
                if isinstance(vv, dict):
                    raise ParameterError(f"{k}.{kk}", "nested tables are not part of a run config")
                if tables is not None and kk not in tables[k]:
                    owner = [t for t, keys in tables.items() if kk in keys]
                    hint = f" (it belongs in [{owner[0]}])" if owner else ""
                    raise ParameterError(kk, f"is not a key of [{k}]{hint}")
                put(kk, vv, f"[{k}]")
        else:
            put(k, v, "the top level")
    return flat


def parse_set(items: list[str]) -> dict[str, str]:
    """Parse ``KEY=VALUE`` strings."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ParameterError("--set", f"expects KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out
