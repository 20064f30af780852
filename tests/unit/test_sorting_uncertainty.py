"""softprop sort: every answer carries its uncertainty and basis, and warns (issue 37, item 1).

Fast: the plans are made from given step values through the public :func:`softprop.apps.sorting.plan` (``results``),
or from cached points (``tables``); the CLI tests run the Stokesian RBC on the 42-node mesh for one or two periods.
"""
import json
import math
import re

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.io.summary import to_json
from softprop.progress import PointLines
from softprop.apps.sorting import (PAPER_EXAMPLE, SETTLE_RTOL, Study, Table, format_table, paper_example_cells, plan,
                              regimes, settling)

#: the paper's progress after 250 s as q = progress (1 + A) / (u1 250 s)
Q_PAPER = {"healthy": 3.6e-3 * 5 / (4.8e-3 * 250), "sickle": 1.3e-3 * 5 / (4.8e-3 * 250)}


def result(q_steps, reg, method="stokes", subdivisions=2):
    """A simulation result with the given per-period q (u1 = T1 = d0 = 1: the step is q)."""
    return {"params": {"u1": 1.0, "T1": 1.0, "A": 4.0, "subdivisions": subdivisions}, "d0": 1.0,
            "dx_over_d0": q_steps[-1], "dx": list(q_steps), "chi": reg.chi, "T1_over_tR": reg.T1_over_tR,
            "method": method, "wall_s": 1.0}


def paper_plan(healthy, sickle, method="stokes", **study):
    st = Study.from_inputs(**{**PAPER_EXAMPLE, **study})
    regs, _ = regimes(st)
    return plan(st, results=[result(healthy, regs[0], method), result(sickle, regs[1], method)], method=method)


def test_settling_measures_the_last_two_periods():
    r = {"params": {"u1": 2.0, "T1": 0.5}, "dx": [0.3, 0.2, 0.1]}
    st = settling(r)
    assert st["periods"] == 3 and st["q_change"] == pytest.approx(0.1) and not st["settled"]
    st = settling({**r, "dx": [0.3, 0.2, 0.2 * (1 + 0.5 * SETTLE_RTOL)]})
    assert st["settled"] and st["reason"] is None
    one = settling({**r, "dx": [0.3]})
    assert one["q_change"] is None and not one["settled"] and "1 period" in one["reason"]


def test_json_fields_settled_uncertainty_basis_signed_separation_leader():
    p = paper_plan([0.02, Q_PAPER["healthy"], Q_PAPER["healthy"]], [0.01, Q_PAPER["sickle"], Q_PAPER["sickle"]])
    d = json.loads(to_json(p.as_dict()))
    for c in d["cells"]:
        assert c["settled"] is True and c["engine"] == "stokes" and c["mesh_nodes"] == 162 and c["periods"] == 3
        assert c["uncertainty"]["progress_m"] == 0.0 and c["uncertainty"]["q"] == 0.0
        assert c["basis"]["kind"] == "simulated (results given)" and c["basis"]["periods"] == 3
        assert c["basis"]["q_of"] == "the last period's step"
        assert c["progress_error_m"] == 0.0
    h, s = d["cells"]
    assert h["progress_m"] == pytest.approx(3.6e-3) and s["progress_m"] == pytest.approx(1.3e-3)
    (pair,) = d["pairs"]
    assert pair["leader"] == "healthy" and pair["separation_m"] == pytest.approx(2.3e-3)
    assert pair["separation_uncertainty_m"] == 0.0 and pair["order_resolved"] is True
    # the paper's answer, settled: no warning
    assert d["warnings"] == [] and not any("paper" in n for n in d["notes"])
    # the other way round: the separation changes sign, the leader stays healthy
    st = Study.from_inputs(**{**PAPER_EXAMPLE, "cells": PAPER_EXAMPLE["cells"][::-1]})
    regs, _ = regimes(st)
    p2 = plan(st, results=[result([Q_PAPER["sickle"]] * 2, regs[0]), result([Q_PAPER["healthy"]] * 2, regs[1])])
    (pair2,) = p2.pairs
    assert pair2["separation_m"] == pytest.approx(-2.3e-3) and pair2["leader"] == "healthy"
    assert "separation -2.3 mm" in format_table(p2) and p2.warnings == []


