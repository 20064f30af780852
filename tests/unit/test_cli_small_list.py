"""Issue 30, item 8 (the small list) and issue 29, item 3 (CLI conventions): each reproduction of the issues, as
it was reported, is refused on one line naming the right parameter (or behaves as documented)."""
import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from softprop import cli
from softprop.config import MIN_STEPS_PER_SECTION, RunConfig
from softprop.errors import ParameterError

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def invoke(*args):
    return runner.invoke(cli.app, [str(a) for a in args], prog_name="softprop")


def refused(r, name):
    assert r.exit_code == 2, (r.output, r.exception)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"softprop: error: {name}"), r.stderr
    return lines[0]


# -- issue 29: a dt that cannot resolve the waveform ---------------------------------------------------------------

def test_dt_beyond_a_section_is_refused_naming_dt_and_its_range():
    """`softprop run minimal --set periods=1 --set dt=5` warned, then reported v/u~ backward = -240, exit 0."""
    line = refused(invoke("run", "minimal", "--set", "periods=1", "--set", "dt=5"), "dt")
    assert "(0, 0.06]" in line and "got 5" in line


def test_dt_bound_is_ten_steps_of_the_shortest_section():
    T1 = 0.6
    RunConfig.from_flat("minimal", {"dt": T1 / MIN_STEPS_PER_SECTION})
    with pytest.raises(ParameterError) as e:
        RunConfig.from_flat("minimal", {"dt": T1 / MIN_STEPS_PER_SECTION * 1.001})
    assert e.value.name == "dt"
    # a short backward section of a piecewise waveform counts, and a default dt blames the key the user set
    with pytest.raises(ParameterError) as e:
        RunConfig.from_flat("minimal", {"A": 1e-6, "dt": 2e-5, "allow_net_flow": True, "u2": -1.0})
    assert e.value.name == "dt"
    with pytest.raises(ParameterError) as e:
        RunConfig.from_flat("minimal", {"A": 1e-6})
    assert e.value.name == "A" and "dt = 2e-05" in str(e.value)
    # adaptive schemes choose their steps; the theory integrates nothing
    RunConfig.from_flat("minimal", {"dt": 5, "integrator": "dopri5"})
    RunConfig.from_flat("minimal", {"dt": 5}, check_steps=False)
    assert invoke("theory", "minimal", "--set", "dt=5").exit_code == 0


# -- issue 30, item 8 -----------------------------------------------------------------------------------------------

