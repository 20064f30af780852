"""A membrane model of the Stokesian configs on a walled engine: ``softprop run capsule --set engine=lbm|slit``.

The model (particle, moduli, fluid, flow, waveform: the keys of ``softprop run capsule``, simulation units) is
the same whatever the engine; a walled engine runs it at its dimensionless groups on a lattice:

* chi = d0 / 2w, C1 = 2 |u1| r0 t_R / w^2 with t_R = eta r0 / kS, T1/t_R, kB / (kS r0^2) and kV r0 / kS (the
  volume penalty E_V = (kV / V0)(V - V0)^2 against the strain energy ~ kS r0^2: kV carries energy / volume)
  are the model's, exactly;
* the lattice is chosen by the keys of :class:`WalledSection` — the resolution ``r0`` (the capsule's radius in
  lattice spacings), the lattice viscosity ``tau``, the channel Reynolds number ``Re`` (the Stokesian model has
  Re = 0; the walled runs are quasi-steady below Re ~ 1, docs/lbm.md) and the periodic box ``box`` (in d0) —
  and the engine's own keys (kernel, collision, streaming, precision; integrator and dt_over_tR of the slit);
* the lattice values follow from the groups (:func:`softprop.config.lattice.lattice_values`, the rounding of T1 to whole
  steps included), and the run is a :class:`~softprop.config.RbcLbmConfig` with ``particle = capsule``.

The defaults (r0 = 3 dx, tau = 2 with TRT, Re = 0.5, box 3 d0) make the capsule's default period a run of about
a minute on one core with engine=lbm (docs/lbm.md, "the walled capsule"). Keys of the Stokesian engine (the
mobility, its time step and scheme, the bead radius) are refused naming it.
"""
from __future__ import annotations

from typing import Any

from softprop.config import (CAPSULE_WALLED_DEFAULTS, WALLED_MODELS, NumericsConfig, RunConfig, WalledSection, coerce,
                             foreign_keys, resolve_rbc_lbm, walled_keys)
from softprop.engines import DEFAULT_UNBOUNDED, engine_keys, walled_engines
from softprop.errors import ParameterError

__all__ = ["STOKES_ONLY_KEYS", "WALLED_WAVEFORMS", "resolve_walled", "walled_config"]

#: keys of the model that only the Stokesian engine reads (its mobility, time stepping and bead radius)
STOKES_ONLY_KEYS = (*(k for k in NumericsConfig.model_fields if k not in ("periods", "fast_forward")), "a")
#: waveforms a walled run has (whole lattice steps per section)
WALLED_WAVEFORMS = ("rectangular", "piecewise")


def resolve_walled(model: str, values: dict) -> RbcLbmConfig:
    """The walled config of ``model`` (one of :data:`WALLED_MODELS`) with flat ``values`` (``engine`` one of the
    walled engines; the model's keys in its own units, the lattice's of :func:`walled_keys`)."""
    if model not in WALLED_MODELS:
        raise ParameterError("engine", f"model {model!r} has no walled engine (walled: rbc, {', '.join(WALLED_MODELS)})")
    values = dict(values)
    engine = coerce("engine", values.pop("engine"), str)
    if engine not in walled_engines():
        raise ParameterError("engine", f"must be one of {', '.join((DEFAULT_UNBOUNDED, *walled_engines()))}, got "
                                       f"{engine!r}")
    defaults = RunConfig.from_flat(model, {}, check_steps=False).flat()
    for k in STOKES_ONLY_KEYS:
        if k in values and k != "integrator":
            given = coerce(k, values[k], type(defaults[k]))
            if given != defaults[k]:  # a complete template from `softprop config` names them all
                raise ParameterError(k, f"belongs to engine={DEFAULT_UNBOUNDED}; this run has engine={engine} "
                                        f"(remove {k}, or set engine={DEFAULT_UNBOUNDED})")
            values.pop(k)
    from softprop.units import has_unit

    # r0 is the lattice resolution (in dx) on a walled engine; a radius with a unit (r0 = 4um) is the capsule's
    lattice_keys = [k for k in walled_keys() if not (k == "r0" and has_unit(values.get("r0")))]
    mine = {k: values.pop(k) for k in list(values) if k in lattice_keys}
    section = WalledSection(**{k: coerce(k, v, WalledSection.model_fields[k].annotation) for k, v in mine.items()
                               if k in WalledSection.model_fields})
    foreign = set(foreign_keys(engine))
    own = {k: v for k, v in CAPSULE_WALLED_DEFAULTS.items() if k not in foreign}
    passed = {**own, **{k: v for k, v in mine.items() if k not in WalledSection.model_fields}}
    if "integrator" in passed and "integrator" in foreign:
        # the Stokesian scheme at its default (a template from `softprop config`) is no choice; another is refused
        if coerce("integrator", passed.pop("integrator"), str) != defaults["integrator"]:
            owners = " or engine=".join([DEFAULT_UNBOUNDED, *(o for o, keys in engine_keys().items()
                                                              if "integrator" in keys)])
            raise ParameterError("integrator", f"belongs to engine={owners}; this run has engine={engine} (remove "
                                               "integrator, or set engine)")
    rc = RunConfig.from_flat(model, values, check_steps=False)
    try:
        return walled_config(rc, section, engine, passed)
    except ParameterError as e:
        # the groups and the lattice values are derived (C1 from u1, kS, w; the lattice u1 from Re): a refusal of
        # one the user did not set names the input they did set that is farthest from the model's scale
        # (tau = 1e308, kS = 1e-300, Re = 5), not a group or lattice value the model has no key for
        from softprop.errors import extreme_key

        given = {**values, **mine}
        user = extreme_key(given)
        if e.name not in given and user:
            raise ParameterError(user, f"{given[user]} is refused on the walled lattice ({e})") from None
        raise


