"""Validation experiments of the membrane mechanics against literature.

* :func:`capsule_shear` — Neo-Hookean capsule in simple shear (Stokesian, RPY): steady Taylor deformation
  against Ca = eta gamma_dot r0 / kappa_S (Ramanujan & Pozrikidis 1998; small-Ca limit 25/4 Ca).
* :func:`capsule_shear_bim` — the same capsule by the boundary-integral method, unbounded or between moving
  slit walls (wall-bounded Couette flow through the bim engine's slit single layer).
* :func:`sphere_in_poiseuille_bim` — a freely suspended rigid sphere in plane Poiseuille flow between the slit
  walls, on or off the mid-plane, by the slit single layer (against Staben, Zinchenko & Davis 2003).
* :func:`rbc_stretch` — optical-tweezers stretching of an RBC in physical units (Mills et al. 2004).
"""
from __future__ import annotations

from importlib import resources

import numpy as np

from softprop.analysis.observables import confinement, velocity_for_capillary
from softprop.analysis.shape import taylor_deformation
from softprop.flows.profiles import SimpleShear
from softprop.flows.waveforms import Steady
from softprop.engines.stokes import StokesianEngine
from softprop.core.loop import run
from softprop.core.state import DriverOptions
from softprop.hydro.mobility import Mobility
from softprop.hydro.stokesian import StokesianSystem
from softprop.models.particles.capsule import capsule


def load_reference(name: str) -> np.ndarray:
    """A literature table shipped as package data, ``softprop/data/NAME`` (header lines with the source start
    with '#')."""
    text = resources.files("softprop.data").joinpath(name).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    names = [c.strip() for c in lines[0].split(",")]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return np.rec.fromarrays(rows.T, names=names)


def capsule_shear(Ca: float, subdivisions: int = 3, kB: float = 0.0, kV: float = 3.0, a: float = 0.2,
                  strain: float = 12.0, relax: float = 8.0, rtol: float = 1e-5, convention: str = "E_s") -> dict:
    """Steady deformation of a Neo-Hookean capsule (r0 = 6.63 for every mesh) in u = gamma_dot y e_x.

    ``Ca`` = eta gamma_dot r0 / modulus. With ``convention = 'E_s'`` (default, the boundary-integral
    literature's: the Neo-Hookean law written with E_s = 3 G_s) the modulus is 3 kappa_S, since the paper's
    law (kappa_S/2)(I1 - 1 + 1/(I2 + 1)) has shear modulus G_s = kappa_S; with 'G_s' it is kappa_S
    (docs/membranes.md). Runs for ``relax`` t_R plus ``strain`` / gamma_dot and reports D at the end and
    10% of the run earlier (their difference shows whether the steady state was reached).
    """
    from softprop.errors import ParameterError

    if convention not in ("E_s", "G_s"):
        raise ParameterError("convention", f"must be 'E_s' or 'G_s', got {convention!r}")
    from softprop.models.particles.capsule import edge_for_radius, paper_radius

    b = edge_for_radius(paper_radius(), subdivisions)  # the same r0 = 6.63 on every mesh
    p = capsule(a=a * b, b=b, kS=0.2, kB=kB, kV=kV, subdivisions=subdivisions)
    eta = 1.0
    t_R = p.relaxation_time(eta)
    modulus = 3.0 * p.stiffness if convention == "E_s" else p.stiffness
    rate = Ca * modulus / (eta * p.r0)
    t_end = relax * t_R + strain / rate
    system = StokesianSystem(p, SimpleShear(), Steady(rate, t_end), Mobility("rpy", eta, p.radius))
    opts = DriverOptions(integrator="dopri5", rtol=rtol, samples_per_period=50, snapshot_every=5)
    st = run(StokesianEngine.from_options(system, opts), system.waveform, 1, opts)
    D, L, B, ang = taylor_deformation(st.x, p.faces)
    D_early = taylor_deformation(st.snap_x[-2], p.faces)[0] if len(st.snap_x) >= 2 else np.nan
    return {"Ca": Ca, "D": D, "D_earlier": D_early, "L_over_d0": L / p.d0, "B_over_d0": B / p.d0,
            "angle_deg": float(np.degrees(ang)), "n_nodes": p.n_beads, "steps": st.steps,
            "gamma_t": rate * t_end, "Ca_Gs": eta * rate * p.r0 / p.stiffness,
            "D_small_Ca_theory": 25.0 / 4.0 * eta * rate * p.r0 / (3.0 * p.stiffness)}