def test_lattice_T1_is_not_clamped_silently():
    """`lattice --set T1_over_tR=1e-300` ran T1 = 1 step."""
    line = refused(invoke("lattice", "--no-measure", "--set", "T1_over_tR=1e-300"), "T1_over_tR")
    assert "valid: T1_over_tR >=" in line
    r = invoke("lattice", "--no-measure", "--set", "T1_over_tR=1", "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["groups"]["T1_over_tR"] == pytest.approx(1, rel=0.05)


@pytest.mark.parametrize("key,value", [("k", "1e-320"), ("k", "5e-324"), ("eta", "1e-320"), ("w", "1e-200"),
                                       ("b", "1e308"), ("eta", "1.7e308")])
def test_theory_blames_the_parameter_that_made_C_degenerate(key, value):
    """`theory --set k=1e-320` said "u1: ... |u1| < 0"."""
    line = refused(invoke("theory", "minimal", "--set", f"{key}={value}"), key)
    assert "< 0" not in line


@pytest.mark.parametrize("key,value", [("eta", "1e-310"), ("a", "1e-320"), ("k", "1.7e308"), ("u1", "5e-324")])
def test_theory_never_prints_nan_with_exit_0(key, value):
    """These printed nan for the printed forms (or raised ZeroDivisionError), exit 0."""
    r = invoke("theory", "minimal", "--set", f"{key}={value}")
    refused(r, key)
    assert "nan" not in r.stdout


def test_a_quantity_without_its_unit_says_so():
    """`sort --height 21` said "must have dimension of length (m), got " (an empty unit)."""
    line = refused(invoke("sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21", "--u1", "4.8mm/s", "--time",
                          "250s"), "height")
    assert line.endswith("got '21', a number without a unit")
    line = refused(invoke("sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21s", "--u1", "4.8mm/s", "--time",
                          "250s"), "height")
    assert line.endswith("got '21s', which has the unit s")


DESIGN = ["design", "--set", "cells=a:d0=8um,kS=7uN/m;b:d0=8um,kS=10uN/m", "--set", "height=21um",
          "--set", "max_wall_shear=1Pa"]


def test_design_names_the_constraint_no_waveform_can_meet(tmp_path):
    """A design whose shortest period does not fit the time blamed channel_length (after computing its curves);
    now it is refused at input naming time, and channel_length only where the stroke is the cause."""
    line = refused(invoke(*DESIGN, "--set", "time=0.05s", "--out", tmp_path / "d"), "time")
    assert "valid: time >=" in line
    refused(invoke(*DESIGN, "--set", "channel_length=1um", "--out", tmp_path / "d"), "channel_length")
    assert not (tmp_path / "d").exists()


def test_sort_sweep_validates_and_refuses_sim_overrides():
    """`sort --sweep` never looked at --sim/[sort.sim]: a typo, or any override, was silently ignored."""
    from softprop.apps.sorting import Study, Table, plan

    study = Study.from_inputs(cells=["a:d0=8um,kS=7uN/m"], height="21um", u1="4.8mm/s", time="250s")
    tables = [Table(chi=0.38, A=4.0, C1=[0.01, 0.1, 1.0], q=[0.0, 0.01, 0.02], T1_over_tR=87.0)]
    with pytest.raises(ParameterError) as e:
        plan(study, tables=tables, overrides={"perods": 2})
    assert e.value.name == "perods" and "did you mean 'periods'" in str(e.value)
    with pytest.raises(ParameterError) as e:
        plan(study, tables=tables, overrides={"periods": 2})
    assert e.value.name == "sim" and "--sweep" in str(e.value)
    assert plan(study, tables=tables).source.startswith("interpolated")


@pytest.mark.parametrize("args,folder", [
    (["reproduce", "--cache", "{file}"], "softprop-reproduce"),
    (["reproduce", "--scheduler", "tcp://h:0"], "softprop-reproduce"),
    ([*DESIGN, "--storage", "foo://x"], "softprop-design"),
    ([*DESIGN, "--scheduler", "tcp://"], "softprop-design"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time", "250s", "--sim",
      "perods=1"], "softprop-cache"),
    (["quasistatic", "minimal", "--set", "perods=1"], "softprop-cache"),
    (["figure", "nope"], "softprop-figures"),
    (["demo", "--out", "{file}/x"], "softprop-demo"),
])
def test_refused_commands_leave_no_default_folder(tmp_path, monkeypatch, args, folder):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("x")
    r = invoke(*(a.replace("{file}", str(tmp_path / "file")) for a in args))
    assert r.exit_code == 2, r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"], folder


def test_cluster_doc_says_a_tcp_scheduler_runs_pickled_code_unauthenticated():
    text = " ".join((ROOT / "docs" / "cluster.md").read_text().split())
    assert "pickled" in text and "neither encryption nor authentication" in text and "tls://" in text


# -- issue 29, item 3 -------------------------------------------------------------------------------------------------

def test_one_default_across_the_commands_with_presets():
    """design defaulted to --full while figure, reproduce and sort defaulted to --quick."""
    group = typer.main.get_command(cli.app)
    for name in ("figure", "reproduce", "sort", "design"):
        quick = next(p for p in group.commands[name].params if p.name == "quick")
        assert quick.default is True, name
    assert "[default: quick]" in " ".join(invoke("design", "-h").output.split())


def test_reproduce_only_lists_and_takes_every_figure():
    from softprop.apps.reproduce import ORDER, parse_only

    out = "".join(invoke("reproduce", "-h").output.split())
    assert "subsetof" + ",".join(ORDER) in out and "walled" in ORDER
    assert parse_only(",".join(ORDER)) == list(ORDER)


def test_progress_bar_on_stderr_also_with_json(monkeypatch):
    """--json turned the stderr progress bar off; it is on wherever stderr is a terminal."""
    import softprop.api as api

    seen = []

    class Bar:
        def __init__(self, label, enabled):
            seen.append(enabled)

        def close(self):
            pass

    class R:
        summary = {"model": "minimal"}

    monkeypatch.setattr(cli, "LazyProgress", Bar)
    monkeypatch.setattr(api, "run", lambda *a, **k: R())
    for terminal in (True, False):
        monkeypatch.setattr(cli, "_stderr_is_terminal", lambda t=terminal: t)
        r = invoke("run", "minimal", "--set", "periods=1", "--json")
        assert r.exit_code == 0 and json.loads(r.stdout) == {"model": "minimal"}
    assert seen == [True, False]


def test_scheduler_port_in_range():
    for bad in ("tcp://h:0", "tcp://h:65536", "tcp://h:-1"):
        with pytest.raises(ParameterError):
            cli.check_scheduler(bad)
    assert cli.check_scheduler("tcp://h:8786") == "tcp://h:8786"
