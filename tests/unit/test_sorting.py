"""Sorting planner: SI <-> simulation units, the dimensionless regime, interpolation, the CLI."""
import json
import math

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.errors import ParameterError
from softprop.apps.sorting import (PAPER_EXAMPLE, PAPER_T1_OVER_TR, CellType, Study, Table, lattice_values, plan,
                              regimes)


def test_si_sim_si_round_trip():
    st = Study.from_inputs(**PAPER_EXAMPLE)
    u = st.units()
    for value, dim, si in (("21 um", "length", 21e-6), ("4.8 mm/s", "velocity", 4.8e-3), ("7 uN/m", "surface_modulus",
                                                                                          7e-6),
                           ("250 s", "time", 250.0), ("1 mPa*s", "viscosity", 1e-3), ("2e-19 J", "energy", 2e-19)):
        back = u.to_si(u.to_sim(value, dim), dim).to_base_units().magnitude
        assert back == pytest.approx(si, rel=1e-12)


def test_regime_matches_the_closed_forms_in_SI():
    st = Study.from_inputs(**PAPER_EXAMPLE)
    regs, T1 = regimes(st)
    eta, w, u1 = 1e-3, 10.5e-6, 4.8e-3
    for reg, kS in zip(regs, (7e-6, 10e-6)):
        r0 = 4e-6
        t_R = eta * r0 / kS
        assert reg.t_R_s == pytest.approx(t_R, rel=1e-12)
        assert reg.C1 == pytest.approx(2 * u1 * r0 * t_R / w**2, rel=1e-12)
        assert reg.chi == pytest.approx(8 / 21, rel=1e-12)
    assert T1 == pytest.approx(PAPER_T1_OVER_TR * regs[0].t_R_s, rel=1e-12)
    assert regs[0].C1 > regs[1].C1  # the softer cell deforms more


@pytest.mark.parametrize("spec, name", [
    ("healthy:d0=8um,kS=7um", "kS"),            # a length where a modulus is expected
    ("healthy:d0=8uN/m,kS=7uN/m", "d0"),
    ("healthy:d0=8um", "kS"),
    ("healthy:d0=8um,kS=7uN/m,E=3", "cell"),
    ("d0=8um,kS=7uN/m", "cell"),
    ("healthy:d0=-8um,kS=7uN/m", "d0"),
])
def test_cell_spec_errors_name_the_parameter(spec, name):
    with pytest.raises(ParameterError, match=name):
        CellType.parse(spec)


def test_study_rejects_inconsistent_inputs():
    with pytest.raises(ParameterError, match="u1"):
        Study.from_inputs(PAPER_EXAMPLE["cells"], "21 um", "4.8 mm", time="250 s")
    with pytest.raises(ParameterError, match="time"):
        Study.from_inputs(PAPER_EXAMPLE["cells"], "21 um", "4.8 mm/s")
    with pytest.raises(ParameterError, match="height"):
        Study.from_inputs(PAPER_EXAMPLE["cells"], "6 um", "4.8 mm/s", time="1 s")
    with pytest.raises(ParameterError, match="A"):
        Study.from_inputs(PAPER_EXAMPLE["cells"], "21 um", "4.8 mm/s", A=0.5, time="1 s")


def test_interpolation_exact_for_linear_and_error_for_curved_data():
    lin = Table(0.38, 4.0, (0.1, 0.2, 0.3, 0.4), (1.0, 2.0, 3.0, 4.0), 12.0)
    q, err, ext = lin.interpolate(0.25)
    assert q == pytest.approx(2.5) and err == pytest.approx(0.0, abs=1e-12) and not ext
    quad = Table(0.38, 4.0, (0.1, 0.2, 0.3, 0.4), tuple(c * c for c in (0.1, 0.2, 0.3, 0.4)), 12.0)
    q, err, _ = quad.interpolate(0.25)
    # linear interpolation of c^2 between 0.2 and 0.3 errs by (0.05)^2 = 2.5e-3, which the estimate recovers
    assert q - 0.0625 == pytest.approx(2.5e-3) and err == pytest.approx(2.5e-3)
    assert quad.interpolate(0.5)[2]


