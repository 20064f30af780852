"""SI where users look, and keys that mean one thing (issue 37, items 4 and 5).

* H5MD unit strings with their scale (:func:`softprop.units.h5md_unit`) read back to the scale they stand for;
* a walled run's SI scale: the cell's ``radius`` (its resolution stays ``r0``, in dx), the fluid's ``viscosity``
  and the membrane's ``modulus`` map dx, dt onto SI (docs/units.md's healthy cell), and change no hash;
* the capsule keeps its size when its mesh changes;
* ``preset`` is listed with the rbc keys; every model's ``softprop run`` prints an SI line; SI plot axes; one
  snapshot layout.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.config import RunConfig, resolve_rbc_lbm
from softprop.errors import ParameterError
from softprop.units import (DIMENSIONS, H5MD_SI_UNITS, UnitSystem, h5md_unit, lab_units, lattice_units,
                            parse_h5md_unit)

#: a tiny walled lattice (seconds)
TINY_RBC = {"preset": "quick", "Sx": 16, "ny": 12, "Sz": 16, "r0": 3.0, "subdivisions": 1, "T1": 60, "periods": 1,
            "samples_per_period": 20, "snapshot_every": 5}


@pytest.mark.parametrize("scale", [lab_units(), UnitSystem(4e-6 / 9, 2.48334857e-7, 6e-3), UnitSystem(1.0, 1.0, 1.0),
                                   UnitSystem(3.7e-5, 0.0123, 1.9e-3), UnitSystem(2.5, 7.1e3, 0.4)])
def test_an_h5md_unit_string_is_its_scale(scale):
    """Every dimension's string parses (the module's grammar, SI symbols and prefixes) to one unit of it in SI, to
    9 digits, with the SI unit's symbols and powers."""
    for dim in DIMENSIONS:
        text = h5md_unit(dim, scale)
        factor, powers = parse_h5md_unit(text)
        assert factor == pytest.approx(scale.scale(dim), rel=5e-9), (dim, text)
        assert powers == parse_h5md_unit(H5MD_SI_UNITS[dim])[1], (dim, text)
        assert text.count(" ") == len(text.split(" ")) - 1 and all(text.split(" ")), text


def test_the_lab_scale_is_written_as_powers_of_ten():
    u = lab_units()
    assert [h5md_unit(d, u) for d in ("length", "time", "velocity", "force", "stress")] == \
        ["10-6 m", "10-3 s", "10-3 m s-1", "10-12 N", "Pa"]


def test_the_walled_default_scale_is_the_papers_healthy_cell():
    """docs/units.md, "The paper's lattice, read as the healthy cell": dx = 4/9 um, ETA = 6 mPa s, dt = 0.2483 us,
    the lattice fluid 7543 kg/m^3."""
    paper = resolve_rbc_lbm({"preset": "paper"})
    u = paper.si_scale()
    assert u.length_m == pytest.approx(4e-6 / 9, rel=1e-12)
    assert u.viscosity_pas == pytest.approx(6e-3, rel=1e-12)
    assert u.time_s == pytest.approx(0.2483e-6, rel=2e-4)
    assert u.viscosity_pas * u.time_s / u.length_m**2 == pytest.approx(7543, rel=1e-4)
    # the paper's u1 is 2.864 mm/s for this cell (the docs' table)
    assert u.to_si(paper.u1, "velocity").to("mm/s").magnitude == pytest.approx(2.864, rel=1e-3)


@pytest.mark.parametrize("values", [{"preset": "paper"}, {"preset": "quick"}, {"preset": "half"},
                                    {"preset": "chi05", "tau": 0.8},
                                    {"preset": "quick", "radius": "3.5um", "viscosity": "1.2 mPa*s", "modulus": 10}])
def test_t_R_in_si_is_the_cells_whatever_the_lattice(values):
    """t_R = eta r0 / kS in SI is the cell's, whatever the resolution r0, tau and lattice moduli; d0 is twice the
    radius."""
    cfg = resolve_rbc_lbm(values)
    u = cfg.si_scale()
    eta, radius, kS = cfg.viscosity * 1e-3, cfg.radius * 1e-6, cfg.modulus * 1e-6
    assert cfg.t_R * u.time_s == pytest.approx(eta * radius / kS, rel=1e-12)
    assert 2 * cfg.r0 * u.length_m == pytest.approx(2 * radius, rel=1e-12)


