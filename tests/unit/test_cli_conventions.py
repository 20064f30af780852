"""CLI conventions (issue 29, item 3): --version, -h on every command, readable help, complete choices."""
import re
from importlib.metadata import version

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.apps.experiments import FIGURES

runner = CliRunner()

COMMANDS = ("run", "config", "theory", "figure", "demo", "reproduce", "lattice", "sort", "design", "quasistatic",
            "orbit")


def cli(*args):
    return runner.invoke(app, list(args), prog_name="softprop")


def test_version():
    r = cli("--version")
    assert r.exit_code == 0 and r.output.strip() == f"softprop {version('softprop')}"


@pytest.mark.parametrize("command", (None, *COMMANDS))
@pytest.mark.parametrize("flag", ("-h", "--help"))
def test_help_on_every_command(command, flag):
    r = cli(*([command] if command else []), flag)
    assert r.exit_code == 0, r.output
    assert r.output.startswith("Usage: softprop"), r.output
    # no Python types as metavars, no rich box drawing (the plain layout keeps the text as written)
    assert not re.search(r"<(bool|str|int|float|path|list\[[a-z]+\])>", r.output), r.output
    assert "╭" not in r.output


def test_help_keeps_bracketed_text():
    assert "'t [ms], u [mm/s]'" in cli("sort", "--help").output
    assert "[design]" in " ".join(cli("design", "--help").output.split())


def test_help_metavars_name_the_values():
    out = cli("sort", "-h").output
    for opt in ("--cell SPEC", "--height LENGTH", "--sim KEY=VALUE", "--workers N", "--config FILE"):
        assert opt in out, opt
    assert "--set KEY=VALUE" in cli("run", "-h").output
    assert "  MODEL  " in cli("run", "-h").output


def test_reproduce_help_lists_every_only_entry():
    out = "".join(cli("reproduce", "--help").output.split())
    assert ",".join(FIGURES) in out and "walled" in FIGURES
    fig = "".join(cli("figure", "--help").output.split())
    assert all(name in fig for name in FIGURES)


def test_run_without_model_is_one_line():
    r = cli("run")
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("softprop: error: MODEL: missing")
    assert "None" not in lines[0] and "minimal, ring, capsule, rbc_stokes, rbc" in lines[0]


def test_run_model_help_short_flag_lists_parameters():
    r = cli("run", "minimal", "-h")
    assert r.exit_code == 0 and "mobility" in r.output and "integrator" in r.output


@pytest.mark.parametrize("args,name,guess", [
    (["run", "minmal"], "MODEL", "minimal"),
    (["config", "rign"], "MODEL", "ring"),
    (["theory", "minmal"], "MODEL", "minimal"),
    (["run", "minimal", "--set", "perods=2"], "perods", "periods"),
    (["run", "ring", "--set", "kapa=1"], "kapa", "kappa"),
    (["run", "minimal", "--set", "mobility=osen"], "mobility", "oseen"),
    (["run", "minimal", "--set", "integrator=dopri"], "integrator", "dopri5"),
    (["figure", "fig33"], "NAME", "fig3"),
    (["reproduce", "--only", "fig1,walld"], "only", "walled"),
])
def test_typo_gets_did_you_mean(args, name, guess):
    r = cli(*args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"softprop: error: {name}:"), r.output
    assert lines[0].endswith(f"; did you mean {guess!r}?"), lines[0]


def test_no_guess_for_a_far_name():
    r = cli("run", "minimal", "--set", "zzzzzz=1")
    assert r.exit_code == 2 and "did you mean" not in r.output


def test_did_you_mean_helper():
    from softprop.errors import did_you_mean

    assert did_you_mean("Perods", ["periods", "dt"]) == "; did you mean 'periods'?"
    assert did_you_mean("xyz", ["periods", "dt"]) == ""
    assert did_you_mean(None, ["a"]) == "" and did_you_mean(3, ["3"]) == ""


def test_choices_are_case_insensitive():
    from softprop.config import RunConfig

    a = RunConfig.from_flat("minimal", {"mobility": "Oseen", "integrator": "DOPRI5", "waveform": "Rectangular"})
    b = RunConfig.from_flat("minimal", {"mobility": "oseen", "integrator": "dopri5", "waveform": "rectangular"})
    assert a == b and a.numerics.mobility == "oseen" and a.flat() == b.flat()
    r = cli("run", "minimal", "--set", "mobility=RPY", "--set", "integrator=Dopri5", "--set", "periods=1", "--json")
    assert r.exit_code == 0, r.output
    import json

    d = json.loads(r.stdout)
    assert d["params"]["mobility"] == "rpy" and d["params"]["integrator"] == "dopri5"