def capsule_shear_bim(Ca: float = 0.2, subdivisions: int = 2, strain: float = 4.0, half_gap: float | None = None,
                      box_over_gap: float = 2.0, margin_r0: float = 1.3, alpha_dx: float = 0.5) -> dict:
    """A Neo-Hookean capsule (r0 = 1, kS = 1, no bending, no volume penalty; Ca = mu gamma r0 / E_s, E_s = 3 kS)
    advected by ``u = gamma y e_x + SL[F]`` with Heun steps of 0.5 b mu / kS (b the mean edge) to ``strain``, from
    the sphere, viscosity ratio 1.

    ``half_gap`` None: the free-space single layer (:class:`softprop.hydro.bim.SingleLayer`). Otherwise the slit
    single layer the bim engine steps (:class:`softprop.hydro.bim_slit.SlitSingleLayer`) between walls at
    y = +-half_gap (units of r0) that move with the shear (plane Couette flow: the background is exact and the
    disturbance vanishes on the walls), in a periodic box ``box_over_gap`` times the gap 2 half_gap along x and z;
    the split and grid by :func:`softprop.hydro.bim_slit.choose_split` with a margin ``half_gap - margin_r0`` and
    ``alpha_dx``.

    Returns D (the Taylor deformation of the shear-plane section), its inclination (deg), the relative volume
    change, the split and grid, the steps and the wall time (s).
    """
    import time

    from softprop.errors import ParameterError
    from softprop.hydro.bim import SingleLayer, heun, shear_rhs
    from softprop.hydro.bim_slit import SlitSingleLayer, choose_split
    from softprop.models.particles.capsule import edge_for_radius
    from softprop.models.particles.mesh import volume

    if not Ca > 0:
        raise ParameterError("Ca", f"must be in (0, inf), got {Ca!r}")
    b = edge_for_radius(1.0, subdivisions)
    p = capsule(a=0.2 * b, b=b, kS=1.0, kB=0.0, kV=0.0, subdivisions=subdivisions)
    rate = Ca * 3 * p.stiffness / p.r0
    steps = int(np.ceil(strain / rate / (0.5 * b)))  # dt = 0.5 b mu / kS: Heun is stable to 1.6, not 3.2
    out = {"Ca": Ca, "nodes": p.n_beads, "strain": strain, "steps": steps, "half_gap": half_gap}
    if half_gap is None:
        op = SingleLayer(p.faces)
    else:
        alpha, dx, ny = choose_split(half_gap, half_gap - margin_r0, alpha_dx=alpha_dx)
        S = int(round(box_over_gap * 2 * half_gap / dx))
        op = SlitSingleLayer(p.faces, half_gap, (S * dx, S * dx), dx, alpha)
        out.update(alpha=alpha, dx=dx, alpha_dx=alpha * dx, grid=[S, ny, S], box=S * dx)
    x0 = p.instance()
    t = time.perf_counter()
    x = heun(shear_rhs(op, p.forces, rate), x0, strain / rate / steps, steps)
    D, _, _, ang = taylor_deformation(x, p.faces)
    out.update(D=float(D), angle_deg=float(np.degrees(ang)), volume_change=float(volume(x, p.faces) /
                                                                                volume(x0, p.faces) - 1.0),
               max_abs_y=float(np.abs(x[1]).max()), wall_s=time.perf_counter() - t)
    return out


