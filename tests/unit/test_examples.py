"""Every example config parses and runs in its quick form: run configs for one period, figure configs through
``softprop reproduce`` (lattice-Boltzmann figures on a tiny lattice), the sorting study through ``softprop sort``."""
import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.config import RunConfig, load_toml, read_toml
from softprop.core.simulate import simulate

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").glob("*.toml"))
RUNS = [p for p in EXAMPLES if "model" in read_toml(p)]
FIGURES = [p for p in EXAMPLES if "reproduce" in read_toml(p)]
SORTS = [p for p in EXAMPLES if "sort" in read_toml(p)]
DESIGNS = [p for p in EXAMPLES if "design" in read_toml(p)]

#: a lattice small enough for the default suite (seconds per RBC point); physics presets stay as configured
TINY_LBM = {"Sx": 16, "ny": 12, "Sz": 16, "subdivisions": 1, "T1": 200, "periods": 2, "samples_per_period": 40,
            "snapshot_every": 5}
#: the walled figures (slit engine unless their config says lbm) on the same tiny grid: the lattice preset quick
#: takes lattice values (the slit quick preset, half, is set by its groups)
TINY_WALLED = {"preset": "quick", **TINY_LBM}
TINY_STOKES = {"subdivisions": 1, "periods": 1}
TINY = {"fig1": TINY_WALLED, "fig5": {**TINY_WALLED, "factors": [0.5, 1.0]},
        "sickle": {**TINY_WALLED, "factors": [0.5, 1.0], "stokes": {**TINY_STOKES, "T1": 5000.0}},
        "fig5u": {**TINY_STOKES, "C1": [0.06, 0.2], "T1": 23000.0},
        "figS1": {**TINY_LBM, "Sx": 40}, "fig2": {"C": [0.49, 0.98]},
        "fig3": {"C1": {"minimal": [0.25, 0.75], "ring": [0.25, 0.75], "capsule": [0.75, 1.0]}}, "fig4": {"A": [1.0, 3.0]},
        "walled": {}}


def test_every_example_is_one_kind():
    assert len(RUNS) >= 3 and len(SORTS) >= 1
    assert {read_toml(p)["reproduce"]["only"][0] for p in FIGURES} == {"fig1", "fig2", "fig3", "fig4", "fig5", "fig5u",
                                                                       "figS1", "sickle", "walled"}
    assert len(RUNS) + len(FIGURES) + len(SORTS) + len(DESIGNS) == len(EXAMPLES)


@pytest.mark.parametrize("path", DESIGNS, ids=lambda p: p.stem)
def test_design_example_parses_and_the_paper_respects_its_caps(path):
    """The design runs themselves are tests/unit/test_design_run.py (tiny) and the slow test (this file)."""
    from softprop.apps.design import DesignJob, cell_regimes, wall_shear

    for quick in (False, True):
        job = DesignJob.from_inputs(read_toml(path), quick=quick)
        assert len(job.pair) == 2 and job.u_max > 0
        assert wall_shear(job.paper_u1_mps, job.height_m, job.viscosity_pas) <= job.constraints.max_wall_shear_Pa
        assert set(cell_regimes(job)) == set(job.pair)


@pytest.mark.parametrize("path", RUNS, ids=lambda p: p.stem)
def test_run_example_quick(path):
    values = load_toml(path)
    model = values.pop("model")
    full = RunConfig.from_flat(model, values)
    assert full.numerics.periods >= 1
    quick = dict(values, periods=1, integrator="dopri5", rtol=1e-7)
    s = simulate(RunConfig.from_flat(model, quick))
    assert len(s["dx"]) == 1 and s["steps"] > 0


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.mark.parametrize("path", FIGURES, ids=lambda p: p.stem)
def test_figure_example_quick(path, tmp_path, shared_cache):
    cfg = read_toml(path)
    (name,) = cfg["reproduce"]["only"]
    tiny = dict(cfg)
    tiny[name] = {**cfg.get(name, {}), **TINY[name]}
    tiny_path = tmp_path / "tiny.toml"
    tiny_path.write_text(_to_toml(tiny))
    r = CliRunner().invoke(app, ["reproduce", "--config", str(tiny_path), "--out", str(tmp_path / "out"),
                                 "--cache", str(shared_cache), "--workers", "1"])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    entry = rep["figures"][name]
    assert not entry.get("error") and not entry["failed_points"]
    assert entry["checks"]
    assert (tmp_path / "out" / "figures" / f"{name}.png").stat().st_size > 1000
    assert (tmp_path / "out" / "data" / f"{name}.h5").exists()
    md = (tmp_path / "out" / "report.md").read_text()
    assert f"## {name}" in md and f"figures/{name}.png" in md
    rows = [ln for ln in md.splitlines() if ln.startswith("| ")]
    # every check of the JSON is a row of the report with the same verdict (a claim tested on data, not a stub)
    mark = {True: "yes", False: "**no**", None: "undecided"}  # words, never marks such as [x] (issue 29, item 4)
    for c in entry["checks"]:
        assert c["claim"].strip() and str(c["observed"]).strip()
        assert c["agrees"] is True or c["agrees"] is False or c["agrees"] is None
        row = [ln for ln in rows if ln.startswith("| " + c["claim"].replace("|", "\\|") + " |")]
        assert row and row[0].rstrip().endswith(f"| {mark[c['agrees']]} |"), (c, row)
    assert rows and all(len(re.findall(r"(?<!\\)\|", ln)) == 4 for ln in rows)  # 3 columns, pipes escaped


def _to_toml(d: dict) -> str:
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    lines = []

    def table(prefix, t):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)}
        lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {val(v)}" for k, v in scalars.items())
        for k, v in t.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}", v)

    for k, v in d.items():
        table(k, v)
    return "\n".join(lines) + "\n"


def test_tutorial_runs_from_one_run_to_a_sort_plan(tmp_path):
    """examples/tutorial.py as a user runs it (a script, its own process): one run, its files, a sorting plan."""
    import subprocess
    import sys
    import time

    script = Path(__file__).parents[2] / "examples" / "tutorial.py"
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, str(script), str(tmp_path / "out")], capture_output=True, text=True,
                       timeout=600)
    wall = time.perf_counter() - t0
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].startswith("Result(minimal, stokes: 2 periods,")
    assert any(ln.startswith("healthy vs sickle: separation") for ln in lines), p.stdout
    for name in ("summary.json", "trajectory.h5", "xc.png", "xc_tutorial.png"):
        assert (tmp_path / "out" / "minimal" / name).stat().st_size > 0, name
    print(f"tutorial: {wall:.1f} s")
