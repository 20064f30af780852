"""A cached RBC point of another waveform is never read as a rectangular-pulse point (issue 30, item 2b).

Consumers of cached rows by content: :func:`softprop.apps.sorting.tables_from_records` on cache records (``softprop
sort --sweep``, through :meth:`PointCache.records`) and on bare results (the sickle figure's lattice points).
"""
import json

import pytest

from softprop.apps.sorting import RECTANGULAR, Study, record_waveform, regimes, tables_from_records
from softprop.core.sweep import CACHE_SCHEMA

CELL = ["--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time", "250s"]


def result(C1, q_like, A=4.0, chi=0.38, method="stokes", **wave):
    """An RBC row: dx_over_d0 chosen so that q = dx / (u1 T1) = q_like (d0 = 1, u1 = T1 = 1)."""
    params = {"u1": 1.0, "T1": 1.0, "A": A, "w": 3.0, "subdivisions": 2, **wave}
    return {"dx_over_d0": q_like, "d0": 1.0, "chi": chi, "C1": C1, "T1_over_tR": 50.0, "method": method,
            "params": params}


def record(res, key, flow=None):
    """A cache record around ``res``; ``flow`` the resolved flow of the point (the record's own params)."""
    env = {"model": "rbc_stokes", "flow": flow} if flow is not None else {"model": "rbc_stokes"}
    return {"schema": CACHE_SCHEMA, "key": key, "status": "ok", "fn": "softprop.core.points:rbc_stokes_row",
            "params": env, "result": res}


RECT = {"waveform": "rectangular", "tau_s": 0.0, "u2": None, "levels": None, "durations": None}
PIECEWISE = {"waveform": "piecewise", "tau_s": 0.0, "u2": None, "levels": [1.0, -0.25], "durations": [1.0, 4.0]}


def others(C1):
    """Rows of other waveforms (and one that does not say), each at the same (chi, A, C1) with a wrong q."""
    return [
        record(result(C1, 9.0, **PIECEWISE), "pw-new"),                              # new row: waveform in params
        record(result(C1, 9.0), "pw-old", flow=PIECEWISE),                           # old row: the record says
        record(result(C1, 9.0, **{**RECT, "waveform": "smoothed", "tau_s": 0.01}), "smoothed"),
        record(result(C1, 9.0, **{**RECT, "u2": -0.5, "allow_net_flow": True}), "net-flow"),
        record(result(C1, 9.0, **{**RECT, "waveform": "table"}), "table"),
        result(C1, 9.0),                                                             # bare old result: unknown
        result(C1, 9.0, method="lbm", waveform="piecewise", levels=[1, -0.25], durations=[1, 4]),  # lattice row
    ]


def test_record_waveform_reads_the_row_then_the_record():
    assert record_waveform(record(result(0.1, 0.0, **PIECEWISE), "k"))["levels"] == (1.0, -0.25)
    assert record_waveform(record(result(0.1, 0.0), "k", flow=RECT)) == RECTANGULAR
    assert record_waveform(result(0.1, 0.0)) is None  # says nothing: never taken for rectangular


@pytest.mark.parametrize("method", ["stokes", "lbm"])
def test_tables_use_only_rectangular_points(method):
    good = [record(result(0.1, 0.01, method=method, **RECT), "r1"),
            record(result(0.3, 0.03, method=method), "r2", flow=RECT)]  # an old row the record vouches for
    bad = [r if "result" not in r else {**r, "result": {**r["result"], "method": method}} for r in others(0.2)]
    bad = [r if "result" in r else {**r, "method": method} for r in bad]
    tables = tables_from_records(good + bad, method)
    assert len(tables) == 1
    assert tables[0].C1 == (0.1, 0.3) and tables[0].q == pytest.approx((0.01, 0.03))
    assert tables_from_records(bad, method) == []
    # asked for the piecewise waveform, only its rows are used
    pw = tables_from_records(bad, method, waveform=PIECEWISE)
    assert len(pw) == 1 and pw[0].C1 == (0.2,) and pw[0].q == pytest.approx((9.0,))