def _check_sphere_between_walls(lam: float, box_over_W: float, alpha_dx: float) -> None:
    """The ranges shared by the rigid sphere between the slit walls (one-line errors naming the parameter)."""
    from softprop.errors import ParameterError

    if not 0.05 <= lam <= 0.8:
        raise ParameterError("lam", f"must be in [0.05, 0.8] (a / W; the split needs a gap to the walls), "
                                    f"got {lam!r}")
    if not box_over_W >= 4.0:
        raise ParameterError("box_over_W", f"must be in [4, inf) (the periodic box in half gaps), got {box_over_W!r}")
    if not 0.0 < alpha_dx <= 1.0:
        raise ParameterError("alpha_dx", f"must be in (0, 1] (the grid resolves the split's Gaussian), got {alpha_dx!r}")


def sphere_in_poiseuille_bim(lam: float = 0.6, subdivisions: int = 2, box_over_W: float = 8.0,
                             alpha_dx: float = 0.5, mean_mode: str = "periodic", y0_over_W: float = 0.0,
                             rtol: float = 1e-10) -> dict:
    """The rigid-body velocity of a force- and torque-free sphere of radius a = ``lam`` W centred at y0 between
    walls at y = +-W in the plane Poiseuille flow u = U_c (1 - y^2 / W^2) e_x, by the slit single layer
    (:class:`softprop.hydro.bim_slit.SlitSingleLayer`; the sphere is rigid, so the viscosity ratio plays no part).

    First-kind solves (:func:`softprop.hydro.bim.solve_density`, GMRES): the density of the sphere held fixed in
    the flow (surface velocity -u on the disturbance) and of each rigid motion in fluid at rest; the free motion
    is the combination whose force and torque vanish. On the mid-plane (``y0_over_W`` = 0) the flow's mirror
    symmetry in y leaves only the translation along x (two solves); off it the six rigid motions (seven solves).
    The split and grid by :func:`softprop.hydro.bim_slit.choose_split` (margin W - |y0| - a, ``alpha_dx``); the box
    is periodic along x and z, ``box_over_W`` W on a side (rounded to whole spacings): a periodic array of spheres
    at that spacing, whose interaction falls off with the box (``mean_mode`` 'periodic': a fixed pressure
    gradient; 'isolated': the plane-mean mode of an isolated sphere, see :data:`~softprop.hydro.bim_slit.MEAN_MODES`).

    Parameters
    ----------
    lam : float in [0.05, 0.8]
        a / W, the sphere's radius over the half gap.
    subdivisions : int
        The icosphere's level (2, 3, 4: 162, 642, 2562 nodes).
    box_over_W : float >= 4
        The periodic box's side along x and z, in W.
    alpha_dx : float in (0, 1]
        The grid's resolution of the split's Gaussian (:func:`~softprop.hydro.bim_slit.choose_split`).
    mean_mode : 'periodic' | 'isolated'
        The grid problem's plane-mean mode.
    y0_over_W : float, |y0| <= 0.9 (W - a) / W
        The centre's distance from the mid-plane, in W.
    rtol : float
        GMRES's relative tolerance.

    Returns
    -------
    dict
        ``U_over_Uc`` (the translation along x over U_c), ``translation`` (3,) in U_c, ``rotation`` (3,) in
        U_c / W, the forces on the fluid of the held (``F_fix``) and the translating sphere (``F_t``, per unit
        speed; units mu U_c W), the residual lateral force and torque of the free sphere relative to the drag,
        the mesh, split, grid, GMRES iterations and wall time (s).
    """
    import time

    from softprop.errors import ParameterError
    from softprop.hydro.bim import nodal_areas, solve_density, sphere_mesh
    from softprop.hydro.bim_slit import SlitSingleLayer, choose_split
    from softprop.models.particles.mesh import mean_edge_length

    _check_sphere_between_walls(lam, box_over_W, alpha_dx)
    if not abs(y0_over_W) <= 0.9 * (1.0 - lam):
        raise ParameterError("y0_over_W", f"must be in [-{0.9 * (1 - lam):.3g}, {0.9 * (1 - lam):.3g}] (the sphere at "
                                          f"least 0.1 (W - a) from the wall), got {y0_over_W!r}")
    W = 1.0
    a, y0 = lam * W, y0_over_W * W
    alpha, dx, ny = choose_split(W, W - abs(y0) - a, alpha_dx=alpha_dx)
    S = int(round(box_over_W * W / dx))
    L = S * dx
    v, faces = sphere_mesh(subdivisions, a)
    centre = np.array([[L / 2], [y0], [L / 2]])
    x = np.ascontiguousarray(v + centre)
    r = x - centre
    op = SlitSingleLayer(faces, W, (L, L), dx, alpha, mean_mode=mean_mode)
    A = nodal_areas(x, faces)
    t0 = time.perf_counter()

    def loads(f):  # force and torque (about the centre) on the fluid
        return np.concatenate([(f * A).sum(1), (np.cross(r, f, axis=0) * A).sum(1)])

    u = np.zeros_like(x)
    u[0] = -(1.0 - (x[1] / W) ** 2)
    f_fix, info = solve_density(op, x, u, rtol=rtol)
    infos = [info]
    modes = (0,) if y0 == 0.0 else range(6)
    dens, R = [], np.zeros((6, len(modes)))
    for k, m in enumerate(modes):
        e = np.zeros((3, 1))
        e[m % 3] = 1.0
        u = np.broadcast_to(e, x.shape).copy() if m < 3 else np.cross(e, r, axis=0)
        f_k, info = solve_density(op, x, u, rtol=rtol)
        infos.append(info)
        dens.append(f_k)
        R[:, k] = loads(f_k)
    b = loads(f_fix)
    c = np.linalg.lstsq(R, -b, rcond=None)[0]
    motion = np.zeros(6)
    motion[list(modes)] = c
    f = f_fix + sum(ck * fk for ck, fk in zip(c, dens))
    res = loads(f)
    drag = abs(R[0, 0])
    return {"lam": lam, "y0_over_W": y0_over_W, "U_over_Uc": float(motion[0]),
            "translation": motion[:3].tolist(), "rotation": (motion[3:] * W).tolist(),
            "nodes": x.shape[1], "subdivisions": subdivisions,
            "edge_over_a": float(mean_edge_length(x, faces) / a), "box_over_W": L / W, "grid": [S, ny, S],
            "alpha_W": alpha * W, "alpha_dx": alpha * dx, "mean_mode": mean_mode,
            "F_fix": b[:3].tolist(), "F_t": R[:3, 0].tolist(),
            "lateral_force_over_drag": float(np.hypot(res[1], res[2]) / drag),
            "torque_over_drag_a": float(np.linalg.norm(res[3:]) / (drag * a)),
            "gmres_iterations": [i["iterations"] for i in infos],
            "converged": all(i["converged"] for i in infos), "wall_s": time.perf_counter() - t0}


