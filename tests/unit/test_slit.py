"""The steady slit Stokes solver (softprop.hydro.slit): analytic flows, discrete divergence, observed order of
a manufactured solution, the mobility's symmetry and positivity, translation invariance, and the engine's
configuration rules."""
import numpy as np
import pytest

from softprop.config import resolve_rbc_lbm
from softprop.errors import ParameterError
from softprop.hydro.slit import SlitStokes


@pytest.mark.parametrize("precision,tol", [("double", 1e-13), ("single", 1e-5)])
def test_uniform_force_gives_plane_poiseuille(precision, tol):
    s = SlitStokes(16, 11, 12, eta=0.3, precision=precision)
    f = np.zeros(s.shape)
    f[..., 0] = 2e-3
    u = s.solve(f)
    exact = s.poiseuille(2e-3 * s.w**2 / (2 * 0.3))
    assert np.abs(u[..., 0] - exact[None, :, None]).max() <= tol * exact.max()
    assert np.abs(u[..., 1:]).max() <= tol * exact.max()
    assert u.dtype == s.real


def test_force_along_z_and_reversal():
    s = SlitStokes(8, 10, 8, eta=1.0)
    f = np.zeros(s.shape)
    f[..., 2] = 1.0
    u = s.solve(f)
    assert np.allclose(u[..., 2], s.poiseuille(s.w**2 / 2)[None, :, None], rtol=1e-12, atol=1e-12)
    rng = np.random.default_rng(0)
    g = rng.standard_normal(s.shape)
    assert np.allclose(s.solve(-g), -s.solve(g), rtol=0, atol=1e-12)


def test_divergence_is_round_off():
    rng = np.random.default_rng(3)
    s = SlitStokes(24, 13, 20, eta=0.7)
    u = s.solve(rng.standard_normal(s.shape))
    assert np.abs(s.divergence(u)).max() <= 1e-12 * np.abs(u).max()


def _manufactured(N):
    """A divergence-free field with no slip at y = +-w (both parts of a k != 0 mode and a mean flow), its force
    density at p = 0, on the grid of ny = N, w = N/2, Sx = Sz = N (the same flow in units of w at every N)."""
    Sx = Sz = N
    w = N / 2
    x = np.arange(Sx)[:, None, None]
    z = np.arange(Sz)[None, None, :]
    y = (np.arange(N) - 0.5 * (N - 1))[None, :, None]
    kx, kz = 2 * np.pi / Sx, 2 * np.pi / Sz
    k = np.hypot(kx, kz)
    th = kx * x + kz * z
    g, g1, g2, g3 = ((w * w - y * y) ** 2, -4 * y * (w * w - y * y), -4 * w * w + 12 * y * y, 24 * y)
    q = np.pi / (2 * w)
    h, h2 = np.cos(q * y), -q * q * np.cos(q * y)
    m, m2 = (w * w - y * y) ** 2 / w**4, (-4 * w * w + 12 * y * y) / w**4
    e, ep = np.array([kx, kz]) / k, np.array([kz, -kx]) / k
    amp = 1.0 / w**3
    u = np.zeros((Sx, N, Sz, 3))
    f = np.zeros_like(u)
    eta = 0.4
    # along k: u_h = e g' sin th, u_y = -k g cos th; across k: e_perp h cos th; mean: m(y) along x
    for c, ec, epc in ((0, e[0], ep[0]), (2, e[1], ep[1])):
        u[..., c] = amp * (ec * g1 * np.sin(th)) + epc * h * np.cos(th)
        f[..., c] = -eta * (amp * ec * (g3 - k * k * g1) * np.sin(th) + epc * (h2 - k * k * h) * np.cos(th))
    u[..., 1] = -amp * k * g * np.cos(th)
    f[..., 1] = eta * amp * k * (g2 - k * k * g) * np.cos(th)
    u[..., 0] += m
    f[..., 0] += -eta * m2 + 0 * x * z
    return u, f, eta


def test_manufactured_solution_converges_at_second_order():
    errs = []
    Ns = (12, 24, 48)
    for N in Ns:
        u, f, eta = _manufactured(N)
        s = SlitStokes(N, N, N, eta=eta)
        errs.append(np.abs(s.solve(f) - u).max() / np.abs(u).max())
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # observed: errors 0.046, 0.0136, 0.0037; orders 1.75, 1.89 (tending to 2 as the wall terms shrink)
    assert errs[-1] < 5e-3
    assert np.all((order > 1.7) & (order < 2.3)) and order[-1] > 1.85, (errs, order)


