"""docs/architecture.md "Adding an engine", exercised: an engine defined and registered in this test alone (one
module + one registry entry, no other file edited) runs through ``softprop run`` (the RBC and the walled capsule),
``softprop sort --method``, a walled figure, the walled report's tables and ``softprop orbit``, reports its key as
the summary's ``engine``, resumes a run exactly, and obeys what every walled engine must: the slit's mirror symmetry,
and a free-draining membrane carried by the flow.

The toy is the free-draining (no hydrodynamic interaction) membrane between the slit walls: node velocity =
Poiseuille flow at the node + F / zeta. Quasi-steady, so it reuses the slit engine's stepper and the walled
engines' shared helpers (softprop.engines.common), as a contributor's engine would. It has a key of its own,
``drag`` (its config section, decision 57), which no file of the package names: the section's key is set, refused
with the other engines, written into the run's parameters and the config template as the built-in engines' are.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop import engines
from softprop.cli import app
from softprop.config import P
from softprop.engines.common import quasi_steady_engine, quasi_steady_run
from softprop.engines.slit import SlitEngine, SlitSection
from softprop.hydro.slit import largest_rate

NAME = "toy"


class Walls:
    """What the slit stepper asks of a solver: the half-gap ``w`` (its wall check)."""

    def __init__(self, w: float):
        self.w = w


class ToySection(SlitSection):
    """The toy's own keys: the slit engine's time scheme, and the nodes' drag in units of the sphere's."""

    drag: float = P(1.0, "1", "engine=toy: the nodes' drag in units of a sphere of half the mean edge", lo=0)


class FreeDraining:
    """dX/dt = u_Poiseuille(y) e_x + F / zeta at every node (the right-hand side protocol of the slit engine)."""

    def __init__(self, particle, waveform, w: float, eta: float, drag: float = 1.0):
        self.particle = particle
        self.waveform = waveform
        self.eta = eta
        self.solver = Walls(w)
        self.frozen = False
        self.n_eval = 0
        # a node's drag: a sphere of half the mean edge (free draining: the membrane's own flow is local)
        self.zeta = drag * 6.0 * math.pi * eta * 0.5 * particle.d0 / math.sqrt(particle.n_beads)
        self._F = np.zeros((3, particle.n_beads))

    def disturbance(self, x, F):
        return F / self.zeta

    def velocity(self, x, amp):
        self.n_eval += 1
        v = self.disturbance(x, self.particle.forces(x, self._F))
        v[0] += amp * (1.0 - (x[1] / self.solver.w) ** 2)
        return v

    def rhs(self, t, x):
        return self.velocity(x, self.waveform(t))

    def max_rate(self, x, iterations: int = 30, seed: int = 0):
        return largest_rate(self.disturbance, self.particle, x, iterations, seed)


class ToyEngine(SlitEngine):
    name = NAME
    method = NAME


def build(cfg):
    particle = cfg.make_particle()
    wf = cfg.make_waveform()
    system = FreeDraining(particle, wf, 0.5 * cfg.ny, cfg.eta, cfg.engine_config.drag)
    # a new engine's own quantities go into engine_info only (decision 56), with their units
    return quasi_steady_run(cfg, quasi_steady_engine(cfg, ToyEngine, system, particle, wf),
                            own={"zeta": system.zeta, "settle_time": 2.0 * cfg.t_R},
                            own_dims={"zeta": "rho dx+3 dt-1", "settle_time": "time"})


SPEC = engines.EngineSpec(name=NAME, label="free draining", method_label="Toy", builder=build,
                          description="RBC between the slit walls, free draining (a test's engine)", walls=True,
                          section=ToySection, figure_presets=("quick", "quick"),
                          markers={"0.375": ("grey", "x"), "0.500": ("black", "+")})
#: a small, fast walled run: the quick preset's grid and 162-node mesh at a short T1
TINY = {"preset": "quick", "T1": 2400, "periods": 2, "samples_per_period": 40, "snapshot_every": 10,
        "integrator": "auto"}


@pytest.fixture
def toy():
    engines.register(SPEC)
    try:
        yield SPEC
    finally:
        engines.unregister(NAME)


def sets(values: dict) -> list[str]:
    return [a for k, v in values.items() for a in ("--set", f"{k}={v}")]


def test_the_toy_runs_through_softprop_run_and_reports_its_key(toy, tmp_path):
    r = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}", *sets(TINY), "--json", "--out",
                                 str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["engine"] == NAME and s["method"] == NAME and s["params"]["engine"] == NAME
    assert s["mlups"] is None and "zeta" not in s["lattice"]
    # the engine's own block, with the units it declared: core names none of its keys
    info, units = s["engine_info"], s["units"]["keys"]["engine_info"]
    assert info["zeta"] > 0 and info["rhs_evaluations"] == s["rhs_evaluations"] > 0
    # the stages of the scheme the run took (schema 3's block names only the stabilised scheme's)
    assert info["integrator"] == s["lattice"]["integrator"] and info["grid"] == [48, 24, 48]
    assert info["stages"] == (s["lattice"]["stages"] if info["integrator"] == "rkc2" else 2)
    assert units["settle_time"] == "dt" and units["dt"] == "dt" and units["grid"] == "dx" and set(units) == set(info)
    # free draining: the cell is carried by the flow at nearly the centre-line speed, forward then backward
    v_fwd, v_bwd = s["v_over_u"]
    assert 0.8 < v_fwd <= 1.0 and 0.8 < v_bwd <= 1.0


def test_a_toy_run_extended_is_the_uninterrupted_run(toy, tmp_path):
    """One period into a folder, then --extend to two: the steps of an uninterrupted two-period run, bit for bit."""
    one = {**TINY, "periods": 1}
    r1 = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}", *sets(one), "--json", "--out",
                                  str(tmp_path / "ext")])
    assert r1.exit_code == 0, r1.output
    r2 = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}", *sets(TINY), "--json", "--out",
                                  str(tmp_path / "ext"), "--extend"])
    assert r2.exit_code == 0, r2.output
    whole = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}", *sets(TINY), "--json"])
    ext, ref = json.loads(r2.stdout), json.loads(whole.stdout)
    assert len(ext["dx"]) == 2 and ext["dx"] == ref["dx"] and ext["v_over_u"] == ref["v_over_u"]


def test_the_walled_capsule_runs_on_the_toy(toy):
    """A Stokesian membrane model on a walled engine (config.walled_models) takes the toy's keys as given."""
    # a short period: the free-draining capsule is no Stokes flow and loses volume over its default T1
    r = CliRunner().invoke(app, ["run", "capsule", "--set", f"engine={NAME}", "--set", "subdivisions=1", "--set",
                                 "periods=1", "--set", "T1=100", "--set", "integrator=auto", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["engine"] == NAME and s["model"] == "capsule"


def test_the_report_tables_and_the_orbit_see_the_toy(toy):
    from softprop.apps.orbit import build as orbit_build
    from softprop.engines import fluid_lattice_engines, model_aliases
    from softprop.apps.experiments.walled import engine_labels, markers

    assert engine_labels()[NAME] == "free draining" and markers()[NAME]["0.375"] == ("grey", "x")
    assert NAME not in fluid_lattice_engines() and NAME not in model_aliases().get("rbc", {})
    pm = orbit_build("rbc", {"engine": NAME, **TINY, "periods": 1})
    assert pm.engine.name == NAME and pm.walled


def test_the_toy_obeys_the_walled_engines_symmetry(toy):
    """The slit is symmetric about its mid-plane: a cell started at y0 and its mirror image at -y0 take the same
    steps along x (to round-off) and mirror drifts across the gap, whatever the engine."""
    from softprop.api import run

    up, down = (run("rbc", {"engine": NAME, **TINY, "periods": 1, "y0": y0}) for y0 in (0.75, -0.75))
    assert up.summary["dx"] == pytest.approx(down.summary["dx"], rel=1e-9, abs=1e-12)
    assert abs(up.summary["dx"][0]) > 1e-6  # a step to compare, not two zeros
    yu, yd = (r.state.x[1].mean() for r in (up, down))
    assert yu == pytest.approx(-yd, rel=1e-9) and yu > 0


def test_another_engines_key_is_refused_naming_an_engine_that_reads_it(toy):
    r = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}", "--set", "bim_alpha=0.5"])
    assert r.exit_code == 2 and "bim_alpha: belongs to engine=bim" in r.output


def test_the_toy_is_a_method_of_sort(toy, tmp_path):
    tiny = ["--sim", "Sx=16", "--sim", "Sz=16", "--sim", "subdivisions=1", "--sim", "T1=200", "--sim", "periods=2",
            "--sim", "samples_per_period=40", "--sim", "snapshot_every=5"]
    r = CliRunner().invoke(app, ["sort", "--config", "examples/sort_paper_example.toml", "--json", "--cache",
                                 str(tmp_path), "--workers", "1", "--method", NAME, *tiny])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert [c["basis"]["engine"] for c in out["cells"]] == [NAME, NAME]
    assert all(math.isfinite(c["drift_m_per_s"]) for c in out["cells"])
    assert "free draining" in out["cells"][0]["basis"]["model"]


def test_the_toy_draws_a_walled_figure(toy, tmp_path):
    from softprop.apps.experiments import fig1

    res = fig1.run({"engine": NAME, **{k: v for k, v in TINY.items() if k != "preset"}})
    assert res["summary"] is not None and res["engine"].startswith("Toy, r0 = 4.5")
    files = fig1.plot(res, tmp_path)
    assert files and all(f.stat().st_size > 0 for f in files)


def test_without_the_entry_the_toy_is_unknown():
    r = CliRunner().invoke(app, ["run", "rbc", "--set", f"engine={NAME}"])
    assert r.exit_code == 2 and "engine: must be one of" in r.output and NAME not in engines.ENGINES


def test_the_toys_own_key_is_a_key_of_its_runs(toy, tmp_path):
    """``drag`` (the toy's section, no package file names it): set flat, in the run's parameters (another hash),
    refused with another engine, listed in the config template under [toy], read from a [toy] table."""
    from softprop.config import resolve_rbc_lbm, template_toml
    from softprop.hashing import digest

    plain, heavy = (resolve_rbc_lbm({"engine": NAME, **TINY, "drag": d}) for d in (1.0, 2.0))
    assert heavy.engine_config.drag == 2.0 and heavy.as_dict()["drag"] == 2.0
    assert digest(plain.as_dict()) != digest(heavy.as_dict())
    with pytest.raises(Exception, match="^drag: belongs to engine=toy; this run has engine=slit"):
        resolve_rbc_lbm({"engine": "slit", "drag": 2.0})
    # the other engines' parameters do not carry it (their hashes are the ones without the toy)
    assert "drag" not in resolve_rbc_lbm({"engine": "slit"}).as_dict()
    text = template_toml("rbc")
    assert "\n[toy]\n" in text and "drag = 1.0" in text
    path = tmp_path / "toy.toml"
    path.write_text('[rbc]\nengine = "toy"\npreset = "quick"\nT1 = 2400\nperiods = 1\n[toy]\ndrag = 3.0\n')
    r = CliRunner().invoke(app, ["run", "rbc", "--config", str(path), "--set", "samples_per_period=40",
                                 "--set", "snapshot_every=10", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["params"]["drag"] == 3.0
    # three times the drag: the membrane's own velocity F / zeta a third of the default's
    assert s["engine_info"]["zeta"] == pytest.approx(3.0 * plain_zeta(), rel=1e-12)


def plain_zeta() -> float:
    """The toy's node drag at drag = 1 on the TINY run's cell (the sphere of half the mean edge)."""
    from softprop.config import resolve_rbc_lbm

    cfg = resolve_rbc_lbm({"engine": NAME, **TINY})
    p = cfg.make_particle()
    return 6.0 * math.pi * cfg.eta * 0.5 * p.d0 / math.sqrt(p.n_beads)