def translating_sphere_bim(lam: float = 0.375, subdivisions: int = 2, alpha_dx: float = 0.5,
                           box_over_W: float = 6.0, rtol: float = 1e-9) -> dict:
    """The drag of a rigid sphere of radius a = ``lam`` W translating along x on the mid-plane between walls at
    y = +-W in fluid at rest, by the slit single layer (:class:`softprop.hydro.bim_slit.SlitSingleLayer`, the
    isolated sphere's plane-mean mode): the first-kind density of the surface velocity U e_x by GMRES
    (:func:`softprop.hydro.bim.solve_density`) and the correction factor K = 6 pi mu a U / F (1 in free space;
    Faxen's two-wall series ``softprop/data/faxen_two_walls.csv``).

    Parameters
    ----------
    lam : float in [0.05, 0.8]
        a / W.
    subdivisions : int
        The icosphere's level (2, 3, 4: 162, 642, 2562 nodes).
    alpha_dx : float in (0, 1]
        The grid's resolution of the split's Gaussian (:func:`~softprop.hydro.bim_slit.choose_split`, margin
        W - a).
    box_over_W : float >= 4
        The periodic box's side along x and z, in W (with the isolated plane-mean mode the images couple only
        through the non-uniform modes, which the walls screen exponentially).
    rtol : float
        GMRES's relative tolerance.

    Returns
    -------
    dict
        ``K``, the mesh (``nodes``, ``edge_over_a``), the split and grid (``alpha_W``, ``alpha_dx``, ``grid``),
        GMRES's iterations and the wall time (s).
    """
    import time

    from softprop.errors import ParameterError
    from softprop.hydro.bim import nodal_areas, solve_density, sphere_mesh
    from softprop.hydro.bim_slit import SlitSingleLayer, choose_split
    from softprop.models.particles.mesh import mean_edge_length

    _check_sphere_between_walls(lam, box_over_W, alpha_dx)
    W = 1.0
    a = lam * W
    alpha, dx, ny = choose_split(W, W - a, alpha_dx=alpha_dx)
    L = box_over_W * W
    v, faces = sphere_mesh(subdivisions, a)
    x = np.ascontiguousarray(v + np.array([[L / 2], [0.0], [L / 2]]))
    op = SlitSingleLayer(faces, W, (L, L), dx, alpha, mean_mode="isolated")
    u = np.zeros_like(x)
    u[0] = 1.0
    t0 = time.perf_counter()
    f, info = solve_density(op, x, u, rtol=rtol)
    F = float((f * nodal_areas(x, faces)).sum(1)[0])
    return {"lam": lam, "subdivisions": subdivisions, "nodes": x.shape[1],
            "edge_over_a": float(mean_edge_length(x, faces) / a), "alpha_W": alpha * W, "alpha_dx": alpha * dx,
            "grid": [int(round(L / dx)), ny, int(round(L / dx))], "box_over_W": box_over_W,
            "K": 6 * np.pi * a / F, "gmres_iterations": info["iterations"], "converged": bool(info["converged"]),
            "wall_s": time.perf_counter() - t0}