def walled_config(rc: RunConfig, section: WalledSection, engine: str, passed: dict | None = None) -> RbcLbmConfig:
    """The walled config that runs the Stokesian config ``rc`` (a membrane model) at its groups on the lattice of
    ``section`` with ``engine``; ``passed``: walled keys given as they are (kernel, collision, ...)."""
    from softprop.analysis.observables import capillary_number, confinement, membrane_relaxation_time
    from softprop.config.lattice import lattice_values

    flow, p = rc.flow, rc.particle
    if flow.waveform not in WALLED_WAVEFORMS or flow.tau_s > 0:
        raise ParameterError("waveform", f"must be one of {', '.join(WALLED_WAVEFORMS)} with engine={engine} (whole "
                                         f"lattice steps per section), got {flow.waveform}")
    if flow.allow_net_flow or flow.u2 is not None:
        bad = "allow_net_flow" if flow.allow_net_flow else "u2"
        raise ParameterError(bad, f"is not available with engine={engine}: the walled runs are zero-mean (u2 = "
                                  "-u1/A, or piecewise levels)")
    particle = p.make_particle()
    r0 = particle.r0
    eta, u1, w = rc.fluid.eta, flow.u1, flow.w
    if not 2.0 * r0 < 2.0 * w:
        raise ParameterError("w", f"must exceed the capsule's radius r0 = {r0:.4g} (it must fit the channel), "
                                  f"got {w!r}")
    t_R = membrane_relaxation_time(eta, r0, p.kS)
    groups = {"chi": confinement(r0, w), "Re": section.Re, "C1": capillary_number(u1, r0, t_R, w),
              "T1_over_tR": flow.T1 / t_R, "kalpha_over_kS": 1.0,  # the capsule's strain has no area term
              "kB_over_kS_r0sq": max(p.kB, 1e-300) / (p.kS * r0**2),
              "kV_over_kS": max(p.kV, 1e-300) * r0 / p.kS / section.r0, "box_x": section.box, "box_z": section.box}
    A = flow.A if flow.waveform == "rectangular" else 1.0
    values = lattice_values(groups, A, section.r0, section.tau, sign=1.0 if u1 > 0 else -1.0)
    values.pop("kalpha")
    if p.kB == 0:
        values["kB"] = 0.0
    if p.kV == 0:
        values["kV"] = 0.0
    out = rc.output
    # the SI scale of the lattice: the model's radius, viscosity and modulus at its own scale (um, mPa s, uN/m)
    from softprop.units import lab_units

    sc, lab = rc.scale or lab_units(), lab_units()
    values.update(radius=r0 * sc.scale("length") / lab.scale("length"),
                  viscosity=eta * sc.scale("viscosity") / lab.scale("viscosity"),
                  modulus=p.kS * sc.scale("surface_modulus") / lab.scale("surface_modulus"))
    flat = {**values, "subdivisions": p.subdivisions, "waveform": flow.waveform, "periods": rc.numerics.periods,
            "samples_per_period": out.samples_per_period, "snapshot_every": out.snapshot_every,
            "fast_forward": rc.numerics.fast_forward, "engine": engine, **(passed or {})}
    if flow.waveform == "rectangular":
        flat["A"] = flow.A
    else:
        flat["levels"], flat["durations"] = flow.levels, flow.durations
    cfg = resolve_rbc_lbm(flat)
    return cfg.model_copy(update={"particle": "capsule"})
