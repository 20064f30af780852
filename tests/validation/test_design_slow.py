"""softprop design end to end (quick settings), its resume after a kill, and the capsule row of the theory table.

Slow: a quick design is ~4 min on 2 cores (two RBC runs for the paper's waveform, two for the best one).
"""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from softprop.config import RunConfig, load_toml, read_toml
from softprop.apps.quasistatic import theory_check
from softprop.apps.sorting import SortJob

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "design_sickle.toml"

pytestmark = pytest.mark.slow


def design_cmd(out: Path) -> list[str]:
    return [sys.executable, "-m", "softprop", "design", "--config", str(EXAMPLE), "--quick", "--out", str(out),
            "--json", "--workers", "2"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("design") / "a"
    t0 = time.perf_counter()
    p = subprocess.run(design_cmd(out), capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr[-2000:]
    return out, json.loads(p.stdout), time.perf_counter() - t0


def test_quick_design_reports_best_paper_and_ratio(reference):
    out, res, wall = reference
    for key in ("best", "predicted", "verified", "paper", "ratio_verified"):
        assert key in res
    best, paper = res["verified"]["rate_m_per_s"], res["paper"]["verified"]["rate_m_per_s"]
    assert best > 0 and paper > 0 and math.isfinite(res["ratio_verified"])
    assert res["ratio_verified"] == pytest.approx(best / paper, rel=1e-12)
    assert res["ratio_verified"] >= 1.0  # the best verified trial is at least the paper's (it is one of them)
    # the constraints hold for the best waveform
    cap = res["constraints"]
    assert res["best"]["wall_shear_Pa"] <= cap["max_wall_shear_Pa"] * (1 + 1e-9)
    assert min(res["best"]["section_s"]) >= cap["min_section_s_effective"] * (1 - 1e-9)
    assert res["best"]["frequency_Hz"] <= cap["max_frequency_Hz"] * (1 + 1e-9)
    assert res["best"]["stroke_m"] <= cap["channel_length_m"] * (1 + 1e-9)
    # the outputs load: the run config and the sorting study
    cfg = RunConfig.from_flat("rbc_stokes", load_toml(out / "best_waveform.toml", "rbc_stokes"))
    assert list(cfg.flow.levels) == res["best"]["levels"]
    job = SortJob.from_inputs(read_toml(out / "sort.toml"), {}, {})
    assert job.study.levels == tuple(res["best"]["levels"])
    for f in ("waveform.png", "pareto.png", "design.db", "design.json"):
        assert (out / f).stat().st_size > 0
    print(f"quick design: {wall:.0f} s, ratio {res['ratio_verified']:.3g}")


def test_design_resumes_after_a_kill_to_the_same_answer(reference, tmp_path):
    _, ref, _ = reference
    out = tmp_path / "b"
    proc = subprocess.Popen(design_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    # kill once the paper's two runs are cached (6 steady points + 2), i.e. in the middle of the verification
    deadline = time.time() + 900
    while time.time() < deadline and proc.poll() is None:
        if len(list((out / "cache").glob("*.json"))) >= 8:
            break
        time.sleep(2)
    assert proc.poll() is None, "the design finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "design.json").exists()
    p = subprocess.run(design_cmd(out), capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(p.stdout)
    assert res["best"]["levels"] == ref["best"]["levels"] and res["best"]["section_s"] == ref["best"]["section_s"]
    def physics(d):  # everything but the wall time of the runs
        return {k: v for k, v in d.items() if k != "sim_wall_s"}

    assert physics(res["verified"]) == physics(ref["verified"])
    assert physics(res["paper"]["verified"]) == physics(ref["paper"]["verified"])
    assert res["paper"]["predicted"] == ref["paper"]["predicted"]
    assert res["ratio_verified"] == ref["ratio_verified"]
    assert res["shape_lag_tau_over_tR"] == ref["shape_lag_tau_over_tR"]


def test_capsule_theory_error_falls_with_T_and_the_lag_model_predicts_it():
    """The docs/design.md capsule row: C1 = 0.49, A = 2, 162 nodes."""
    res = theory_check("capsule", {"u1": 0.445302, "periods": 3}, (10.0, 30.0, 100.0))
    rows = res["rows"]
    errs = [abs(r["rel_error"]) for r in rows]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.25
    assert all(r["direct_dx_over_d0"] < 0 and r["predicted_dx_over_d0"] < 0 for r in rows)  # g falls with C
    assert abs(rows[1]["lagged_dx_over_d0"] / rows[1]["direct_dx_over_d0"] - 1) < 0.06
    assert 5 < res["lag_tau_over_tR"] < 15
    assert max(res["steady_settle"]) < 1e-6


def test_design_verifies_in_the_walled_lattice(tmp_path):
    """method = lbm: the verification runs the walled channel (a small box, coarse mesh, short sections)."""
    from softprop.apps.design import DesignJob, design

    tiny = {"cells": ["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"], "height": "21 um",
            "max_wall_shear": "1 Pa", "min_section_tR": 2, "paper_T1": "2 ms", "curve_points": 3, "steady_tR": 5,
            "sections": 2, "channel_length": "1 mm", "method": "lbm"}
    job = DesignJob.from_inputs({"design": tiny, "sim": {"Sx": 16, "Sz": 16, "subdivisions": 1}}, quick=True)
    res = design(job, tmp_path, workers=2)
    assert {t["role"] for t in res["trials"]} == {"paper", "lag-corrected optimum"}
    recs = [json.loads(p.read_text()) for p in (tmp_path / "cache").glob("*.json")]
    lattice = [r for r in recs if r["fn"].endswith("rbc_lbm_row")]
    assert len(lattice) == 4 and all(r["status"] == "ok" for r in lattice)
    assert all(r["result"]["method"] == "lbm" for r in lattice)
    assert math.isfinite(res["ratio_verified"]) and res["ratio_verified"] >= 1.0
