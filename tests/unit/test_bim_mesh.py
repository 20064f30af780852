"""The mesh convergence of the bim engine at preset half's groups (benchmarks/bim_mesh.py; docs/bim.md "Mesh
convergence at preset half"): the order and Richardson arithmetic, the generated block, and the JSON's claims."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from benchmarks.bim_mesh import JSON, MARK, block, convergence

ROOT = Path(__file__).resolve().parents[2]


def test_convergence_recovers_a_known_order_and_limit():
    """q = 1 + 0.3 h^p on h = 1, 1/2, 1/4: the observed order is p and the Richardson value the limit."""
    for p in (1.0, 1.7, 2.0):
        c = convergence([1 + 0.3 * h ** p for h in (1.0, 0.5, 0.25)])
        assert c["order"] == pytest.approx(p, rel=1e-12)
        assert c["richardson"] == pytest.approx(1.0, abs=1e-12)
        assert c["error_finest"] == pytest.approx(0.3 * 0.25 ** p, rel=1e-9)
    # differences of opposite sign: no order claimed
    assert convergence([1.0, 1.1, 1.05])["order"] is None
    assert convergence([1.0, 1.1]) is None


def _data():
    if not JSON.exists():
        pytest.skip("benchmarks/data/bim_mesh_half.json not written yet")
    return json.loads(JSON.read_text())


def test_the_docs_block_is_the_benchmarks_json():
    data = _data()
    text = (ROOT / "docs" / "bim.md").read_text()
    i, j = text.index(f"<!-- {MARK} -->"), text.index(f"<!-- /{MARK} -->")
    assert text[i + len(f"<!-- {MARK} -->"):j].strip() == block(data).strip()


def test_the_meshes_keep_the_volume_and_agree_within_the_coarse_meshs_orientation_floor():
    """Every mesh ends the forward section on its start volume (the engine's restoration), and the forward v/u~ of
    162, 642 and 2562 nodes (measured 0.951700, 0.951604, 0.951730: not monotone, no order) spreads by less than
    turning the 162-node mesh by 90 degrees about the cell's axis moves it (benchmarks/data/floor.json,
    ``inv_bim_roll90`` against ``inv_bim_base``: 5.5e-4): at C1 = 0.03 and full T1 the mesh has converged v/u~ to
    its orientation floor, far below the immersed boundary's 3% difference from it."""
    rows = sorted(_data()["meshes"].values(), key=lambda r: r["nodes"])
    assert all(abs(r["volume_change"]) < 1e-10 for r in rows)
    assert all(0.9 < r["v_over_u"] < 1.0 and math.isfinite(r["dy_over_d0"]) for r in rows)
    floor = json.loads((ROOT / "benchmarks" / "data" / "floor.json").read_text())["cases"]
    if len(rows) < 3 or "inv_bim_roll90" not in floor:
        pytest.skip("the three meshes and the 162-node roll are not both measured yet")
    v = [r["v_over_u"] for r in rows]
    roll = abs(floor["inv_bim_roll90"]["v_over_u"][0] - floor["inv_bim_base"]["v_over_u"][0])
    assert max(v) - min(v) < roll
    # the 162-node row is the forward section of period 1 of the walled row bim_r45_C03_m162; the floor's rerun
    # of that row keeps the last period's (period 2's) sections: the forward v/u~ moves by 1.5e-6 between them
    assert rows[0]["v_over_u"] == pytest.approx(floor["inv_bim_base"]["v_over_u"][0], abs=1e-5)


def test_dy_spreads_over_the_meshes_by_less_than_the_mesh_roll_moves_it():
    """Dy/d0 at the forward end (measured 1.00062, 1.00232, 1.00147 at 162, 642, 2562 nodes: not monotone) is the
    extent of the nodes, which samples the surface where the nodes sit: the 90-degree roll of the mesh moves it
    (floor.json, period 2's forward end) by 1.0e-2 at 162 nodes and 4.8e-3 at 642, falling with the mesh. The
    meshes' spread lies below the 642-node roll's change, so the study resolves no mesh trend in Dy beyond the
    node sampling."""
    rows = sorted(_data()["meshes"].values(), key=lambda r: r["nodes"])
    floor = json.loads((ROOT / "benchmarks" / "data" / "floor.json").read_text())["cases"]
    need = ("inv_bim_base", "inv_bim_roll90", "inv_bim_base_m642", "inv_bim_roll90_m642")
    if len(rows) < 3 or any(k not in floor for k in need):
        pytest.skip("the three meshes and both mesh rolls are not measured yet")
    dy = [r["dy_over_d0"] for r in rows]
    assert all(0.95 < d < 1.1 for d in dy)
    roll162, roll642 = (abs(floor[r]["dy_over_d0"][0] - floor[b]["dy_over_d0"][0])
                        for b, r in (need[:2], need[2:]))
    assert roll642 < roll162
    assert max(dy) - min(dy) < roll642