def test_plan_drift_independent_of_the_period_and_pairs():
    t = Table(0.38, 4.0, (0.05, 0.15, 0.25), (1e-4, 3e-4, 5e-4), 12.0)
    a = plan(Study.from_inputs(**PAPER_EXAMPLE), tables=[t])
    b = plan(Study.from_inputs(**{**PAPER_EXAMPLE, "T1": "10 ms"}), tables=[t])
    for ca, cb in zip(a.cells, b.cells):
        assert ca["drift_m_per_s"] == pytest.approx(cb["drift_m_per_s"], rel=1e-12)
        assert ca["progress_m"] == pytest.approx(ca["drift_m_per_s"] * 250.0)
    (pair,) = a.pairs
    dv = abs(a.cells[0]["drift_m_per_s"] - a.cells[1]["drift_m_per_s"])
    assert pair["time_to_separate_s"] == pytest.approx(100e-6 / dv)
    # cycles <-> time
    c = plan(Study.from_inputs(**{**{k: v for k, v in PAPER_EXAMPLE.items() if k != "time"}, "cycles": 10}),
             tables=[t])
    assert c.duration_s == pytest.approx(10 * c.period_s)


def test_lattice_values_put_the_cell_at_its_regime():
    from softprop.config import resolve_rbc_lbm as resolve

    regs, _ = regimes(Study.from_inputs(**PAPER_EXAMPLE))
    for reg in regs:
        cfg = resolve(lattice_values(reg, "quick"))
        w = 0.5 * cfg.ny
        assert 2 * cfg.r0 / cfg.ny == pytest.approx(reg.chi, rel=0.03)  # chi on a whole number of nodes
        assert 2 * cfg.u1 * cfg.r0 * cfg.t_R / w**2 == pytest.approx(reg.C1, rel=1e-12)
        assert cfg.A == reg.A


def test_stokes_values_put_the_cell_at_its_regime_including_T1():
    from softprop.config import RunConfig
    from softprop.apps.sorting import stokes_values

    regs, _ = regimes(Study.from_inputs(**PAPER_EXAMPLE))
    for reg in regs:
        cfg = RunConfig.from_flat("rbc_stokes", stokes_values(reg, "quick"))
        p, f = cfg.particle, cfg.flow
        t_R = cfg.fluid.eta * p.r0 / p.kS
        assert 2 * f.u1 * p.r0 * t_R / f.w**2 == pytest.approx(reg.C1, rel=1e-12)
        assert p.r0 / f.w == pytest.approx(reg.chi, rel=1e-12)
        assert f.T1 / t_R == pytest.approx(reg.T1_over_tR, rel=1e-12) and f.A == reg.A


def test_sort_cli_stokes_method_runs(tmp_path):
    args = ["sort", "--cell", "soft:d0=8um,kS=5uN/m", "--cell", "stiff:d0=8um,kS=20uN/m", "--height", "21um",
            "--u1", "4.8mm/s", "--cycles", "100", "--T1", "5ms", "--json", "--cache", str(tmp_path), "--workers", "1",
            "--sim", "subdivisions=1", "--sim", "periods=1"]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert out["source"].startswith("simulated (RBC membrane in the unbounded")
    soft, stiff = out["cells"]
    assert soft["T1_over_tR"] == pytest.approx(5e-3 / (1e-3 * 4e-6 / 5e-6), rel=1e-9)
    assert soft["sim_T1_over_tR"] == pytest.approx(soft["T1_over_tR"], rel=1e-9)
    assert soft["C1"] > stiff["C1"] and all(math.isfinite(c["q"]) for c in (soft, stiff))


def test_sort_cli_errors_exit_2_one_line():
    r = CliRunner().invoke(app, ["sort", "--cell", "a:d0=8um,kS=7um", "--height", "21um", "--u1", "4.8mm/s",
                                 "--time", "250s"])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and "kS" in r.output and "surface_modulus" in r.output


def test_sort_cli_paper_example_quick_form(tmp_path):
    """The paper's example through the CLI, simulated on a tiny lattice (the physics preset is `--quick`)."""
    tiny = ["--method", "lbm", "--sim", "Sx=16", "--sim", "Sz=16", "--sim", "subdivisions=1", "--sim", "T1=200",
            "--sim", "periods=2", "--sim", "samples_per_period=40", "--sim", "snapshot_every=5"]
    args = ["sort", "--config", "examples/sort_paper_example.toml", "--json", "--cache", str(tmp_path), "--workers",
            "1", *tiny]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    names = [c["name"] for c in out["cells"]]
    assert names == ["healthy", "sickle"] and out["source"].startswith("simulated")
    for c in out["cells"]:
        assert math.isfinite(c["drift_m_per_s"]) and c["sim_wall_s"] > 0
        assert c["progress_m"] == pytest.approx(c["drift_m_per_s"] * 250.0)
    # rerun: both points come from the cache
    r2 = CliRunner().invoke(app, args)
    assert json.loads(r2.output)["cells"] == out["cells"]
