"""No traceback, whatever the input: one line naming the parameter, exit 2 (the cases of the reliability issue)."""
import json
import os
import sys

import pytest
from typer.testing import CliRunner

from softprop.cli import app

runner = CliRunner()


def invoke(args, **kw):
    return runner.invoke(app, args, **kw)


def invoke_with_config(tmp_path, text, command):
    cfg = tmp_path / "config.toml"
    cfg.write_text(text)
    return invoke([*command, "--config", str(cfg)])


def assert_refused(r, name):
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    err = r.output.strip().splitlines()
    assert err and err[-1].startswith("softprop: error: "), r.output
    assert "Traceback" not in r.output
    assert name in err[-1], (name, err[-1])


@pytest.mark.parametrize("args,name", [
    (["run", "minimal", "--set", "periods=inf"], "periods"),
    (["run", "minimal", "--set", "periods=1e400"], "periods"),
    (["run", "minimal", "--set", "periods=1.5"], "periods"),
    (["run", "ring", "--set", "N=inf"], "N"),
    (["run", "ring", "--set", "N=10000000"], "N"),
    (["run", "capsule", "--set", "subdivisions=inf"], "subdivisions"),
    (["run", "minimal", "--set", "samples_per_period=1e9"], "samples_per_period"),
    (["run", "minimal", "--set", "model=ring"], "model"),
    (["run", "minimal", "--set", "a=1.5"], "a"),
    (["run", "ring", "--set", "a=1.0"], "a"),
    (["run", "capsule", "--set", "a=2"], "a"),
    (["run", "rbc", "--set", "preset=quick", "--set", "u1=0.3"], "u1"),
    (["run", "rbc", "--set", "periods=1.5"], "periods"),
    (["run", "rbc_stokes", "--set", "subdivisions=2.5"], "subdivisions"),
    # each finite, the period T1 (1 + A) beyond a float (found by the slow fuzz campaign, 2026-12-16)
    (["run", "capsule", "--set", "A=1.4381545078898528e+305"], "A"),
    (["run", "minimal", "--set", "T1=1e308"], "A"),
    # the lattice's time is a float64 of whole steps: section ends beyond 2^53 (was an OverflowError traceback)
    (["run", "rbc", "--set", "A=1e305"], "A"),
    (["run", "rbc", "--set", "T1=1e300"], "T1"),
    (["run", "capsule", "--set", "A=5e-324"], "A"),  # u2 = -u1/A = -inf
    (["run", "rbc", "--set", "A=0.01"], "A"),  # |u1|/A beyond Mach 0.1 (was named `levels`)
    # finite groups whose lattice values are not (were OverflowError tracebacks in lattice.lattice_values)
    (["run", "rbc", "--set", "Re=1e-308"], "Re"),
    (["run", "rbc", "--set", "chi=1e-300"], "chi"),
    (["run", "rbc", "--set", "T1_over_tR=1e300"], "T1_over_tR"),
    (["lattice", "--set", "box_x=1e20", "--no-measure"], "box_x"),
    # below the 2^31 axis bound but beyond any memory: refused before numpy's allocation traceback
    (["run", "rbc", "--set", "preset=half", "--set", "box_x=1e8"], "Sx"),
    (["run", "rbc", "--set", "preset=half", "--set", "box_z=1e8"], "Sz"),
    (["theory", "minimal", "--set", "u1=800"], "u1"),
    (["theory", "minimal", "--set", "u1=1e300"], "u1"),
    (["theory", "minimal", "--set", "A=1e-300"], "A"),
    (["theory", "minimal", "--set", "u2=5"], "u2"),
    (["theory", "minimal", "--set", "dt=-5"], "dt"),
    (["theory", "minimal", "--set", "mobility=foo"], "mobility"),
    (["reproduce", "--only", ""], "only"),
    (["reproduce", "--only", "fig3,"], "only"),
    (["reproduce", "--scheduler", "tcp://"], "scheduler"),
    (["reproduce", "--scheduler", "inproc://x"], "scheduler"),
    (["reproduce", "--scheduler", "tcp://h:notaport"], "scheduler"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m,kB=-2e-19J", "--height", "21um", "--u1", "4.8mm/s", "--time", "250s"],
     "kB"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "inf um", "--u1", "4.8mm/s", "--time", "250s"], "height"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "1e400 mm/s", "--time", "250s"], "u1"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time", "inf s"], "time"),
    (["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time", "250s", "--A", "inf"],
     "A"),
    (["sort", "--cell", "a:d0=2**2**2**2**2**2 um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time",
      "250s"], "d0"),
])
def test_bad_values_are_named(args, name):
    assert_refused(invoke(args), name)