def test_warning_order_within_the_combined_uncertainty():
    # 2 % change over the last two periods each; the two drifts 1 % apart
    p = paper_plan([0.0102, 0.0100], [0.0101, 0.0099])
    (pair,) = p.pairs
    assert pair["order_resolved"] is False and pair["leader"] == "healthy"
    assert pair["separation_uncertainty_m"] == pytest.approx(sum(c["uncertainty"]["progress_m"] for c in p.cells))
    w = [x for x in p.warnings if "within the combined uncertainty" in x]
    assert len(w) == 1 and w[0] in p.notes and w[0] in p.as_dict()["notes"]
    assert f"warning: {w[0]}" in format_table(p).splitlines()


def test_warning_unsettled_walled_value():
    p = paper_plan([0.004, 0.002], [0.003, 0.001], method="slit")
    d = p.as_dict()
    assert all(c["settled"] is False and c["engine"] == "slit" for c in d["cells"])
    w = [x for x in d["warnings"] if "the walled value" in x and "not settled" in x]
    assert [x.split(":")[0] for x in w] == ["healthy", "sickle"]
    # a Stokesian unsettled step: its own warning, naming how to run more periods
    p2 = paper_plan([0.02, 0.015], [0.006, 0.005])
    assert any(x.startswith("healthy: the step has not settled") and "--sim periods=3" in x for x in p2.warnings)


def test_warning_paper_example_opposite_sign():
    p = paper_plan([0.0050, 0.0050], [0.0060, 0.0060])  # settled, sickle ahead
    (w,) = [x for x in p.warnings if "differs from the paper's example" in x]
    assert "the opposite order" in w and "3.6 mm" in w and "1.3 mm" in w and "docs/sorting.md" in w
    assert p.pairs[0]["leader"] == "sickle"


def test_warning_paper_example_beyond_the_uncertainty_and_within_it():
    # the order of the paper, but a tenth of its separation with a small +-
    small = paper_plan([0.0060, 0.0060 * (1 + 1e-3)], [0.0053, 0.0053])
    (w,) = [x for x in small.warnings if "differs from the paper's example" in x]
    assert "beyond the +-" in w
    # the paper's separation within a large +-: no paper warning (the order warning instead)
    wide = paper_plan([0.010, Q_PAPER["healthy"]], [0.0, Q_PAPER["sickle"]])
    assert not any("differs from the paper's example" in x for x in wide.warnings)
    assert any("within the combined uncertainty" in x for x in wide.warnings)


def test_paper_example_is_recognised_by_its_cells_not_their_names_or_period():
    st = Study.from_inputs(**{**PAPER_EXAMPLE, "cells": ["a:d0=8um,kS=7uN/m", "b:d0=8um,kS=10uN/m"],
                              "T1": "10 ms", "time": "100 s"})
    assert paper_example_cells(st) == {"a": "healthy", "b": "sickle"}
    assert paper_example_cells(Study.from_inputs(**{**PAPER_EXAMPLE, "u1": "4 mm/s"})) is None
    regs, _ = regimes(st)
    p = plan(st, results=[result([0.005] * 2, regs[0]), result([0.006] * 2, regs[1])])
    (w,) = [x for x in p.warnings if "differs from the paper's example" in x]
    assert "scaled from 250 s to 100 s" in w and "1.44 mm" in w  # 3.6 mm * 100/250


def test_one_period_no_nan_and_says_why():
    p = paper_plan([0.006], [0.005])
    text = format_table(p)
    assert not re.search(r"\bnan\b", text, re.I)
    c = p.as_dict()["cells"][0]
    assert c["uncertainty"]["progress_m"] is None and "1 period" in c["uncertainty_reason"]
    assert p.pairs[0]["separation_uncertainty_m"] is None and p.pairs[0]["order_resolved"] is None
    assert any("not checked against an uncertainty" in x for x in p.warnings)
    assert not re.search(r"\bNaN\b", to_json(p.as_dict()))  # strict JSON: null, not NaN