@pytest.mark.parametrize("ny,margin,tol", [(12, 1, 3e-3), (24, 3, 3e-3), (48, 12, 1e-6)])
def test_mobility_positive_and_symmetric_away_from_the_walls(ny, margin, tol):
    """<g, u(f)> = <f, u(g)> and <f, u(f)> > 0 for force densities ``margin`` nodes off the walls: the
    parabola-exact wall closure makes the discrete operator slightly non-self-adjoint, by up to ~2e-3 (relative)
    for forces next to the walls and 1.5e-8 for forces in the middle half at ny = 48 (measured; docs/slit.md)."""
    rng = np.random.default_rng(5)
    s = SlitStokes(16, ny, 16, eta=1.0)
    f, g = rng.standard_normal(s.shape), rng.standard_normal(s.shape)
    for a in (f, g):
        a[:, :margin] = a[:, ny - margin:] = 0.0
    gf, fg = (g * s.solve(f)).sum(), (f * s.solve(g)).sum()
    assert abs(gf - fg) <= tol * abs(gf)
    assert (f * s.solve(f)).sum() > 0


def test_translation_along_x_is_exact():
    rng = np.random.default_rng(9)
    s = SlitStokes(16, 9, 8, eta=1.0)
    f = rng.standard_normal(s.shape)
    assert np.allclose(s.solve(np.roll(f, 5, axis=0)), np.roll(s.solve(f), 5, axis=0), atol=1e-13)


def test_bad_solver_input_is_one_line():
    with pytest.raises(ParameterError, match="ny"):
        SlitStokes(8, 2, 8, eta=1.0)
    with pytest.raises(ParameterError, match="eta"):
        SlitStokes(8, 8, 8, eta=0.0)
    with pytest.raises(ParameterError, match="precision"):
        SlitStokes(8, 8, 8, eta=1.0, precision="half")


def test_engine_keys_are_refused_for_the_other_engine():
    for key, val in (("collision", "trt"), ("streaming", "pull"), ("backend", "gpu"),
                     ("start", "periodic"), ("drive", "pi"), ("Re", "0.2")):
        with pytest.raises(ParameterError, match=f"^{key}: belongs to engine=lbm"):
            resolve_rbc_lbm({"preset": "quick", "engine": "slit", key: val})
    with pytest.raises(ParameterError, match="^dt_over_tR: belongs to engine=slit"):
        resolve_rbc_lbm({"preset": "quick", "dt_over_tR": "0.1"})
    # a key at its default changes nothing (a complete template of the other engine loads)
    assert resolve_rbc_lbm({"preset": "quick", "engine": "slit", "collision": "bgk"}).engine == "slit"
    assert resolve_rbc_lbm({"preset": "quick", "integrator": "auto"}).engine == "lbm"
    with pytest.raises(ParameterError, match="^integrator: belongs to engine=slit"):
        resolve_rbc_lbm({"preset": "quick", "integrator": "heun"})
    with pytest.raises(ParameterError, match="^engine: must be one of lbm, slit, bim \\(or stokes"):
        resolve_rbc_lbm({"engine": "lattice"})


def test_engine_sections_hold_each_engines_keys():
    """Decision 57: each walled engine's keys are its section (engine_config); another engine's key at its default
    changes nothing (a duct run from a complete template too), a quantity in a section key gets the lattice-units
    refusal, and `softprop lattice` refuses an engine without a fluid lattice in one line, measurement or not."""
    from typer.testing import CliRunner

    from softprop.cli import app
    from softprop.engines.bim import BimSection
    from softprop.engines.lbm import LbmSection
    from softprop.engines.slit import SlitSection

    kinds = {e: type(resolve_rbc_lbm({"preset": "quick", "engine": e}).engine_config) for e in ("lbm", "slit", "bim")}
    assert kinds == {"lbm": LbmSection, "slit": SlitSection, "bim": BimSection}
    assert resolve_rbc_lbm({"preset": "half", "engine": "slit"}).as_dict().get("collision") is None
    duct = resolve_rbc_lbm({"preset": "quick", "domain": "duct", "aspect": 1.0, "integrator": "auto",
                            "bim_alpha": 0.0})
    assert duct.engine == "lbm" and duct.Sz == duct.ny
    with pytest.raises(ParameterError, match="^dt_over_tR: is in lattice units"):
        resolve_rbc_lbm({"preset": "quick", "engine": "slit", "dt_over_tR": "0.1 s"})
    for measure in ("--measure", "--no-measure"):
        r = CliRunner().invoke(app, ["lattice", "--set", "engine=slit", measure])
        assert r.exit_code == 2 and "engine: must step a fluid lattice" in r.output, r.output