def rbc_stretch(forces_pN=(0.0, 16.0, 47.2, 87.8, 130.5, 192.7), diameter="7.8 um", shear_modulus="5 uN/m",
                bending_modulus="2e-19 J", kS_over_mu: float = 3.0, kalpha_over_kS: float = 100.0,
                fraction: float = 0.05, subdivisions: int = 3, ftol_pN: float = 1e-4) -> dict:
    """Optical-tweezers stretching of an RBC, parameters in SI converted by softprop.units.

    The paper's Skalak form has small-strain shear modulus kS/3, so by default kS = 3 * shear_modulus
    (``kS_over_mu``); ``fraction`` of the nodes at each end (largest and smallest y) share the force.
    Static equilibrium by FIRE, each force starting from the previous solution. Returns the axial (D_A,
    along the pull) and transverse (D_T) diameters in um per force.
    """
    from softprop.hydro.relax import fire
    from softprop.models.particles.rbc import red_blood_cell
    from softprop.units import UnitSystem

    u = UnitSystem.from_strings(length="1 um", time="1 ms", viscosity="1 mPa*s")  # force unit = 1 pN
    d0 = u.to_sim(diameter, "length", "diameter")
    mu = u.to_sim(shear_modulus, "surface_modulus", "shear_modulus")
    kB = u.to_sim(bending_modulus, "energy", "bending_modulus")
    kS = kS_over_mu * mu
    p = red_blood_cell(r0=d0 / 2, a=0.1, kS=kS, kalpha=kalpha_over_kS * kS, kB=kB, kV=1e4 * kS / d0,
                       subdivisions=subdivisions)
    x = p.instance()
    n_end = max(1, int(round(fraction * p.n_beads)))
    order = np.argsort(x[1])
    im, ip = order[:n_end], order[-n_end:]
    ftol = u.to_sim(f"{ftol_pN} pN", "force")
    rows = []
    for F in forces_pN:
        fext = u.to_sim(f"{F} pN", "force", "force") / n_end

        def total(y, fext=fext):
            f = p.forces(np.ascontiguousarray(y))
            f[1, ip] += fext
            f[1, im] -= fext
            return f

        x, iters, fmax = fire(total, x, ftol)
        vol = p.volume_change(x)
        rows.append({"force_pN": F, "D_A_um": u.to_si(float(x[1].max() - x[1].min()), "length").to("um").magnitude,
                     "D_T_um": u.to_si(float(x[2].max() - x[2].min()), "length").to("um").magnitude,
                     "iterations": iters, "volume_change": vol})
    return {"rows": rows, "kS": kS, "shear_modulus_small_strain": kS / 3.0, "kB": kB, "n_end_nodes": int(n_end),
            "n_nodes": p.n_beads}


