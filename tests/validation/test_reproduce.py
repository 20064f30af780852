"""The main job end to end (slow: ~25 min on 2 cores): every figure assembles, no point fails, and the claims that
the quick presets reproduce stay reproduced."""
import json

import pytest
from typer.testing import CliRunner

from softprop.cli import app


@pytest.mark.slow
def test_reproduce_quick_end_to_end(tmp_path):
    r = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "report.json").read_text())
    assert set(rep["figures"]) == {"fig1", "fig2", "fig3", "fig4", "fig5", "fig5u", "figS1", "sickle",
                                   "walled"}
    for name, e in rep["figures"].items():
        assert not e.get("error") and not e["failed_points"], name
    agrees = {(n, c["claim"]): c["agrees"] for n, e in rep["figures"].items() for c in e["checks"]}
    # reproduced in the 2026-12-13 run (docs/deviations.md); a regression here is a change in the physics
    for n, claim in [("fig1", "RBC: Delta x > 0 at A = 4 (Fig. 1c/d)"),
                     ("fig4", "minimal: A = 1 (symmetric flow) gives no net step"),
                     ("fig4", "ring: A = 1 (symmetric flow) gives no net step"),
                     ("fig4", "capsule: A = 1 (symmetric flow) gives no net step"),
                     ("fig5u", "RBC in unbounded flow: Delta x > 0, growing with C1 (the paper's mechanism)"),
                     ("sickle", "healthy RBCs progress further than sickle-cell RBCs (unbounded Stokesian RBC at "
                                "each cell's T1/t_R)")]:
        assert agrees[(n, claim)] is True, (n, claim)
    again = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(tmp_path)])
    assert again.exit_code == 0 and json.loads((tmp_path / "report.json").read_text())["computed"] == 0
