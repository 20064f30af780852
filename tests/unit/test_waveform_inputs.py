"""Any zero-mean waveform through the run configs, the CLI and the sorting planner."""
import json
import math
import subprocess
import sys

import pytest

from softprop.api import run
from softprop.config import RunConfig, load_toml
from softprop.errors import ParameterError
from softprop.apps.sorting import SortJob, Study, simulation_points, regimes

MM = {"mobility": "none", "integrator": "dopri5", "rtol": 1e-9, "periods": 2}
CELLS = ["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"]


def test_two_level_piecewise_is_the_rectangular_pulse_bit_for_bit():
    a = run("minimal", {**MM, "A": 4.0})
    b = run("minimal", {**MM, "waveform": "piecewise", "levels": [1.0, -0.25], "durations": [1.0, 4.0]})
    assert a.summary["dx"] == b.summary["dx"]
    assert a.summary["C2"] == pytest.approx(b.summary["C2"], rel=1e-15)
    assert a.summary["period"] == pytest.approx(b.summary["period"], rel=1e-15)


def test_piecewise_from_toml_and_set_strings(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text('[flow]\nwaveform = "piecewise"\nlevels = [1.0, -0.5, 0.5, -0.25]\ndurations = [1, 2, 1, 2]\n')
    flat = load_toml(f, "minimal")
    cfg = RunConfig.from_flat("minimal", flat)
    assert cfg.flow.levels == (1.0, -0.5, 0.5, -0.25) and cfg.flow.durations == (1.0, 2.0, 1.0, 2.0)
    assert cfg.flow.period == pytest.approx(6 * cfg.flow.T1)
    same = RunConfig.from_flat("minimal", {"waveform": "piecewise", "levels": "1,-0.5,0.5,-0.25",
                                           "durations": "[1, 2, 1, 2]"})
    assert same.flat() == cfg.flat()


@pytest.mark.parametrize("values,param", [
    ({"waveform": "piecewise", "levels": [1.0, -0.5], "durations": [1.0, 2.0], "A": 3.0}, "A"),
    ({"levels": [1.0, -0.5]}, "levels"),
    ({"waveform": "piecewise", "levels": [1.0, -0.5]}, "durations"),
    ({"waveform": "piecewise", "levels": [1.0, -0.5], "durations": [1.0, 1.0]}, "levels"),
    ({"waveform": "piecewise", "levels": [1.0, "x"], "durations": [1.0, 2.0]}, r"levels\[1\]"),
    ({"waveform": "piecewise", "levels": [1.0, -0.5], "durations": [1.0, 0.0]}, "durations"),
])
def test_waveform_inputs_are_refused_with_the_parameter(values, param):
    with pytest.raises(ParameterError, match=f"^{param}"):
        RunConfig.from_flat("minimal", values)


def test_net_flow_is_named_and_allowed_on_request():
    with pytest.raises(ParameterError, match="net flow"):
        RunConfig.from_flat("minimal", {"waveform": "piecewise", "levels": [1.0, -0.5], "durations": [1.0, 1.0]})
    RunConfig.from_flat("minimal", {"waveform": "piecewise", "levels": [1.0, -0.5], "durations": [1.0, 1.0],
                                    "allow_net_flow": True})


def test_table_csv_in_a_run_config(tmp_path):
    rel = tmp_path / "rel.csv"
    rel.write_text("t/T1, u/u1\n0, 0\n0.2, 1\n0.4, 1\n0.6, -0.25\n1.9, -0.25\n2.3, 0\n")
    r = run("minimal", {**MM, "table": str(rel)})
    assert r.summary["params"]["waveform"] == "table" and len(r.summary["v_over_u"]) == 5
    si = tmp_path / "si.csv"
    si.write_text("t [ms], u [mm/s]\n0, 0\n1, 4\n2, -1\n6, 0\n")
    with pytest.raises(ParameterError, match="^table: .*physical units"):
        RunConfig.from_flat("minimal", {"table": str(si)})


def test_cli_refuses_a_conflicting_key_in_one_line():
    p = subprocess.run([sys.executable, "-m", "softprop", "run", "minimal", "--set", "waveform=piecewise",
                        "--set", "levels=1,-0.5", "--set", "durations=1,2", "--set", "A=3"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "A:" in p.stderr and "Traceback" not in p.stderr


def test_sort_with_a_piecewise_waveform():
    rect = Study.from_inputs(CELLS, "21 um", "4.8 mm/s", A=4.0, time="250 s")
    pw = Study.from_inputs(CELLS, "21 um", "4.8 mm/s", levels=[1.0, -0.25], durations=[1.0, 4.0], time="250 s")
    assert pw.period_over_T1 == rect.period_over_T1 == 5.0
    r1, _ = regimes(rect)
    r2, _ = regimes(pw)
    for a, b in zip(r1, r2):
        assert (a.C1, a.C2, a.T1_over_tR) == pytest.approx((b.C1, b.C2, b.T1_over_tR), rel=1e-15)
    pts = simulation_points(r2, "stokes")
    cfg = RunConfig.from_flat("rbc_stokes", pts[0].kwargs["values"])
    assert cfg.flow.waveform == "piecewise" and cfg.flow.levels == (1.0, -0.25)
    ref = RunConfig.from_flat("rbc_stokes", simulation_points(r1, "stokes")[0].kwargs["values"])
    assert cfg.flow.make_waveform().sections() == ref.flow.make_waveform().sections()
    with pytest.raises(ParameterError, match="^A"):
        Study.from_inputs(CELLS, "21 um", "4.8 mm/s", A=3.0, levels=[1.0, -0.25], durations=[1.0, 4.0], time="1 s")
    from softprop.config import resolve_rbc_lbm as resolve

    lat = resolve(simulation_points(r2, "lbm")[0].kwargs["values"])
    assert lat.waveform == "piecewise" and lat.levels == (1.0, -0.25) and lat.durations == (1.0, 4.0)


def test_sort_with_a_measured_trace_in_si(tmp_path):
    f = tmp_path / "pump.csv"
    f.write_text("# a pump trace\nt [ms], u [mm/s]\n0, 0\n5, 4.8\n45, 4.8\n50, -1.08\n245, -1.08\n250, 0\n")
    job = SortJob.from_inputs({"sort": {"cells": CELLS, "height": "21 um", "table": str(f), "time": "250 s"}}, {}, {})
    st = job.study
    assert st.u1_mps == pytest.approx(4.8e-3) and st.T1_s == pytest.approx(0.25)
    assert st.waveform == "table" and st.table_t[-1] == pytest.approx(1.0) and max(st.table_u) == 1.0
    assert st.backward_level == pytest.approx(0.225)
    with pytest.raises(ParameterError, match="^u1"):
        SortJob.from_inputs({"sort": {"cells": CELLS, "height": "21 um", "table": str(f), "u1": "1 mm/s",
                                      "time": "1 s"}}, {}, {})
    regs, T1 = regimes(st)
    assert T1 == pytest.approx(0.25) and all(math.isfinite(r.C1) for r in regs)
    json.dumps(st.shape)


def test_a_trace_named_in_a_config_is_found_beside_it(tmp_path, monkeypatch):
    (tmp_path / "rel.csv").write_text("t/T1, u/u1\n0, 0\n0.2, 1\n0.4, 1\n0.6, -0.25\n1.9, -0.25\n2.3, 0\n")
    (tmp_path / "w.toml").write_text('[flow]\ntable = "rel.csv"\n')
    monkeypatch.chdir(tmp_path.parent)
    cfg = RunConfig.from_flat("minimal", load_toml(tmp_path / "w.toml", "minimal"))
    assert cfg.flow.waveform == "table" and cfg.flow.table_u[1] == 1.0
    (tmp_path / "s.toml").write_text('[sort]\ncells = ["a:d0=8um,kS=7uN/m"]\nheight = "21 um"\nu1 = "4 mm/s"\n'
                                     'table = "rel.csv"\ntime = "10 s"\n')
    from softprop.config import read_toml

    job = SortJob.from_inputs(read_toml(tmp_path / "s.toml"), {}, {}, base_dir=tmp_path)
    assert job.study.waveform == "table"


def test_sort_drift_of_a_piecewise_waveform_is_the_step_over_its_period():
    """plan() with simulation results handed in: drift = step / period, for a four-level waveform."""
    from softprop.apps.sorting import plan

    levels, durations = [1.0, -0.25, 0.5, -0.125], [1.0, 4.0, 1.0, 4.0]
    st = Study.from_inputs(CELLS, "21 um", "4.8 mm/s", levels=levels, durations=durations, T1="50 ms",
                           time="100 s")
    regs, T1_s = regimes(st)
    fake = []
    for i, r in enumerate(regs):
        v = simulation_points([r], "stokes")[0].kwargs["values"]
        d0 = 18.0
        fake.append({"dx_over_d0": 0.1 * (i + 1), "d0": d0, "chi": r.chi, "T1_over_tR": r.T1_over_tR,
                     "dx": [0.1 * (i + 1) * d0], "params": {"u1": v["u1"], "T1": v["T1"], "A": None}})
    p = plan(st, results=fake)
    T = 10 * 0.05
    assert p.period_s == pytest.approx(T)
    for i, c in enumerate(p.cells):
        assert c["drift_m_per_s"] == pytest.approx(0.1 * (i + 1) * 8e-6 / T, rel=1e-9)
        assert c["step_per_period_over_d0"] == pytest.approx(0.1 * (i + 1), rel=1e-9)
    assert p.as_dict()["inputs"]["waveform"] == "piecewise" and p.as_dict()["inputs"]["levels"] == levels