@pytest.mark.parametrize("text,name", [
    ("[numerics]\nperiods = nan\n", "periods"),
    ("[other]\nu1 = 20\n", "other"),
    ("[flow]\nk = 70\n", "k"),
    ('model = "ring"\n', "model"),
    ("[flow]\nu1 = 10\n[numerics]\nu1 = 20\n", "u1"),
])
def test_bad_run_config_files(tmp_path, text, name):
    assert_refused(invoke_with_config(tmp_path, text, ["run", "minimal"]), name)


def test_unreadable_config_files(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("u1 = 1 # caf\xe9\n".encode("latin-1"))
    assert_refused(invoke(["run", "minimal", "--config", str(bad)]), "--config")
    assert_refused(invoke(["run", "minimal", "--config", str(tmp_path)]), "--config")
    assert_refused(invoke(["run", "minimal", "--config", str(tmp_path / "missing.toml")]), "--config")


@pytest.mark.parametrize("text,name", [
    ('[fig3]\nA = "x"\n', "A"),
    ("fig3 = 5\n", "fig3"),
    ("[fig3]\nfoo = 1\n", "foo"),
    ('[reproduce]\nquick = "no"\n', "quick"),
    ("[reproduce]\nonly = []\n", "only"),
    ("[fig4]\nA = [1, \"two\"]\n", "A"),
    ("[fig1]\nSx = \"big\"\n", "Sx"),
])
def test_bad_reproduce_configs_are_refused_before_computing(tmp_path, text, name):
    cfg = tmp_path / "r.toml"
    fig = text.split("]")[0].lstrip("[") if text.startswith("[fig") else "fig3"
    # the selected figure is the one under test: a refusal must come before anything is computed
    cfg.write_text(text + (f'\n[reproduce]\nonly = ["{fig}"]\n' if "[reproduce]" not in text else ""))
    assert_refused(invoke(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")]), name)


@pytest.mark.parametrize("text,name", [
    ("[sort]\ncells = [5]\nheight = '21um'\nu1 = '4.8mm/s'\ntime = '250s'\n", "cells"),
    ("[sort]\ncells = ['a:d0=8um,kS=7uN/m']\nheight = '21um'\nu1 = '4.8mm/s'\ntime = '250s'\nsim = 5\n", "sim"),
    ("[sort]\ncells = ['a:d0=8um,kS=7uN/m']\nheight = '21um'\nu1 = '4.8mm/s'\ntime = '250s'\nsweep = 5\n", "sweep"),
])
def test_bad_sort_configs(tmp_path, text, name):
    assert_refused(invoke_with_config(tmp_path, text, ["sort"]), name)


@pytest.mark.parametrize("command", [["run", "minimal", "--set", "periods=1"], ["figure", "fig3"], ["demo", "--quick"],
                                     ["reproduce", "--only", "fig3"]])
def test_out_that_cannot_be_a_folder_is_refused_first(tmp_path, command):
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "below"):
        r = invoke([*command, "--out", str(out)])
        assert_refused(r, "--out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_unwritable_out_is_refused(tmp_path):  # pragma: no cover - CI runs as root
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    assert_refused(invoke(["run", "minimal", "--out", str(ro / "x")]), "--out")


def test_cache_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "cache"
    f.write_text("x")
    assert_refused(invoke(["reproduce", "--only", "fig3", "--cache", str(f), "--out", str(tmp_path / "o")]), "--cache")


def test_blowup_in_an_unwritable_cwd_still_exits_3(tmp_path, monkeypatch):
    import subprocess

    ro = tmp_path / "ro"
    ro.mkdir()
    # a working directory that cannot be written: removed under the process (works as root too)
    code = ("import os, sys; os.chdir(sys.argv[1]); os.rmdir(sys.argv[1]); from softprop.cli import main; "
            "sys.argv = ['softprop', 'run', 'minimal', '--set', 'dt=0.04', '--set', 'periods=1']; main()")
    # numba formats its internal typing messages with os.path.relpath, which needs a working directory: a cold
    # compile in a removed one fails inside numba. The blow-up path is the subject here, so the kernels are
    # compiled (numba's on-disk cache) first, in a directory that exists, whatever ran before this test.
    warm = subprocess.run([sys.executable, "-m", "softprop", "run", "minimal", "--set", "dt=0.04", "--set",
                           "periods=1"], capture_output=True, text=True, cwd=tmp_path)
    assert warm.returncode == 3, warm.stderr
    p = subprocess.run([sys.executable, "-c", code, str(ro)], capture_output=True, text=True)
    assert p.returncode == 3, p.stderr
    assert "Traceback" not in p.stderr and "last good state written" in p.stderr


def test_int_and_float_spellings_are_one_configuration(tmp_path):
    """The same values spelled as int, float or string are one run, on the paths that key runs: the checkpoint of
    an output folder (a run resumes from the other spelling's) and the sweep points' cache keys."""
    from softprop.api import run
    from softprop.config import RunConfig
    from softprop.core.points import model_point, rbc_lbm_point, rbc_stokes_point

    one = {"u1": 40, "T1": "0.6", "periods": 1.0}
    other = {"u1": 40.0, "T1": 0.6, "periods": 1}
    assert RunConfig.from_flat("minimal", one) == RunConfig.from_flat("minimal", other)
    # an output folder: the other spelling finds this run's finished checkpoint (another configuration would be
    # refused) and computes nothing: the same summary, its wall time included
    first, again = (json.loads(run("minimal", v, out_dir=tmp_path / "run").to_json()) for v in (one, other))
    assert first["provenance"]["created"] <= again.pop("provenance")["created"]
    first.pop("provenance")
    assert again == first
    # the sweep points
    assert model_point("minimal", one, "quick", "g").key == model_point("minimal", other, "quick", "g").key
    assert (rbc_stokes_point({"subdivisions": 1, **one}, "g", "l").key
            == rbc_stokes_point({"subdivisions": 1.0, **other}, "g", "l").key)
    assert (rbc_lbm_point({"preset": "quick", "T1": 300, "u1": 4e-3}, "g", "l").key
            == rbc_lbm_point({"preset": "quick", "T1": 300.0, "u1": "0.004"}, "g", "l").key)


def test_strict_types_in_direct_construction():
    from softprop.config import RbcStokesConfig
    from softprop.errors import ParameterError
    from softprop.config import RbcLbmConfig

    with pytest.raises(ParameterError, match="subdivisions"):
        RbcStokesConfig(subdivisions=2.5)
    with pytest.raises(ParameterError, match="periods"):
        RbcLbmConfig(periods=1.5)


@pytest.mark.parametrize("sets,key", [(["dt=1e-12"], "dt"), (["dt=1e-300"], "dt"), (["max_steps=10"], "dt")])
def test_a_fixed_step_run_beyond_its_step_cap_is_refused_before_it_starts(sets, key):
    """A tiny dt (or a small max_steps) is refused in one line naming the key, before the run computes anything,
    instead of running for hours until the loop's max_steps guard stops it."""
    res = invoke(["run", "minimal", *sum((["--set", s] for s in sets), [])])
    assert_refused(res, key)
    assert "max_steps" in res.output


@pytest.mark.parametrize("sets,key", [(["engine=slit", "preset=half", "dt_over_tR=1e-9", "periods=1"], "dt_over_tR"),
                                      (["preset=quick", "T1=100000000"], "T1")])
def test_a_walled_run_beyond_the_step_cap_is_refused_before_it_starts(sets, key):
    """The walled engines' fixed steps have the same cap: a tiny slit step or a huge lattice period is refused in
    one line before the engine (or the lattice's memory) is built."""
    res = invoke(["run", "rbc", *sum((["--set", s] for s in sets), [])])
    assert_refused(res, key)
    assert "step cap" in res.output


@pytest.mark.parametrize("model", ["rbc", "capsule"])
def test_a_list_where_the_engine_name_is_expected_is_one_line(tmp_path, model):
    """`engine = ["slit"]` in a run TOML was a TypeError traceback (a list as a dict key); now one line naming
    engine."""
    assert_refused(invoke_with_config(tmp_path, 'engine = ["slit"]\n', ["run", model]), "engine")