def test_interpolated_basis_and_settled_points():
    t = Table(0.38, 4.0, (0.05, 0.15, 0.25), (1e-4, 3e-4, 5e-4), 87.0, "slit", (0.0, 1e-7, 5e-5))
    p = plan(Study.from_inputs(**PAPER_EXAMPLE), tables=[t])
    h, s = p.as_dict()["cells"]
    assert h["basis"]["kind"] == "interpolated from a table" and h["basis"]["points_used"] == [0.15, 0.25]
    assert h["settled"] is False and s["settled"] is True  # 5e-5 is 10 % of q = 5e-4
    assert h["uncertainty"]["q"] == pytest.approx(5e-5, rel=1e-6)
    assert any(w.startswith("healthy: q is interpolated from cached points whose runs have not settled")
               for w in p.warnings)
    # a table without recorded changes: settling unknown, a note (not a warning)
    p2 = plan(Study.from_inputs(**PAPER_EXAMPLE), tables=[Table(0.38, 4.0, (0.05, 0.15, 0.25),
                                                                (1e-4, 3e-4, 5e-4), 87.0)])
    assert p2.cells[0]["basis"]["points_settled"] is None
    assert any("settling is unknown" in n for n in p2.notes)
    assert not any("settling is unknown" in w for w in p2.warnings)


def test_point_lines_one_line_per_point_with_elapsed_and_time_left():
    now = [0.0]
    out = []
    lines = PointLines(3, out.append, "sort", clock=lambda: now[0])
    lines.start()

    class P:
        def __init__(self, label):
            self.label, self.key = label, label

    lines(P("a"), {}, True)
    now[0] = 120.0
    lines(P("b"), {"status": "ok", "wall_s": 119.0}, False)
    now[0] = 250.0
    lines(P("c"), {"status": "ok", "wall_s": 130.0}, False)
    assert out[0].startswith("sort: 3 point(s)")
    assert out[1] == "[1/3] sort: a: cached; elapsed 0 s, time left not known yet"
    assert out[2] == "[2/3] sort: b: ok in 1.98 min; elapsed 2.0 min, about 2.0 min left".replace("1.98 min",
                                                                                                 "2.0 min")
    assert out[3] == "[3/3] sort: c: ok in 2.2 min; elapsed 4.2 min, done"


@pytest.fixture(scope="module")
def tiny_sort(tmp_path_factory):
    """The paper's cells on the 42-node mesh, 2 periods at T1 = 5 ms (seconds), run once as text (piped stderr)."""
    cache = tmp_path_factory.mktemp("cache")
    args = ["sort", "--cell", "healthy:d0=8um,kS=7uN/m", "--cell", "sickle:d0=8um,kS=10uN/m", "--height", "21um",
            "--u1", "4.8mm/s", "--A", "4", "--time", "250s", "--T1", "5ms", "--cache", str(cache), "--workers", "1",
            "--sim", "subdivisions=1", "--sim", "periods=2"]
    return args, CliRunner().invoke(app, args)


def test_sort_cli_progress_lines_on_stderr_when_piped(tiny_sort):
    args, r = tiny_sort
    assert r.exit_code == 0, r.output
    err = r.stderr.splitlines()
    assert err[0].startswith("sort: 2 point(s)")
    assert err[1].startswith("[1/2] sort: healthy C1=0.199 (Stokes): ok in ") and "left" in err[1]
    assert err[2].startswith("[2/2] sort: sickle C1=0.139 (Stokes): ok in ") and err[2].endswith("done")
    assert "[1/2]" not in r.stdout  # the report alone on stdout
    assert not re.search(r"\bnan\b", r.stdout) and "settled" in r.stdout
    assert any(ln.startswith("healthy vs sickle: separation ") for ln in r.stdout.splitlines())
    # the paper's example at a tenth of its period: not quasi-static, a warning that names the difference
    assert "warning: healthy vs sickle differs from the paper's example" in r.stdout


def test_sort_cli_json_fields(tiny_sort):
    args, _ = tiny_sort
    r = CliRunner().invoke(app, [*args, "--json"])  # cached
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert r.stderr == ""  # --json with a piped stderr: no progress lines
    for c in d["cells"]:
        assert isinstance(c["settled"], bool) and c["mesh_nodes"] == 42 and c["periods"] == 2
        assert c["basis"]["kind"] == "simulated here" and c["basis"]["engine"] == "stokes"
        assert c["uncertainty"]["progress_m"] >= 0 and math.isfinite(c["uncertainty"]["progress_m"])
    (pair,) = d["pairs"]
    assert pair["leader"] in ("healthy", "sickle") and (pair["separation_m"] > 0) == (pair["leader"] == "healthy")
    assert d["units"]["keys"]["pairs"][0]["separation_m"] == "m"
    assert d["units"]["keys"]["cells"][0]["uncertainty"]["progress_m"] == "m"
    assert set(d["warnings"]) <= set(d["notes"]) and d["warnings"]


