"""The walled tables of the docs (docs/walled-tables.md) are generated from the packaged study table by
scripts/walled_tables.py: the shipped page is the script's output, so a row added to the table (or a change of the
protocol) without regenerating the page fails here."""
from __future__ import annotations

import json
import math
from pathlib import Path

from tests.scripts import load_script

ROOT = Path(__file__).resolve().parents[2]


def _script():
    return load_script("walled_tables")


def test_the_shipped_page_is_the_scripts_output():
    assert _script().main(["--check"]) == 0, "docs/walled-tables.md is stale: run python scripts/walled_tables.py"


def test_a_changed_row_makes_the_page_stale_and_moves_its_numbers():
    mod = _script()
    table = json.loads((ROOT / "src" / "softprop" / "data" / "walled_study.json").read_text())
    row = table["rows"]["slit_r45_C03_48"]
    before = mod.page(table)
    row["dx_over_d0"] = [v + 0.01 for v in row["dx_over_d0"]]
    after = mod.page(table)
    assert after != before
    # every window of the row moves by the shift: the page is computed, not typed
    line = next(ln for ln in after.splitlines() if ln.startswith("| 4.5 | 0.375 | 0.58 | `slit_r45_C03_48`"))
    assert "+0.0233 ± 0.0012" in line and "+0.0339 ± 0.0003" in line


def test_series_verdict_reads_the_differences():
    mod = _script()
    rows = [{"engine": "slit", "C1": 0.03, "nodes": 642, "kernel": "peskin4", "A": 4.0, "chi": 0.375,
             "T1_over_tR": 87.0, "case": f"slit_r{r}_C03", "r0": r, "edge_dx": 0.1 * r, "periods": 12,
             "paper": 0.0, "window": (v, 0.0), "last": {"mean": v, "sem": 0.0, "settled": True}}
            for r, v in ((3.0, 0.010), (4.5, 0.014), (6.75, 0.016), (9.0, 0.017))]
    text = "\n".join(mod.resolution(rows))
    assert "in the asymptotic range" in text and "**not**" not in text
    rows[2]["window"] = (0.010, 0.0)
    assert "**not** shrinking" in "\n".join(mod.resolution(rows))


def test_doc_blocks_are_computed_from_the_rows_they_name():
    mod = _script()
    table = json.loads((ROOT / "src" / "softprop" / "data" / "walled_study.json").read_text())
    text = ("x\n<!-- walled-steps slit_r45_C03_48@25-26 -->\nstale\n<!-- /walled-steps slit_r45_C03_48@25-26 -->\n"
            "<!-- walled-summary slit_r45_C03_48 -->\n<!-- /walled-summary slit_r45_C03_48 -->\ny")
    before = mod.fill_blocks(text, mod.described(table))
    assert "stale" not in before and before.startswith("x\n") and before.endswith("\ny")
    steps = [f"{v:+.4f}" for v in table["rows"]["slit_r45_C03_48"]["dx_over_d0"][24:26]]
    assert f"| 25-26 | slit | 4.5 | 642 | {steps[0]} | {steps[1]} |" in before
    table["rows"]["slit_r45_C03_48"]["dx_over_d0"][24] += 0.01
    after = mod.fill_blocks(text, mod.described(table))
    assert after != before and mod.fill_blocks(after, mod.described(table)) == after  # idempotent


def test_a_block_naming_a_missing_row_is_refused():
    mod = _script()
    table = json.loads((ROOT / "src" / "softprop" / "data" / "walled_study.json").read_text())
    text = "<!-- walled-summary no_such_row -->\n<!-- /walled-summary no_such_row -->"
    try:
        mod.fill_blocks(text, mod.described(table))
    except SystemExit as e:
        assert "no_such_row" in str(e)
    else:
        raise AssertionError("a block naming a missing row was filled")


def test_the_twin_fit_reads_an_exponential_growth_and_a_plateau(tmp_path):
    """shape_fit on two synthetic run states: a shape difference held at 1e-9 d0 and then multiplied by e every
    100 t_R is read as that rate (and as 4.35 e-foldings per period of 435 t_R); a difference that stays at its
    plateau is no growth, and the classification says so."""
    import numpy as np

    mod = _script()
    row = {"r0": 4.5, "T1": 870.0, "T1_over_tR": 87.0, "A": 4.0}  # t_R = 10 time units, period = 435 t_R
    t = np.linspace(0.0, 8 * 4350.0, 161)
    base = np.random.default_rng(0).standard_normal((t.size, 3, 42))
    onset = 2 * 4350.0
    amp = 9.0 * 1e-9 * np.exp(np.clip(t - onset, 0.0, None) / (100.0 * 10.0))  # d0 = 9: 1e-9 d0 at the plateau
    for name, grow in (("grows", True), ("flat", False)):
        twin = base.copy()
        twin[:, 0, 0] += np.where(grow, amp, 9e-9)
        for case, x in ((f"{name}_a", base), (f"{name}_b", twin)):
            (tmp_path / case).mkdir()
            np.savez(tmp_path / case / "checkpoint.npz", snap_t=t, snap_x=x)
    f = mod.shape_fit("grows_a", "grows_b", row, tmp_path)
    # it leaves the plateau where it passes ten times it: ln(10) e-folding times after the onset
    assert f["grows"] and abs(f["rate_tR"] - 1e-2) < 1e-4
    assert abs(f["onset"] - (2.0 + math.log(10.0) * 100.0 / 435.0)) < 0.06
    assert abs(f["period_tR"] * f["rate_tR"] - 4.35) < 0.05
    flat = mod.shape_fit("flat_a", "flat_b", row, tmp_path)
    assert not flat["grows"] and abs(flat["max"] - 1e-9 * 41 / 42) < 1e-12  # about the centroid: 41/42 of it
    assert mod.shape_fit("grows_a", "missing", row, tmp_path) is None


