"""scripts/run_studies.py: which committed studies are finished, what a queue would run, and its refusals."""
from __future__ import annotations

import json

from tests.scripts import load_script


def test_a_case_is_finished_when_its_row_is_in_its_json(tmp_path, monkeypatch):
    rs = load_script("run_studies")
    monkeypatch.setattr(rs, "result_path", lambda case: tmp_path / f"walled_controls_{case}.json")
    assert not rs.finished("bim_r45_C03")
    (tmp_path / "walled_controls_bim_r45_C03.json").write_text("{")  # a torn write: not finished
    assert not rs.finished("bim_r45_C03")
    (tmp_path / "walled_controls_bim_r45_C03.json").write_text(json.dumps({"other": {}}))
    assert not rs.finished("bim_r45_C03")
    (tmp_path / "walled_controls_bim_r45_C03.json").write_text(json.dumps({"bim_r45_C03": {"dx_over_d0": [0.1]}}))
    assert rs.finished("bim_r45_C03")


def test_the_dry_run_lists_the_unfinished_cases_in_order(capsys):
    rs = load_script("run_studies")
    # bim_r45_C03_m162's row is committed (studies/walled_controls_bim_r45_C03_m162.json)
    assert rs.main(["bim_r45_C06", "bim_r45_C03_m162", "bim_r45_C015", "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("bim_r45_C03_m162: finished")
    assert [line.split()[-1] for line in out[1:]] == ["bim_r45_C06", "bim_r45_C015"]
    assert all("--keep" in line and "studies/walled_controls_" in line for line in out[1:])


def test_unknown_cases_and_no_jobs_are_refused(capsys):
    rs = load_script("run_studies")
    assert rs.main(["no_such_case"]) == 2
    assert "cases: not in" in capsys.readouterr().err
    assert rs.main(["bim_r45_C06", "--jobs", "0"]) == 2
    assert "--jobs: must be >= 1" in capsys.readouterr().err
