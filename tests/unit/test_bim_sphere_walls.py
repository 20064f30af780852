"""A rigid sphere translating on the mid-plane between the slit walls, by the slit single layer
(validation.translating_sphere_bim; benchmarks/bim_sphere_walls.py; docs/bim.md "The slit walls", the table of
K = 6 pi mu a U / F against Faxen's two-wall series).

Measured (2026-12-25): K at 162 / 642 / 2562 nodes 0.76223 / 0.75822 / 0.75719 (lambda = 0.25), mesh order ~2 at
every lambda; the extrapolated K 0.07%, 0.72%, 2.9% below Faxen's series at lambda = 0.25, 0.375, 0.5, the
difference growing like lambda^5 (the series' truncation after lambda^5, not a wall reflection it keeps).
"""
import json
from pathlib import Path

import pytest

import benchmarks.bim_sphere_walls as b
from softprop.apps.experiments.validation import translating_sphere_bim
from softprop.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]


def _data():
    if not b.JSON.exists():
        pytest.skip("benchmarks/data/bim_sphere_walls.json not written yet")
    return json.loads(b.JSON.read_text())


def test_the_docs_block_is_the_benchmarks_json():
    text = (ROOT / "docs" / "bim.md").read_text()
    i, j = text.index(f"<!-- {b.MARK} -->"), text.index(f"<!-- /{b.MARK} -->")
    assert text[i + len(f"<!-- {b.MARK} -->"):j].strip() == b.table(_data()).strip()


def test_the_json_is_the_methods_output_at_the_coarse_mesh():
    """The coarsest case of each lambda recomputed (2 s each): the JSON's K to GMRES's tolerance."""
    cases = _data()["cases"]
    for lam in b.LAMBDAS:
        name = b.case_name(lam, 2, 0.5)
        assert translating_sphere_bim(lam, 2, 0.5)["K"] == pytest.approx(cases[name]["K"], rel=1e-8)


def test_the_drag_converges_in_the_mesh_and_departs_from_faxen_as_its_truncation():
    """Per lambda: K converges at second order in the mesh (the free-space geometric order; observed ~2.0), the
    walls raise the drag (K well below the free-space 1), the grid's correction measured at 162 nodes carries to
    642 (within 1e-4). Against Faxen's series: within 0.3% at lambda = 0.25, where its O(lambda^6) truncation is
    small; the difference grows with lambda at an exponent above 4 between every pair (observed ~5), as the
    truncation of a series exact to lambda^5 does and as no error in a reflection it keeps (lambda to lambda^3)
    would. Lambda = 0.5 is thus not validated against a reference: the exact values (Ganatos et al. 1980) were
    not found."""
    rows = b.analyse(_data()["cases"])
    assert [r["lam"] for r in rows] == list(b.LAMBDAS)
    for r in rows:
        assert r["mesh_order"] is not None and 1.5 < r["mesh_order"] < 2.6, r
        assert all(k < 1.0 - 0.9 * r["lam"] for k in r["K_meshes"]), r
        if r["grid_correction_642"] is not None:
            assert abs(r["grid_correction_642"] - r["grid_correction"]) < 1e-4, r
    assert abs(rows[0]["difference"]) < 3e-3, rows[0]
    assert all(r["growth_exponent"] > 4.0 for r in rows[1:]), rows
    assert all(r["difference"] < 0 for r in rows)


def test_bad_input_names_its_parameter():
    for kw, name in (({"lam": 0.9}, "lam"), ({"box_over_W": 2.0}, "box_over_W"), ({"alpha_dx": 1.5}, "alpha_dx")):
        with pytest.raises(ParameterError, match=name):
            translating_sphere_bim(**kw)