def capsule_lbm_vs_stokes(C: float = 0.5, ny: int = 60, Sx: int = 64, Sz: int = 64, t_R_steps: float = 1000.0,
                          relax: float = 8.0, subdivisions: int = 3, r0: float = 6.6344, tau: float = 1.0,
                          collision: str = "bgk") -> dict:
    """Cross-check of the two methods: a capsule in *steady* Poiseuille flow, lattice Boltzmann in a walled
    channel of width ny (small chi) against Stokesian RPY dynamics in the unbounded flow with the same w.

    Lattice units; kS is chosen so that t_R = eta r0 / kS = ``t_R_steps``; both runs last ``relax`` t_R. ``tau``
    and ``collision`` set the lattice fluid (at fixed C and t_R_steps a larger tau means a larger viscosity and
    kS growing as nu; to compare taus at fixed groups scale t_R_steps as 1/nu).
    Returns the steady v/u~ and Delta y / d0 of both.
    """
    from softprop.config import resolve_rbc_lbm
    from softprop.core.state import RunState
    from softprop.engines.lbm import make
    from softprop.flows.profiles import PlanePoiseuille
    from softprop.lbm.ibm import ImmersedBoundary
    from softprop.models.particles.capsule import capsule as make_capsule, edge_for_radius

    # the walled channel of a lattice run (its fluid keys; the capsule and the steady flow are this check's own)
    cfg = resolve_rbc_lbm({"Sx": Sx, "ny": ny, "Sz": Sz, "tau": tau, "collision": collision, "r0": r0,
                           "subdivisions": subdivisions})
    eta = cfg.eta
    b = edge_for_radius(r0, subdivisions)
    kS = eta * r0 / t_R_steps
    # the paper's capsule ratios: kB / (kS r0^2) = 0.011, kV / kS = 15 (per length)
    p = make_capsule(a=0.2 * b, b=b, kS=kS, kB=0.0114 * kS * r0**2, kV=15.0 * kS, subdivisions=subdivisions)
    w = 0.5 * ny
    u = velocity_for_capillary(C, p.r0, t_R_steps, w)
    duration = int(relax * t_R_steps)
    # lattice Boltzmann
    wf = Steady(u, float(duration))
    lopts = DriverOptions(samples_per_period=20, snapshot_every=20, check_every=50)
    eng = make(cfg, particle=p, origin=(0.5 * Sx, 0.0, 0.5 * Sz), waveform=wf, threads=1)
    st = run(eng, wf, 1, lopts)
    U = ImmersedBoundary(ny).interpolate(eng.channel.velocity, st.x)
    lbm = {"v_over_u": float(U[0].mean() / u), "dy_over_d0": float((st.x[1].max() - st.x[1].min()) / p.d0)}
    # Stokesian, unbounded, same profile
    system = StokesianSystem(p, PlanePoiseuille(w), Steady(u, float(duration)), Mobility("rpy", eta, p.radius))
    sopts = DriverOptions(integrator="dopri5", rtol=1e-6, samples_per_period=20, snapshot_every=20)
    sst = run(StokesianEngine.from_options(system, sopts), system.waveform, 1, sopts,
              state=RunState(t=0.0, x=p.instance()))
    v = system.velocity(sst.x, u).mean(axis=1)[0]
    stokes = {"v_over_u": float(v / u), "dy_over_d0": float((sst.x[1].max() - sst.x[1].min()) / p.d0)}
    return {"C": C, "chi": confinement(0.5 * p.d0, w), "u": u, "lbm": lbm, "stokes": stokes,
            "volume_change_lbm": float(p.volume_change(st.x))}


