"""One error handler for every command, and no global state changed at import (issue 26, item 4)."""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

import softprop
from softprop import cli
from softprop.errors import OutputError, ParameterError, SimulationError

runner = CliRunner()
CLI_SOURCE = Path(cli.__file__).read_text()


def test_every_command_goes_through_the_one_handler():
    group = typer.main.get_command(cli.app)
    assert set(group.commands) == {"run", "config", "lattice", "theory", "quasistatic", "figure", "reproduce",
                                   "sort", "design", "demo", "orbit", "example"}
    handler = cli.handled(lambda: None).__code__
    for name, command in group.commands.items():
        # typer may wrap the callback again (its own parameter wrapper): follow the __wrapped__ chain
        f, chain = command.callback, []
        while f is not None and f.__code__ is not handler:
            chain.append(f)
            f = getattr(f, "__wrapped__", None)
        assert f is not None, (name, chain)


def test_the_handler_is_written_once():
    """No command catches softprop's errors itself: the except clauses are in `handled` alone."""
    tree = ast.parse(CLI_SOURCE)
    catchers = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ExceptHandler) and node.type is not None:
            names = {n.id for n in ast.walk(node.type) if isinstance(n, ast.Name)}
            if names & {"ParameterError", "SimulationError", "OutputError", "KeyboardInterrupt", "Interrupted"}:
                catchers.append(node.lineno)
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    handled, main = funcs["handled"], funcs["main"]
    inside = [ln for ln in catchers if handled.lineno <= ln <= handled.end_lineno]
    # main() catches only an interrupt that arrives before a command starts (while click parses the arguments)
    around = [ln for ln in catchers if main.lineno <= ln <= main.end_lineno]
    assert inside and sorted(inside + around) == sorted(catchers), catchers
    for node in ast.walk(main):
        if isinstance(node, ast.ExceptHandler) and node.type is not None:
            names = {n.id for n in ast.walk(node.type) if isinstance(n, ast.Name)}
            assert not names & {"ParameterError", "SimulationError", "OutputError"}, node.lineno


@pytest.mark.parametrize("error,code,line", [
    (ParameterError("x", "must be in (0, 1], got 5"), 2, "softprop: error: x: must be in (0, 1], got 5"),
    (SimulationError("NaN at t = 1"), 3, "softprop: error: NaN at t = 1"),
    (OutputError("f.h5", OSError(28, "No space left on device")), 4,
     "softprop: error: could not write f.h5: No space left on device"),
    (OSError(36, "File name too long", "x" * 300), 2, f"softprop: error: {'x' * 300}: File name too long"),
    (OSError(5, "Input/output error", "data.h5"), 4, "softprop: error: could not write or read data.h5: "
                                                     "Input/output error"),
    (ParameterError("p", "line one\nline two"), 2, "softprop: error: p: line one line two"),
    (KeyboardInterrupt(), 130, "softprop: interrupted (SIGINT)"),
])
@pytest.mark.parametrize("command", ["figure", "reproduce", "sort", "design", "demo", "quasistatic", "lattice"])
def test_each_error_is_one_line_and_its_exit_status(monkeypatch, tmp_path, command, error, code, line):
    """Whatever a command's computation raises, the one handler prints one line and exits with its status."""
    def raise_it(*a, **k):
        raise error

    import softprop.apps.experiments as experiments
    import softprop.engines.lbm as lbm_engine
    import softprop.apps.quasistatic as quasistatic
    import softprop.apps.reproduce as reproduce
    import softprop.apps.sorting as sorting

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(experiments, "get", raise_it)
    monkeypatch.setattr(reproduce, "parse_only", raise_it)
    monkeypatch.setattr(sorting.SortJob, "from_inputs", raise_it)
    monkeypatch.setattr(cli, "check_workers", raise_it)
    monkeypatch.setattr(cli, "check_out_dir", raise_it)
    monkeypatch.setattr(quasistatic, "theory_check", raise_it)
    monkeypatch.setattr(lbm_engine, "measure_mlups", raise_it)
    args = {"figure": ["figure", "fig1"], "quasistatic": ["quasistatic", "minimal"], "lattice": ["lattice"]}
    r = runner.invoke(cli.app, args.get(command, [command]))
    assert r.exit_code == code, (r.output, r.exception)
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert [ln for ln in r.stderr.splitlines() if ln.strip()] == [line]


def test_run_says_where_the_completed_periods_are_when_interrupted(monkeypatch, tmp_path):
    import softprop.api as api

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "run", interrupt)
    r = runner.invoke(cli.app, ["run", "minimal", "--set", "periods=1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 130
    assert r.stderr.strip().startswith("softprop: interrupted (SIGINT); no period had completed")


def test_importing_changes_no_environment_and_no_logging_level():
    """A fresh interpreter: importing the package, its CLI, the API and the design module leaves os.environ and
    optuna's (and the root logger's) level as they were."""
    code = ("import os, logging, optuna; before = dict(os.environ); level = optuna.logging.get_verbosity(); "
            "root = logging.getLogger().level; "
            "import softprop, softprop.cli, softprop.api, softprop.apps.design, softprop.core.sweep; "
            "assert dict(os.environ) == before, set(os.environ.items()) ^ set(before.items()); "
            "assert optuna.logging.get_verbosity() == level and logging.getLogger().level == root; print('ok')")
    env = {k: v for k, v in os.environ.items() if k not in softprop.PASSIVE_THREADS}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr[-2000:]


def test_passive_threads_are_defaults_only():
    env = {"OMP_WAIT_POLICY": "ACTIVE"}
    applied = softprop.passive_threads(env)
    assert applied == {"NUMBA_THREADING_LAYER": "workqueue"}
    assert env == {"OMP_WAIT_POLICY": "ACTIVE", "NUMBA_THREADING_LAYER": "workqueue"}  # the user's value wins
    assert softprop.passive_threads(env) == {}


def test_main_sets_the_thread_defaults_for_the_run_and_takes_them_back(monkeypatch):
    for k in softprop.PASSIVE_THREADS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    seen = {}

    def fake_app():
        seen.update({k: os.environ.get(k) for k in softprop.PASSIVE_THREADS})

    monkeypatch.setattr(cli, "app", fake_app)
    cli.main()
    assert seen == {"NUMBA_THREADING_LAYER": "workqueue", "OMP_WAIT_POLICY": "ACTIVE"}
    assert "NUMBA_THREADING_LAYER" not in os.environ and os.environ["OMP_WAIT_POLICY"] == "ACTIVE"


def test_optuna_level_is_scoped(monkeypatch):
    """design sets optuna's level only around its own optuna calls and restores it."""
    import optuna

    from softprop.apps import design

    seen = []
    real = optuna.storages.RDBStorage

    def spy(*a, **k):
        seen.append(optuna.logging.get_verbosity())
        return real(*a, **k)

    before = optuna.logging.get_verbosity()
    try:
        optuna.logging.set_verbosity(optuna.logging.DEBUG)
        monkeypatch.setattr(optuna.storages, "RDBStorage", spy)
        assert design.check_storage("sqlite://") == "sqlite://"
        assert seen == [optuna.logging.WARNING]
        assert optuna.logging.get_verbosity() == optuna.logging.DEBUG
        with pytest.raises(RuntimeError):
            with design.optuna_quiet():
                raise RuntimeError
        assert optuna.logging.get_verbosity() == optuna.logging.DEBUG
    finally:
        optuna.logging.set_verbosity(before)