def test_the_scale_keys_change_no_parameter_nor_hash():
    from softprop.io.checkpoint import config_hash

    base = resolve_rbc_lbm({"preset": "quick"})
    for given in ({"radius": 5}, {"radius": "5 um"}, {"radius": "0.005 mm", "viscosity": "1.2 mPa*s"},
                  {"modulus": "10 uN/m"}):
        cfg = resolve_rbc_lbm({"preset": "quick", **given})
        assert cfg.as_dict() == base.as_dict() and config_hash(cfg.as_dict()) == config_hash(base.as_dict())
        assert not {"radius", "viscosity", "modulus"} & set(cfg.as_dict())
    assert resolve_rbc_lbm({"radius": "5 um"}).radius == resolve_rbc_lbm({"radius": 5.0}).radius == 5.0


@pytest.mark.parametrize("values,key", [({"radius": "3 s"}, "radius"), ({"radius": -1.0}, "radius"),
                                        ({"radius": 1e-320}, "radius"), ({"viscosity": "1 m"}, "viscosity"),
                                        ({"radius": 1e300, "viscosity": 1e300}, None), ({"modulus": 0.0}, "modulus"),
                                        ({"r0": "4um"}, "r0")])
def test_a_bad_scale_or_a_radius_in_r0_is_one_line(values, key):
    with pytest.raises(ParameterError) as e:
        resolve_rbc_lbm({"preset": "quick", **values})
    assert "\n" not in str(e.value) and (key is None or e.value.name == key)
    if key == "r0":  # the resolution takes no length: the message names the physical radius's key
        assert "radius" in str(e.value)


def test_preset_is_listed_wherever_the_rbc_keys_are():
    help_ = CliRunner().invoke(app, ["run", "rbc", "--help"]).output
    assert any(ln.split()[:2] == ["preset", '"paper"'] for ln in help_.splitlines())
    assert "resolution: cell radius in lattice spacings" in help_
    assert "radius" in help_ and "[um]" in help_
    template = CliRunner().invoke(app, ["config", "rbc"]).output
    assert '# preset = "paper"' in template and "one of paper, quick, chi05, half" in template


@pytest.mark.parametrize("n", [0, 1, 2, 4])
def test_the_capsule_keeps_its_size_when_its_mesh_changes(n):
    """Without r0 or b every mesh is the paper's capsule (r0 = 6.634, d0 = 13.27, C1 = 1.651): its nodes on that
    sphere, its volume approaching the sphere's from below as the mesh refines; the default mesh (3) keeps b = 1
    and its parameters (no r0: every hash stays), another mesh records its r0 (a new hash: the cell changed)."""
    from softprop.analysis.observables import capillary_number
    from softprop.models.particles.capsule import paper_radius
    from softprop.models.particles.mesh import volume

    ref = RunConfig.from_flat("capsule", {})
    cfg = RunConfig.from_flat("capsule", {"subdivisions": n})
    p, p3 = cfg.particle.make_particle(), ref.particle.make_particle()
    assert ref.particle.edge == 1.0 and "r0" not in ref.flat()
    assert p.r0 == pytest.approx(p3.r0, rel=1e-12) == paper_radius()
    assert cfg.flat()["r0"] == pytest.approx(paper_radius(), rel=1e-15)
    x = p.reference
    assert np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=0) == pytest.approx(p.r0, rel=1e-9)
    ratio = volume(x, p.faces) / (4 / 3 * math.pi * p.r0**3)
    ratio3 = volume(p3.reference, p3.faces) / (4 / 3 * math.pi * p3.r0**3)
    assert ratio < 1 and (ratio < ratio3 if n < 3 else ratio3 < ratio)
    c1 = [capillary_number(c.flow.u1, q.r0, c.fluid.eta * q.r0 / c.particle.kS, c.flow.w) for c, q in
          ((cfg, p), (ref, p3))]
    assert c1[0] == pytest.approx(c1[1], rel=1e-12) == pytest.approx(1.651, abs=5e-4)


def test_the_quick_presets_rescaled_edge_is_kept():
    """An edge given (the sweeps' quick preset: b rescaled to 162 nodes) sets the mesh as before."""
    from softprop.core.points import model_presets

    q = model_presets()["quick"]["capsule"]
    cfg = RunConfig.from_flat("capsule", q)
    assert cfg.particle.edge == q["b"] and "r0" not in cfg.flat()