def drive_switch_profile(ny: int = 47, u1: float = 1.6e-3, A: float = 4.0, T1: int = 20000, kind: str = "force",
                         Sxz: int = 4) -> dict:
    """How sharp the driven u~(t) switches are: a bare walled channel through one rectangular period.

    Records the centre-line and mean velocity every step, and after the forward-to-backward switch at t = T1 the
    times at which the centre-line velocity has covered 63%, 90% and 99% of the jump, in steps and in units of
    the slowest viscous mode time tau_1 = 4 w^2 / (pi^2 nu); for the feed-forward force the response to the
    force step is the analytic start-up series (linearity), which is returned alongside.
    """
    from softprop.flows.waveforms import RectangularPulse
    from softprop.lbm.channel import Channel, ChannelConfig, startup_profile
    from softprop.lbm.drive import Drive

    ch = Channel(ChannelConfig(Sx=Sxz, ny=ny, Sz=Sxz))
    cfg = ch.cfg
    wf = RectangularPulse(u1, A, float(T1))
    drive = Drive(kind)
    T = int(round(wf.period))
    iy = (ny - 1) // 2 if ny % 2 else ny // 2
    yc = ch.y[iy]
    uc, um, target = [], [], []
    for t in range(T):
        tgt = float(wf(t + 0.5))
        ch.set_body_force(drive.force(ch, tgt))
        ch.step(1)
        uc.append(float(ch.velocity[:, iy, :, 0].mean()))
        um.append(float(ch.velocity[..., 0].mean()))
        target.append(tgt)
    uc, um = np.asarray(uc), np.asarray(um)
    tau1 = 4 * cfg.w**2 / (np.pi**2 * cfg.nu)
    # centre-line value the lattice reaches at steady state (the discrete profile at y_c, not exactly u1)
    u_fwd, u_bwd = uc[T1 - 1], uc[-1]
    frac = (u_fwd - uc[T1:]) / (u_fwd - u_bwd)

    def reach(level):
        idx = np.nonzero(frac >= level)[0]
        return int(idx[0]) + 1 if idx.size else None

    times = {f"t{int(100 * lv)}_steps": reach(lv) for lv in (0.63, 0.90, 0.99)}
    f_jump = 2 * cfg.eta * (u1 / A + u1) / cfg.w**2
    t_ser = np.arange(1, T - T1 + 1, dtype=float)
    series = np.array([startup_profile(np.array([yc]), t, f_jump, cfg.w, cfg.eta)[0] for t in t_ser[:: max(1, T1 // 200)]])
    ser_frac = series / series[-1] if series.size else series
    return {"kind": kind, "ny": ny, "w": cfg.w, "nu": cfg.nu, "tau1_steps": tau1, "T1": T1, "A": A,
            **times, **{k.replace("_steps", "_over_tau1"): (v / tau1 if v else None) for k, v in times.items()},
            "T1_over_t99": (T1 / times["t99_steps"]) if times["t99_steps"] else None,
            "mean_over_target_forward": float(um[T1 - 1] / u1),
            "centre_over_target_forward": float(u_fwd / u1), "centre_over_target_backward": float(u_bwd / (-u1 / A)),
            "series_t": t_ser[:: max(1, T1 // 200)].tolist(), "series_fraction": ser_frac.tolist(),
            "lattice_fraction": frac[:: max(1, T1 // 200)].tolist()}
