r"""Lattice units from the physics: the dimensionless groups of a walled RBC run <-> its lattice values.

A point of the walled channel is fixed by its dimensionless groups and a resolution:

==================  =========================================  =====================================
group               definition (lattice units, rho = 1)        sets
==================  =========================================  =====================================
``chi``             d0 / 2w = 2 r0 / ny                        ``ny`` (rounded to whole nodes)
``Re``              u1 2w / nu (centre-line speed, height)     ``u1``
``C1``              2 u1 r0 t_R / w^2, t_R = eta r0 / kS        ``kS``
``T1_over_tR``      T1 / t_R                                   ``T1`` (whole steps, A T1 whole)
``kalpha_over_kS``  kalpha / kS                                ``kalpha``
``kB_over_kS_r0sq`` kB / (kS r0^2)                             ``kB``
``kV_over_kS``      kV / kS                                    ``kV``
``box_x, box_z``    Sx / d0, Sz / d0                           ``Sx``, ``Sz``
==================  =========================================  =====================================

plus ``A`` (shared by both descriptions), the resolution ``r0`` (dx) and ``tau`` (nu = (tau - 1/2)/3). At fixed
groups and resolution, the steps of a period scale as 1/nu (t_R = C1 w^2 / (2 u1 r0) with u1 = Re nu / 2w), and
the Mach number u1 / c_s as nu: a larger tau is cheaper until Mach or the wall error bites (``collision=trt``
keeps the wall at +-w for every tau). :func:`groups_of` reads the groups of a lattice config exactly;
:func:`lattice_values` inverts them (rounding ny, T1, Sx, Sz to whole numbers, so the achieved groups differ
from the asked ones by the rounding; :func:`plan` reports both).
"""
from __future__ import annotations

import math
import sys
from fractions import Fraction

from softprop.analysis.observables import capillary_number, confinement
from softprop.errors import ParameterError
# the lattice speed of sound (D3Q19) and the largest Mach number a run accepts: the fluid kernel's own
from softprop.lbm.channel import CS, MACH_MAX, lattice_viscosity  # noqa: F401 (re-exported: config)

#: the groups, and the lattice key each one determines
GROUP_SETS = {"chi": "ny", "Re": "u1", "C1": "kS", "T1_over_tR": "T1", "kalpha_over_kS": "kalpha",
              "kB_over_kS_r0sq": "kB", "kV_over_kS": "kV", "box_x": "Sx", "box_z": "Sz"}
GROUPS = tuple(GROUP_SETS)


#: the most steps a section may end at: whole steps are exact in the loop's float64 time up to 2^53
MAX_STEPS = 2**53

#: the most nodes along one lattice axis (the generated kernels index with 32-bit integers)
MAX_AXIS = 2**31 - 1


def groups_of(cfg) -> dict[str, float]:
    """The dimensionless groups of a lattice config (a :class:`~softprop.config.RbcLbmConfig`; exact)."""
    nu = lattice_viscosity(cfg.tau)
    w = 0.5 * cfg.ny
    t_R = cfg.t_R
    d0 = 2.0 * cfg.r0
    return {"chi": confinement(cfg.r0, w), "Re": abs(cfg.u1) * cfg.ny / nu,
            "C1": capillary_number(cfg.u1, cfg.r0, t_R, w), "T1_over_tR": cfg.T1 / t_R,
            "kalpha_over_kS": cfg.kalpha / cfg.kS, "kB_over_kS_r0sq": cfg.kB / (cfg.kS * cfg.r0**2), "kV_over_kS": cfg.kV / cfg.kS,
            "box_x": cfg.Sx / d0, "box_z": cfg.Sz / d0}


#: the largest relative change of T1 from rounding it to whole steps that a run from the groups accepts
WHOLE_T1_RTOL = 0.05


def _whole_T1(T1: float, A: float) -> int:
    """The whole number of steps nearest T1 for which A T1 is whole too."""
    q = Fraction(A).limit_denominator(10_000).denominator
    return max(q, int(round(T1 / q)) * q)