def test_an_orbit_search_classes_a_point_without_a_twin():
    """The class reads the search: no orbit, an orbit with multipliers resolved inside or outside the circle, or a
    leading Ritz value within three of its bounds of the circle (unresolved)."""
    mod = _script()
    settled = {"last": {"settled": True}}

    def orbit(converged=True, m=None, bound=None, stable=None):
        return {"converged": converged, "stable": stable,
                "multipliers": [] if m is None else [{"abs": m, "phase": 0.0}],
                "multiplier_bounds": None if bound is None else [bound]}

    assert mod.orbit_class(orbit(converged=False), settled).startswith("undecided")
    assert "stability not computed" in mod.orbit_class(orbit(), settled)
    assert "the settled run lies on it" in mod.orbit_class(orbit(), settled)
    assert "has not settled" in mod.orbit_class(orbit(), {"last": {"settled": False}})
    assert "unresolved" in mod.orbit_class(orbit(m=1.006, bound=3.4e-3, stable=False), settled)
    assert "stable (leading multiplier 0.9500)" in mod.orbit_class(orbit(m=0.95, bound=1e-3, stable=True), settled)
    assert "unstable" in mod.orbit_class(orbit(m=1.05, bound=1e-3, stable=False), settled)
    # converged multipliers (ARPACK: no bounds) are read as they are
    assert "unstable (leading multiplier 1.0060)" in mod.orbit_class(orbit(m=1.006, stable=False), settled)
    # a closed Krylov space (bounds ~1e-50) is exact for the products, not for the map: the translation checks'
    # deviation from their exact multiplier 1 is the products' accuracy, and it decides the class when larger
    closed = {**orbit(m=1.0008, bound=1e-50, stable=False),
              "neutral": [{"axis": "x", "deviation": 1.1e-4}, {"axis": "z", "deviation": 3.9e-4}]}
    assert mod.multiplier_error(closed) == 3.9e-4
    assert "unresolved" in mod.orbit_class(closed, settled)
    closed["multipliers"][0]["abs"] = 1.006
    assert "unstable (leading multiplier 1.0060 ± 3.9e-04)" in mod.orbit_class(closed, settled)


def test_the_bim_rows_carry_their_mesh_floor():
    """A settled bim row's sem is round-off; its step's error is the mesh floor of the floor study: at 162 nodes
    the larger of the roll spread and the change to 642 nodes (both measured), at 642 the larger of its roll spread
    and its first-order error estimate from the change (the order assumed). The roll spread falls with the mesh (a discretisation floor, not an orientation dependence of the
    continuum cell), and the beside-table's ratio carries the floor as its error."""
    wt = _script()
    data = json.loads(wt.FLOOR_JSON.read_text())
    fl = wt.bim_mesh_floor()
    assert set(fl) == {162, 642}
    a, b = (data["cases"][k]["dx_over_d0"][-1] for k in ("inv_bim_base", "inv_bim_base_m642"))
    assert fl[162]["refine"] == abs(b - a) / abs(a) and not fl[162]["assumed"]
    assert fl[642]["refine"] == abs(b - a) / abs(b) and fl[642]["assumed"]
    for n in fl:
        assert fl[n]["floor"] == max(fl[n]["roll"], fl[n]["refine"])
    assert fl[642]["roll"] < fl[162]["roll"] < fl[162]["floor"]
    # the roll at C1 = 0.015 scales with the step (its relative spread as at 0.03, its absolute one far smaller)
    if "inv_bim_base_C015" in data["cases"]:
        roll015 = fl[162]["roll_at"][0.015]
        assert roll015 == data["floor"]["invariance_bim_C015_spread_relative"][-1]
        assert 0.5 < roll015 / fl[162]["roll"] < 2.0
        assert data["floor"]["invariance_bim_C015_spread_over_d0"][-1] < 0.5 * data["floor"][
            "invariance_bim_spread_over_d0"][-1]
        assert wt.row_floor(fl[162], 0.015) == max(roll015, fl[162]["refine"])
    rows = [r for r in wt.bim_beside_slit(list(wt.described(wt.walled.load()).values())) if r.startswith("| `bim_")]
    assert rows and all(" ± " in r.rsplit("|", 2)[-2] for r in rows)