def test_plan_simulates_three_stokes_periods_by_default_and_logs_each_point(monkeypatch):
    """The decision of docs/sorting.md: three periods (the first starts from the rest shape), unless overridden;
    a progress line per point through ``log`` (the sweep replaced by one that returns given steps)."""
    import softprop.core.sweep

    seen = []

    class Sweep:
        failed = []

        def __init__(self, res):
            self.res = res

        def results(self):
            return self.res

    def fake_run_points(points, cache_dir=None, client=None, workers=None, on_done=None):
        seen.append([p.kwargs["values"]["periods"] for p in points])
        regs, _ = regimes(Study.from_inputs(**PAPER_EXAMPLE))
        res = [result([0.02, q, q], reg) for q, reg in zip((Q_PAPER["healthy"], Q_PAPER["sickle"]), regs)]
        for p in points:
            if on_done is not None:
                on_done(p, {"status": "ok", "wall_s": 1.0}, False)
        return Sweep(res)

    monkeypatch.setattr(softprop.core.sweep, "run_points", fake_run_points)
    log = []
    p = plan(Study.from_inputs(**PAPER_EXAMPLE), log=log.append)
    assert seen == [[3, 3]] and p.cells[0]["basis"]["kind"] == "simulated here"
    assert log[0].startswith("sort: 2 point(s)") and log[1].startswith("[1/2] sort: healthy")
    assert log[2].startswith("[2/2] sort: sickle") and log[2].endswith("done")
    plan(Study.from_inputs(**PAPER_EXAMPLE), overrides={"periods": 2})
    assert seen[-1] == [2, 2]


def test_tables_keep_the_longest_run_per_C1_and_its_change():
    from softprop.apps.sorting import tables_from_records

    def rec(C1, steps):
        return {"params": {"u1": 1.0, "T1": 1.0, "A": 4.0, "waveform": "rectangular"}, "d0": 1.0, "chi": 0.38,
                "C1": C1, "T1_over_tR": 87.0, "method": "slit", "dx_over_d0": steps[-1], "dx": steps}

    (t,) = tables_from_records([rec(0.1, [0.01, 0.02]), rec(0.1, [0.01, 0.02, 0.02]), rec(0.2, [0.03, 0.04])])
    assert t.C1 == (0.1, 0.2) and t.q == (0.02, 0.04) and t.dq == pytest.approx((0.0, 0.01))
    st = Study.from_inputs(**{**PAPER_EXAMPLE, "cells": ["a:d0=8um,kS=7uN/m"], "u1": "2.41 mm/s"})  # C1 ~ 0.1
    (c,) = plan(st, tables=[t]).cells
    assert c["basis"]["points_used"] == [0.1, 0.2] and c["settled"] is False and c["engine"] == "slit"


@pytest.mark.parametrize("spec,what", [("a:d0=8um,d0=9um,kS=7uN/m", "given twice"),
                                       ("a:d0=8um,,kS=7uN/m", "empty entry"),
                                       ("a:d0=8um,kS=7uN/m,", "empty entry")])
def test_a_cell_spec_that_would_drop_or_replace_a_field_is_refused(spec, what):
    """A repeated field (the last used to win silently) or an empty entry (silently skipped) is one line."""
    from softprop.errors import ParameterError
    from softprop.apps.sorting import CellType

    with pytest.raises(ParameterError, match=what):
        CellType.parse(spec)


def test_an_experimental_engine_is_warned_about():
    """The registry marks engines whose numbers are not yet trusted (engine = bim): a plan on one says so."""
    from softprop.engines import get

    assert get("bim").experimental and not get("slit").experimental
    q = Q_PAPER["healthy"]
    p = paper_plan([q, q], [q / 2, q / 2], method="bim")
    assert any(w.startswith("engine bim is experimental") for w in p.warnings)
    assert not any("experimental" in w for w in paper_plan([q, q], [q / 2, q / 2], method="slit").warnings)
