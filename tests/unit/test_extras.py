"""``pip install softprop`` without extras: the Stokesian models and ``softprop sort`` run without lbmpy,
pystencils, dask, distributed and optuna; a command that needs one of them says, in one line, which extra to
install (exit 2).

The optional packages are installed in the test environment, so each command runs in a subprocess that makes
them unimportable first (``sys.modules[name] = None``, which is also what ``importlib.util.find_spec`` reports as
absent, and a ``sys.meta_path`` finder that refuses their submodules).
"""
from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from softprop.extras import EXTRAS, MissingExtraError, available, require

ROOT = Path(__file__).resolve().parents[2]
BLOCKED = ("lbmpy", "pystencils", "dask", "distributed", "optuna")

_PRELUDE = f"""
import sys

BLOCKED = {BLOCKED!r}


class _Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked by the test)", name=name)
        return None


sys.meta_path.insert(0, _Blocker())
for _name in BLOCKED:
    sys.modules[_name] = None
"""


def _blocked(code: str, cwd: Path, timeout: float = 1800) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _PRELUDE + code], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def _cli(args: list[str], cwd: Path, timeout: float = 1800) -> subprocess.CompletedProcess:
    code = ("from softprop.cli import main\n"
            f"sys.argv = ['softprop', *{args!r}]\n"
            "main()\n"
            "loaded = [n for n in BLOCKED if sys.modules.get(n) is not None]\n"
            "assert not loaded, loaded\n")
    return _blocked(code, cwd, timeout)


def test_the_blocker_blocks(tmp_path):
    p = _blocked("import importlib.util\n"
                 "assert all(importlib.util.find_spec(n) is None for n in BLOCKED)\n"
                 "from softprop.extras import available\n"
                 "assert not any(available(e) for e in ('lbm', 'sweep', 'design'))\n"
                 "try:\n    import dask\nexcept ImportError:\n    print('blocked')\n", tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "blocked"


def test_run_minimal_without_extras(tmp_path):
    p = _cli(["run", "minimal", "--set", "periods=1", "--json"], tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert '"model": "minimal"' in p.stdout


def test_sort_without_extras(tmp_path):
    """The paper's example with the quick preset, cut to one period on the coarsest mesh and a short T1 (two
    points: with dask the sweep would start a local cluster; without it the points run in this process)."""
    p = _cli(["sort", "--config", str(ROOT / "examples" / "sort_paper_example.toml"), "--T1", "2ms",
              "--sim", "subdivisions=1", "--sim", "periods=1", "--workers", "2", "--cache", str(tmp_path / "cache")],
             tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "healthy vs sickle" in p.stdout


def test_walled_lattice_run_names_the_lbm_extra(tmp_path):
    p = _cli(["run", "rbc", "--set", "preset=quick", "--set", "periods=1"], tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert "install softprop[lbm]" in lines[0] and "Traceback" not in p.stderr


def test_design_names_the_design_extra(tmp_path):
    p = _cli(["design", "--config", str(ROOT / "examples" / "design_sickle.toml"), "--quick",
              "--out", str(tmp_path / "design")], tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = [ln for ln in p.stderr.strip().splitlines() if "warning" not in ln]
    assert len(lines) == 1 and "install softprop[design]" in lines[0], p.stderr


def test_a_cluster_sweep_names_the_sweep_extra(tmp_path):
    p = _blocked("from softprop.extras import MissingExtraError\n"
                 "from softprop.core.sweep import grid_points, run_points\n"
                 "pts = grid_points('softprop.core.points:model_row_flat', {'periods': [1]}, fixed={'model': 'minimal'})\n"
                 "try:\n"
                 "    run_points(pts, client='tcp://127.0.0.1:9')\n"
                 "except MissingExtraError as e:\n"
                 "    print(e)\n", tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "install softprop[sweep]" in p.stdout


def test_require_and_available_here():
    """In the test environment (the test extra includes all) every extra is there."""
    for extra in EXTRAS:
        assert available(extra)
        require(extra)
    err = MissingExtraError("lbm", ["lbmpy", "pystencils"])
    assert "\n" not in str(err) and "softprop[lbm]" in str(err)
    with pytest.raises(Exception, match="extra"):
        require("nonsense")


def test_pyproject_extras():
    """The core dependencies leave the optional packages out; each extra brings its packages; test brings all."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]

    def names(reqs):
        return {r.split("[")[0].split(">")[0].split("<")[0].split("=")[0].strip().lower() for r in reqs}

    core = names(meta["dependencies"])
    assert not core & {"lbmpy", "pystencils", "dask", "distributed", "optuna"}, core
    extras = meta["optional-dependencies"]
    pip_name = {"lbmpy": "lbmpy", "pystencils": "pystencils", "dask": "dask", "distributed": "dask",
                "optuna": "optuna"}
    for extra, modules in EXTRAS.items():
        assert {pip_name[m] for m in modules} <= names(extras[extra]), extra
    assert "dask[distributed]" in "".join(extras["sweep"])
    assert any(r.replace(" ", "").startswith("softprop[") and "all" in r for r in extras["test"])
    for extra in EXTRAS:
        assert extra in extras["all"][0], extras["all"]


def test_optional_packages_are_imported_lazily():
    """No module of the package imports an optional package at module level (only inside the function that
    needs it, after :func:`softprop.extras.require`)."""
    for path in (ROOT / "src" / "softprop").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            mods = []
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            bad = [m for m in mods if m.split(".")[0] in BLOCKED]
            assert not bad, f"{path.relative_to(ROOT)}:{node.lineno} imports {bad} at module level"