def _json(*args):
    import json

    r = cli(*args, "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_every_json_has_schema_version_and_whole_counts(monkeypatch):
    """Each --json command of softprop.cli: run, theory, lattice, sort, design, quasistatic."""
    from softprop.apps import design, quasistatic, sorting
    from softprop.cli import JSON_SCHEMA_VERSIONS
    from softprop.core.summary import SCHEMA_VERSION

    s = _json("run", "minimal", "--set", "periods=1", "--set", "integrator=dopri5", "--set", "fast_forward=0.01")
    assert s["schema_version"] == SCHEMA_VERSION
    for v in (s["steps"], s["rejected_steps"], s["rhs_evaluations"], s["fast_forward"]["skipped_steps"]):
        assert isinstance(v, int) and not isinstance(v, bool)
    t = _json("theory", "minimal")
    assert next(iter(t)) == "schema_version" and t["schema_version"] == JSON_SCHEMA_VERSIONS["theory"]
    lat = _json("lattice", "--no-measure", "--set", "preset=quick")
    assert lat["schema_version"] == JSON_SCHEMA_VERSIONS["lattice"]
    for key in ("steps", "nodes", "node_updates", "field_bytes"):
        assert isinstance(lat[key], int), (key, lat[key])
    assert lat["steps"] == lat["lattice"]["periods"] * lat["lattice"]["T1"] * (1 + lat["lattice"]["A"])
    # the simulating commands, their computation replaced by a stub (the schema key is the CLI's)

    class Plan:
        def as_dict(self):
            return {"cells": []}

    monkeypatch.setattr(sorting, "plan", lambda *a, **kw: Plan())
    assert _json("sort", "--cell", "healthy:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s", "--time",
                 "250s")["schema_version"] == JSON_SCHEMA_VERSIONS["sort"]
    monkeypatch.setattr(design, "design", lambda *a, **kw: {"best": None})
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        cfg = f"{out}/d.toml"
        with open(cfg, "w") as f:
            f.write('[design]\ncells = ["a:d0=8um,kS=7uN/m", "b:d0=8um,kS=10uN/m"]\nheight = "21 um"\n'
                    'max_wall_shear = "1 Pa"\n')
        d = _json("design", "--config", cfg, "--out", f"{out}/o")
        assert d["schema_version"] == JSON_SCHEMA_VERSIONS["design"]
    monkeypatch.setattr(quasistatic, "theory_check", lambda *a, **kw: {"rows": []})
    assert _json("quasistatic", "minimal")["schema_version"] == JSON_SCHEMA_VERSIONS["quasistatic"]
    assert set(JSON_SCHEMA_VERSIONS) == {"theory", "lattice", "sort", "design", "quasistatic", "orbit"}


def test_quasistatic_exits_1_when_a_direct_run_failed(monkeypatch, tmp_path):
    """The comparison is printed (and its JSON written) with the failed rows marked, then the command exits 1 in
    one line naming the T1/t_R whose direct run failed: a script must not take a partial check for a complete one."""
    import json

    from softprop.apps import quasistatic

    rows = [{"T1_over_tR": 10.0, "predicted_dx_over_d0": 0.01, "direct_dx_over_d0": 0.011, "rel_error": 0.1,
             "lag_tR": 0.5},
            {"T1_over_tR": 30.0, "predicted_dx_over_d0": 0.02, "direct_dx_over_d0": None}]
    res = {"g": {"C1": 0.9}, "q_predicted": 0.1, "rows": rows}
    monkeypatch.setattr(quasistatic, "theory_check", lambda *a, **kw: res)
    for extra in ([], ["--json"]):
        r = runner.invoke(app, ["quasistatic", "minimal", "--cache", str(tmp_path / "c"), *extra])
        assert r.exit_code == 1, r.output
        assert r.stderr.strip().splitlines() == [
            f"softprop: error: quasistatic: 1 of 2 direct runs failed (T1/t_R = 30); their records are in the cache "
            f"{tmp_path / 'c'}"]
        if extra:
            assert json.loads(r.stdout)["rows"][1]["direct_dx_over_d0"] is None
        else:
            assert "(direct run failed)" in r.stdout
    rows[1]["direct_dx_over_d0"], rows[1]["rel_error"], rows[1]["lag_tR"] = 0.021, 0.05, 0.4
    assert runner.invoke(app, ["quasistatic", "minimal", "--cache", str(tmp_path / "c")]).exit_code == 0