def test_bare_results_of_another_waveform_are_not_used():
    """The sickle figure passes lattice results (no record around them): the row's own params decide."""
    rect = result(0.1, 0.01, method="lbm", **RECT)
    pw = result(0.2, 9.0, method="lbm", **PIECEWISE)
    tables = tables_from_records([rect, pw], "lbm")
    assert len(tables) == 1 and tables[0].C1 == (0.1,)


def _write(folder, recs):
    for i, r in enumerate(recs):
        if "result" not in r:
            continue
        key = f"k{i:03d}"
        (folder / f"{key}.json").write_text(json.dumps({**r, "key": key}))


def test_sort_sweep_never_interpolates_from_another_waveform(tmp_path):
    from typer.testing import CliRunner

    from softprop.cli import app

    reg = regimes(Study.from_inputs(cells=["a:d0=8um,kS=7uN/m"], height="21um", u1="4.8mm/s", time="250s"))[0][0]
    only_others = tmp_path / "others"
    only_others.mkdir()
    _write(only_others, [{**r, "result": {**r["result"], "A": reg.A, "chi": reg.chi}} for r in others(reg.C1)
                         if "result" in r])
    r = CliRunner().invoke(app, ["sort", *CELL, "--method", "stokes", "--sweep", str(only_others), "--json"])
    assert r.exit_code == 2, r.output
    assert "no finished RBC points" in r.output.strip().splitlines()[-1]

    mixed = tmp_path / "mixed"
    mixed.mkdir()
    rect = [record(result(reg.C1 * f, 0.02, A=reg.A, chi=reg.chi, **RECT), "") for f in (0.5, 1.0, 1.5)]
    wrong = [record(result(reg.C1 * f, 9.0, A=reg.A, chi=reg.chi, **PIECEWISE), "") for f in (0.5, 1.0, 1.5)]
    _write(mixed, rect + wrong)
    r = CliRunner().invoke(app, ["sort", *CELL, "--method", "stokes", "--sweep", str(mixed), "--json"])
    assert r.exit_code == 0, r.output
    cells = json.loads(r.output[r.output.index("{"):])["cells"]
    assert cells[0]["q"] == pytest.approx(0.02)


def test_a_stokes_row_names_its_waveform():
    """rbc_stokes_row stores waveform_params(cfg.flow) in its params: the piecewise shape is in the row."""
    from softprop.config import RunConfig
    from softprop.core.points import waveform_params

    flow = RunConfig.from_flat("rbc_stokes", {"waveform": "piecewise", "levels": [1, -0.25],
                                              "durations": [1, 4]}).flow
    p = waveform_params(flow)
    assert p["waveform"] == "piecewise" and p["levels"] == [1.0, -0.25] and p["durations"] == [1.0, 4.0]
    assert record_waveform({"params": {**p, "u1": 1, "T1": 1, "A": 2}}) != RECTANGULAR


def test_points_a_step_apart_in_T1_share_a_table_and_another_T1_does_not():
    """A run set by its groups rounds T1 to whole lattice steps, so its T1/t_R differs from point to point by
    ~1e-4 (86.911, 86.921 for the half preset's C1 = 0.03, 0.06): those points make one table; a point at twice
    the T1/t_R makes its own."""
    rows = [dict(result(c, q, method="slit", **RECT), T1_over_tR=t)
            for c, q, t in ((0.03, 0.003, 86.911), (0.06, 0.004, 86.921), (0.12, 0.005, 86.916), (0.06, 0.009, 174.0))]
    tables = tables_from_records(rows, "slit")
    assert [t.C1 for t in tables] == [(0.03, 0.06, 0.12), (0.06,)]
    assert tables[0].T1_over_tR == pytest.approx(86.916, abs=1e-3) and tables[1].T1_over_tR == 174.0