def test_a_config_file_takes_each_engines_table(tmp_path):
    """[lbm] / [slit] / [bim] tables (softprop config rbc writes them) load as the flat keys; a section key in
    another engine's table is hinted to its own."""
    from softprop.config import load_toml, template_toml

    path = tmp_path / "t.toml"
    path.write_text(template_toml("rbc"))
    flat = load_toml(path, "rbc")
    assert flat["collision"] == "bgk" and flat["integrator"] == "auto" and flat["bim_alpha"] == 0.0
    for engine in ("lbm", "slit", "bim"):
        cfg = resolve_rbc_lbm({**flat, "engine": engine})
        assert cfg.engine == engine
    path.write_text('[rbc]\nengine = "slit"\n[slit]\ncollision = "trt"\n')
    with pytest.raises(ParameterError, match=r"collision: is not a key of \[slit\] \(it belongs in \[lbm\]\)"):
        load_toml(path, "rbc")


def test_lattice_config_hash_unchanged_by_the_engine_keys():
    """The slit keys stay out of a lattice run's parameters (its checkpoints and caches keep their keys)."""
    d = resolve_rbc_lbm({"preset": "quick"}).as_dict()
    assert not {"engine", "integrator", "dt_over_tR"} & set(d)
    d2 = resolve_rbc_lbm({"preset": "quick", "engine": "slit"}).as_dict()
    assert d2["engine"] == "slit" and not {"collision", "streaming", "drive", "backend", "start"} & set(d2)
    assert {k: v for k, v in d2.items() if k in d} == {k: v for k, v in d.items() if k in d2}



def test_restricted_transforms_equal_the_full_solve():
    """Forces on a few planes and x columns (wrapping around the periodic axis): the solve whose transforms skip
    the rest gives the full solve's velocity there."""
    rng = np.random.default_rng(2)
    cols = np.array([30, 31, 0, 1, 2, 3])
    for precision, tol in (("double", 1e-12), ("single", 1e-5)):
        s = SlitStokes(32, 14, 24, eta=0.8, precision=precision)
        f = s.field()
        sel = np.ix_(cols, np.arange(3, 9))
        f[sel] = rng.standard_normal((6, 6, 24, 3))
        full = s.solve(f)
        part = s.solve_view(f, planes=(3, 9))
        assert np.abs(part[:, 3:9] - full[:, 3:9]).max() <= tol * np.abs(full).max()
        part = s.solve_view(f, planes=(3, 9), columns=cols)
        assert np.abs(part[sel] - full[sel]).max() <= tol * np.abs(full).max()


def test_rbc_engine_stokes_is_the_unbounded_model():
    from softprop.api import resolve

    cfg = resolve("rbc", {"engine": "stokes", "subdivisions": 1, "periods": 1})
    assert cfg.model == "rbc_stokes" and cfg.particle.subdivisions == 1
    with pytest.raises(ParameterError, match="^tau: unknown parameter for model 'rbc_stokes'"):
        resolve("rbc", {"engine": "stokes", "tau": 1.0})


@pytest.mark.parametrize("engine", ["lbm", "slit"])
def test_walled_runs_have_the_stokesian_sample_guard(engine):
    """The memory guard of the samples holds for every engine (it was the Stokesian runs' only)."""
    with pytest.raises(ParameterError, match="^samples_per_period: times periods must be at most 2e"):
        resolve_rbc_lbm({"preset": "quick", "engine": engine, "periods": 1000, "samples_per_period": 100000})


def test_auto_integrator_takes_heun_where_its_step_resolves_the_relaxation():
    """integrator = auto: heun at r0 = 4.5 (its stable step 0.11 t_R), rkc2 at r0 = 9 (heun's would be 0.048 t_R),
    from the membrane's largest rate measured at the start (14.3/t_R and 33.6/t_R, docs/slit.md)."""
    from softprop.engines.slit import make

    half = make(resolve_rbc_lbm({"preset": "half", "engine": "slit"}))
    assert half.scheme.name == "heun" and 0.1 < half.dt / resolve_rbc_lbm({"preset": "half"}).t_R < 0.13
    cfg = resolve_rbc_lbm({"preset": "half", "engine": "slit", "r0": 9})
    fine = make(cfg)
    assert fine.scheme.name == "rkc2" and fine.dt == pytest.approx(0.25 * cfg.t_R)
    assert fine.scheme.beta >= 0.25 * 30  # stable for the measured rate (33.6/t_R) at 0.25 t_R