def lattice_values(groups: dict[str, float], A: float, r0: float, tau: float, sign: float = 1.0) -> dict:
    """The lattice values (Sx, ny, Sz, u1, kS, kalpha, kB, kV, T1) of ``groups`` at resolution r0 and tau.

    Parameters
    ----------
    groups : dict
        Every key of :data:`GROUPS`.
    A : float
        Asymmetry T2/T1.
    r0 : float
        Resolution: the RBC's large radius in lattice spacings.
    tau : float
        Relaxation time (> 1/2).
    sign : float
        Direction of the forward flow (+1 or -1).
    """
    missing = [g for g in GROUPS if g not in groups]
    if missing:
        raise ParameterError(missing[0], "is needed to derive the lattice values (groups: " + ", ".join(GROUPS) + ")")
    for g in GROUPS:
        v = groups[g]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(g, f"must be a finite number in (0, inf), got {v!r}")
    if not tau > 0.5:
        raise ParameterError("tau", f"must be in (0.5, inf), got {tau!r}")
    nu = lattice_viscosity(tau)
    d0 = 2.0 * r0

    def axis(group: str, n: float) -> int:
        # a lattice axis is indexed with 32-bit integers by the generated kernels
        if not n < MAX_AXIS:
            raise ParameterError(group, f"gives {n:.3g} nodes along an axis at r0 = {r0:g}, more than {MAX_AXIS}; "
                                        f"valid: {group} {'>' if group == 'chi' else '<'} "
                                        f"{confinement(r0, 0.5 * MAX_AXIS) if group == 'chi' else (MAX_AXIS / d0):.3g}")
        return int(round(n))

    def positive(group: str, name: str, v: float) -> float:
        # two finite groups can still give a lattice value beyond a float (or one that underflows to 0)
        if not (math.isfinite(v) and v >= sys.float_info.min):
            raise ParameterError(group, f"gives {name} = {v:.3g} in lattice units with the other groups "
                                        f"({', '.join(f'{g} = {groups[g]:.4g}' for g in GROUPS)}); choose {group} "
                                        "so that it is a finite positive float")
        return v

    ny = max(4, axis("chi", d0 / groups["chi"]))
    w = 0.5 * ny
    u1 = positive("Re", "u1", groups["Re"] * nu / ny)
    t_R = positive("C1", "t_R", groups["C1"] * w**2 / (2.0 * u1 * r0))
    kS = positive("C1", "kS", nu * r0 / t_R)  # eta = rho nu with rho = 1
    moduli = {k: positive(g, k, groups[g] * kS * (r0**2 if k == "kB" else 1.0))
              for k, g in (("kalpha", "kalpha_over_kS"), ("kB", "kB_over_kS_r0sq"), ("kV", "kV_over_kS"))}
    T1 = groups["T1_over_tR"] * t_R
    if not T1 <= MAX_STEPS:
        raise ParameterError("T1_over_tR", f"gives T1 = {T1:.3g} steps (t_R = {t_R:.4g}), above 2^53; valid: "
                                           f"T1_over_tR <= {MAX_STEPS / t_R:.4g}")
    whole = _whole_T1(T1, A)
    if abs(whole - T1) > WHOLE_T1_RTOL * T1:
        # the lattice runs whole steps (and A T1 whole too): a T1 of a few steps, or below one, was silently
        # clamped (T1_over_tR = 1e-300 ran T1 = 1 step)
        q = Fraction(A).limit_denominator(10_000).denominator
        raise ParameterError("T1_over_tR", f"gives T1 = {T1:.4g} lattice steps (t_R = {t_R:.4g} steps), which whole "
                                           f"steps (A T1 whole too) would make {whole}, {100 * abs(whole - T1) / T1:.3g}% "
                                           f"off; valid: T1_over_tR >= {q / (2 * WHOLE_T1_RTOL * t_R):.4g} at "
                                           "this resolution (or a larger r0)")
    return {"Sx": max(8, axis("box_x", groups["box_x"] * d0)), "ny": ny,
            "Sz": max(8, axis("box_z", groups["box_z"] * d0)),
            "tau": float(tau), "r0": float(r0), "u1": math.copysign(u1, sign), "kS": kS, **moduli,
            "T1": whole}


def apply_groups(base, given: dict, explicit: dict) -> dict:
    """The lattice values of ``base`` with the groups in ``given`` changed (the rest of base's groups kept), at
    base's resolution r0 and at ``explicit``'s tau if given; refuses a group together with the lattice value it
    determines."""
    for g in given:
        if GROUP_SETS[g] in explicit:
            raise ParameterError(g, f"and {GROUP_SETS[g]} are both given; {g} determines {GROUP_SETS[g]} "
                                    "(give the group or the lattice value, not both)")
    groups = {**groups_of(base), **given}
    r0 = float(explicit.get("r0", base.r0))
    tau = float(explicit.get("tau", base.tau))
    A = float(explicit.get("A", base.A))
    try:
        return lattice_values(groups, A, r0, tau, sign=1.0 if base.u1 > 0 else -1.0)
    except ParameterError as e:
        # a group the user did not set cannot be what they must change: name the lattice value they set
        # (tau = 0.5 + 1e-16 gives T1 beyond 2^53 steps at the kept T1_over_tR)
        from softprop.errors import extreme_key

        user = extreme_key({**given, **explicit})
        if e.name in GROUPS and e.name not in given and user:
            raise ParameterError(user, f"{({**given, **explicit})[user]} is refused with the groups kept ({e})") \
                from None
        raise


#: coupled lattice updates per second (millions) of one CPU core on the paper's lattice (128x47x128, 642-node cell,
#: aa streaming, double; measured 2026-12-16, docs/performance.md): the size of a run in hours before it starts
#: (``softprop lattice --measure`` measures this machine instead)
CPU_CORE_MLUPS = 42.1


def plan(cfg, mlups: float | None = None) -> dict:
    """What a run of ``cfg`` is: its lattice values, groups, Mach number, node updates, the bytes of its fluid
    fields (:attr:`~softprop.lbm.channel.ChannelConfig.field_bytes`: the memory a device needs at least) and
    (with a measured ``mlups``) the estimated wall time."""
    from softprop.engines import fluid_lattice_engines
    from softprop.lbm.channel import ChannelConfig

    if cfg.engine not in fluid_lattice_engines():
        raise ParameterError("engine", f"must step a fluid lattice ({', '.join(fluid_lattice_engines())}) to be sized "
                                       f"in node updates; engine={cfg.engine} steps none")
    # the lattice takes whole unit steps: a period of a fractional length (T1 * (1 + A)) ends at the next step
    steps = math.ceil(cfg.periods * cfg.period - 1e-9)
    nodes = cfg.Sx * cfg.ny * cfg.Sz
    updates = nodes * steps
    fields = ChannelConfig(Sx=cfg.Sx, ny=cfg.ny, Sz=cfg.Sz, tau=cfg.tau, streaming=cfg.engine_config.streaming,
                           precision=cfg.precision).field_bytes
    return {"lattice": cfg.as_dict(), "groups": groups_of(cfg), "A": cfg.A, "t_R_steps": cfg.t_R,
            "mach": abs(cfg.u1) / CS, "nodes": nodes, "steps": steps, "node_updates": updates,
            "field_bytes": fields,
            "mlups": mlups, "wall_s_estimate": updates / (mlups * 1e6) if mlups else None}
