"""A whole design on tiny settings (short sections, a coarse curve, in-process): files, the optuna study, a rerun
that reads everything back, and the CLI's one-line errors. The physics-sized run is the slow test."""
import json
import math
import subprocess
import sys

import optuna
import pytest

from softprop.apps.design import DesignJob, design

TINY = {"cells": ["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"], "height": "21 um",
        "max_wall_shear": "1 Pa", "min_section_tR": 2, "paper_T1": "2 ms", "curve_points": 3, "steady_tR": 5,
        "sections": 2, "channel_length": "1 mm"}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    job = DesignJob.from_inputs({"design": TINY, "sim": {"subdivisions": 1}}, quick=True)
    log: list[str] = []
    res = design(job, out, workers=1, log=log.append)
    res["_log"] = log
    return job, out, res


def test_progress_a_line_per_simulation_with_the_time_left(tiny):
    """After "g(C) curves ready" every verification run leaves a line (issue 37, item 2)."""
    log = tiny[2]["_log"]
    assert log[0].startswith("g(C) curves: 3 steady runs")
    i = next(i for i, ln in enumerate(log) if ln.startswith("g(C) curves ready"))
    after = log[i + 1:]
    assert any(ln.startswith("verifying: 2 point(s)") for ln in after)
    runs = [ln for ln in after if ln.startswith("[")]
    assert [ln.split("]")[0] for ln in runs] == ["[1/2", "[2/2"] * 2  # the paper's pair, the lag-corrected pair
    assert all("elapsed" in ln and ("left" in ln or ln.endswith("done")) for ln in runs)


def test_tiny_design_writes_everything(tiny):
    job, out, res = tiny
    res = {k: v for k, v in res.items() if k != "_log"}
    for key in ("best", "predicted", "verified", "paper", "ratio_verified", "trials", "pareto", "curves"):
        assert key in res
    assert res["ratio_verified"] == pytest.approx(res["verified"]["rate_m_per_s"]
                                                  / res["paper"]["verified"]["rate_m_per_s"], rel=1e-12)
    assert {t["role"] for t in res["trials"]} == {"paper", "lag-corrected optimum"}
    # the paper's waveform under the same constraints: T1 = 2 ms respects 2 t_R of the softer cell (1.14 ms)
    assert res["paper"]["waveform"]["T_s_s"] == pytest.approx(2e-3)
    # the shape lag is calibrated so that the lag model reproduces each cell's paper run, where a lag can
    for n, lam in res["shape_lag_tau_over_tR"].items():
        pred, ver = res["paper"]["predicted"]["drift_m_per_s"][n], res["paper"]["verified"]["drift_m_per_s"][n]
        if lam is None or math.isnan(lam):  # (null in the JSON) no lag reproduces the run: the notes say so
            assert any(n in note and "no shape lag" in note for note in res["notes"])
        else:
            assert pred == pytest.approx(ver, rel=1e-6)
    for f in ("design.json", "design.db", "best_waveform.toml", "sort.toml", "waveform.png", "pareto.png"):
        assert (out / f).stat().st_size > 0
    assert json.loads((out / "design.json").read_text())["ratio_verified"] == res["ratio_verified"]
    study = optuna.load_study(study_name=res["optuna"]["study"], storage=res["optuna"]["storage"])
    assert len([t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]) == 2


def test_rerun_reads_the_study_and_cache_back(tiny):
    job, out, res = tiny
    n_cache = len(list((out / "cache").glob("*.json")))
    again = design(job, out, workers=1)
    assert len(list((out / "cache").glob("*.json"))) == n_cache
    for key in ("best", "verified", "paper", "ratio_verified", "shape_lag_tau_over_tR"):
        assert again[key] == res[key]
    study = optuna.load_study(study_name=res["optuna"]["study"], storage=res["optuna"]["storage"])
    assert len(study.trials) == 2


@pytest.mark.parametrize("args,param", [
    (["--set", "max_wall_shear=2 m"], "max_wall_shear"),
    (["--set", "objective=fast"], "objective"),
    (["--set", "colour=1"], "colour"),
])
def test_cli_errors_are_one_line(tmp_path, args, param):
    cfg = tmp_path / "d.toml"
    cfg.write_text('[design]\ncells = ["a:d0=8um,kS=7uN/m", "b:d0=8um,kS=10uN/m"]\nheight = "21 um"\n'
                   'max_wall_shear = "1 Pa"\n')
    p = subprocess.run([sys.executable, "-m", "softprop", "design", "--config", str(cfg), "--out",
                        str(tmp_path / "o"), *args], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.startswith(f"softprop: error: {param}") and p.stderr.count("\n") == 1