TINY = {"preset": "quick", "engine": "slit", "Sx": 24, "ny": 16, "Sz": 24, "r0": 3.0, "subdivisions": 1, "T1": 400,
        "periods": 1, "A": 2.0, "u1": 4e-3, "samples_per_period": 20}


@pytest.mark.parametrize("integrator", ["heun", "rkc2"])
def test_stiffness_is_rechecked_every_section(integrator, monkeypatch):
    """A membrane whose largest rate has grown since the start (here: x10) gets a stable step for the
    section (more steps, or more RKC stages); at the measured rate nothing changes."""
    from softprop.api import run
    from softprop.hydro.slit import SlitSystem

    base = run("rbc", {**TINY, "integrator": integrator}).summary
    again = run("rbc", {**TINY, "integrator": integrator}).summary
    assert again["dx"] == base["dx"] and again["rhs_evaluations"] == base["rhs_evaluations"]
    calls = []
    measured = SlitSystem.max_rate

    def grown(self, x, iterations=30, seed=0):
        calls.append(iterations)
        r = measured(self, x, iterations, seed)
        return 10.0 * r if len(calls) > 1 else r  # the start estimate as measured, the rechecks x10

    monkeypatch.setattr(SlitSystem, "max_rate", grown)
    stiff = run("rbc", {**TINY, "integrator": integrator}).summary
    assert len(calls) == 3  # the start estimate, then one recheck per section
    assert stiff["rhs_evaluations"] > 1.5 * base["rhs_evaluations"]
    assert stiff["dx"][0] == pytest.approx(base["dx"][0], rel=0.05, abs=1e-4)


def test_a_runs_own_parameters_resolve_to_the_same_run():
    """A slit run's parameters (its summary's params: tau and collision from the preset included) give the same
    configuration back; a lattice run's likewise."""
    for values in ({"preset": "half", "engine": "slit"}, {"preset": "half"}, {"preset": "quick", "engine": "slit"}):
        cfg = resolve_rbc_lbm(values)
        assert resolve_rbc_lbm(cfg.as_dict()) == cfg


def test_auto_with_a_step_given_takes_a_scheme_stable_at_it():
    """integrator = auto with dt_over_tR beyond heun's stability limit takes rkc2 (was heun, which blew up)."""
    from softprop.engines.slit import make

    eng = make(resolve_rbc_lbm({**TINY, "dt_over_tR": 0.5}))
    slow = make(resolve_rbc_lbm({**TINY, "dt_over_tR": 0.01}))
    assert eng.scheme.name == "rkc2" and slow.scheme.name == "heun"


def test_the_engine_is_mirror_equivariant():
    """x -> -x about the cell's centre with the flow reversed gives the mirrored node velocities (to round-off):
    the mesh maps onto itself under the mirror (as a relabelling of its nodes, which keeps the triangles'
    orientation), the kernel, staggered averages and wall closure are symmetric. So a net step of the A = 1 control
    (a flow with the same symmetry) is the periodic state's, not the engine's (docs/slit.md)."""
    from scipy.spatial import cKDTree

    from softprop.engines.slit import make

    eng = make(resolve_rbc_lbm({**TINY, "integrator": "heun"}))
    sysm = eng.system
    x0 = eng.initial_positions()
    xc = x0[0].mean()
    m0 = x0.copy()
    m0[0] = 2 * xc - m0[0]
    dist, perm = cKDTree(x0.T).query(m0.T)
    assert dist.max() < 1e-9 and np.array_equal(np.sort(perm), np.arange(x0.shape[1]))
    X = x0 + 0.05 * np.random.default_rng(0).standard_normal(x0.shape)  # a shape without the symmetry
    Y = np.empty_like(X)
    Y[:, perm] = X * np.array([[-1.0], [1.0], [1.0]]) + np.array([[2 * xc], [0.0], [0.0]])
    v = sysm.velocity(np.ascontiguousarray(X), 1.0).copy()
    w = sysm.velocity(np.ascontiguousarray(Y), -1.0)[:, perm]
    assert np.abs(w - v * np.array([[-1.0], [1.0], [1.0]])).max() < 1e-12 * np.abs(v).max()
    # the same shape with the flow reversed alone (no mirror) moves otherwise: the check can fail
    u = sysm.velocity(np.ascontiguousarray(X), -1.0)
    assert np.abs(u[:, perm] - v * np.array([[-1.0], [1.0], [1.0]])).max() > 1e-3 * np.abs(v).max()