RUNS = {"minimal": ("minimal", {"periods": 1, "integrator": "dopri5", "rtol": 1e-6}),
        "capsule": ("capsule", {"periods": 1, "subdivisions": 1, "integrator": "dopri5", "rtol": 1e-4, "T1": 2.0,
                                "samples_per_period": 40}),
        "rbc": ("rbc", TINY_RBC),
        "rbc_slit": ("rbc", {**TINY_RBC, "engine": "slit"})}


@pytest.mark.parametrize("key", sorted(RUNS))
def test_every_run_prints_an_si_line_and_its_summary_has_the_scale(key, tmp_path):
    model, params = RUNS[key]
    args = ["run", model, *(x for k, v in params.items() for x in ("--set", f"{k}={v}"))]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    line = next(ln for ln in r.output.splitlines() if ln.strip().startswith("in SI"))
    assert "d0 = " in line and "t_R = " in line and "period = " in line
    from softprop.api import run

    s = run(model, params).summary
    u = s["units"]
    assert {"scale", "si"} <= set(u) and u["si"]["d0"][1] == "m"
    sc = UnitSystem.from_strings(u["scale"]["length"], u["scale"]["time"], u["scale"]["viscosity"])
    assert u["si"]["d0"][0] == pytest.approx(s["d0"] * sc.length_m, rel=1e-12)
    assert u["si"]["period"][0] == pytest.approx(s["period"] * sc.time_s, rel=1e-12)
    if model == "rbc":  # the default scale: the healthy cell of d0 = 8 um
        assert u["si"]["d0"][0] == pytest.approx(8e-6, rel=1e-12) and u["scale"]["source"] == "default"
        assert u["si"]["params"]["u1"][1] == "m/s"


@pytest.fixture(scope="module")
def minimal_run(tmp_path_factory):
    from softprop.api import run

    out = tmp_path_factory.mktemp("mm")
    return run("minimal", {"periods": 2, "integrator": "dopri5", "rtol": 1e-6}, out_dir=out), out


def test_si_plot_axes_are_the_runs_numbers_in_si(minimal_run):
    from softprop.io.plots import centre_figure, si_axis_unit

    r, _ = minimal_run
    tr = r.trajectory()
    L = UnitSystem.from_strings(**{k: r.summary["units"]["scale"][k] for k in ("length", "time", "viscosity")})
    default = centre_figure(tr, r.summary)
    assert default.axes[1].get_xlabel() == r"$t / T$ (periods)" and default.axes[0].get_ylabel().endswith("/ d_0$")
    fig = centre_figure(tr, r.summary, si=True)
    t_name, t_f = si_axis_unit("time", r.summary["period"] * L.time_s)
    x_name, x_f = si_axis_unit("length", r.d0 * L.length_m)
    assert (t_name, x_name) == ("ms", "um")  # T = 0.6 ms at the lab scale (T1 = 0.6 ... 3 ms), d0 = 4 um
    line = fig.axes[0].lines[0]
    assert np.allclose(line.get_xdata(), tr["time"] * L.time_s / t_f, rtol=1e-12)
    assert np.allclose(line.get_ydata(), (tr["centre"][:, 0] - tr["stroboscopic_x"][0]) * L.length_m / x_f,
                       rtol=1e-12, atol=1e-15)
    assert "ms" in fig.axes[0].get_xlabel() and r"$\mu$m" in fig.axes[0].get_ylabel()
    assert r.plot(si=True).axes[0].get_xlabel() == fig.axes[0].get_xlabel()
    bare = {k: v for k, v in r.summary.items() if k != "units"}
    with pytest.raises(ParameterError) as e:
        centre_figure(tr, bare, si=True)
    assert e.value.name == "si"


def test_one_snapshot_layout_in_memory_and_from_the_folder(minimal_run):
    from softprop.api import load

    r, out = minimal_run
    mem, disk = r.trajectory(), load(out).trajectory()
    for tr in (mem, disk):
        S, N, three = tr["position"].shape
        assert three == 3 and N == r.state.x.shape[1] and S == tr["snapshot_time"].size
        assert np.array_equal(tr["snapshots"], tr["position"])
    assert np.array_equal(mem["position"], disk["position"])
    assert np.array_equal(mem["position"][-1], r.state.x.T)  # the final state, beads in rows
