"""The engine registry (softprop.engines, issue 39): one entry per engine that the config, the planner, the walled
report and the run core read, tested over the whole registry (as Dedalus tests its schemes), and the ratchet that
keeps engine names out of the code elsewhere."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from softprop import engines
from softprop.engines import ENGINES, EngineSpec, get, walled_engines
from softprop.errors import ParameterError

PKG = Path(__file__).resolve().parents[2] / "src" / "softprop"


@pytest.mark.parametrize("name", list(ENGINES))
def test_every_engine_is_one_module_with_a_builder_and_a_step_class_of_its_name(name):
    """Each built-in engine is a module softprop.engines.NAME: its spec's builder is that module's build, and the
    module's step class reports the engine's key as the summary's engine and method."""
    import importlib

    spec = get(name)
    assert spec.builder == f"softprop.engines.{name}:build"
    mod = importlib.import_module(f"softprop.engines.{name}")
    assert callable(mod.build)
    classes = [c for c in vars(mod).values() if isinstance(c, type) and c.__module__ == mod.__name__
               and hasattr(c, "step") and hasattr(c, "initial_positions")]
    assert [c.name for c in classes] == [name] and classes[0].method == name
    assert spec.quasi_steady is (not spec.fluid_lattice)


def test_config_tables_come_from_the_registry():
    from softprop.config import DEFAULT_ENGINE, RbcLbmConfig, choices_of, field_meta, foreign_keys
    from softprop.engines import engine_keys, fluid_lattice_engines

    assert DEFAULT_ENGINE == walled_engines()[0]
    assert choices_of(field_meta(RbcLbmConfig.model_fields["engine"])) == walled_engines()
    table = engine_keys()
    assert table == {n: get(n).own_keys for n in walled_engines()}
    assert fluid_lattice_engines() == tuple(n for n in walled_engines() if get(n).fluid_lattice)
    for n in walled_engines():
        # a run takes its own keys, and every other engine's key is foreign to it, named with an engine that reads it
        foreign = foreign_keys(n)
        assert not set(foreign) & set(table[n])
        assert all(k in table[owner] for k, owner in foreign.items())
        assert set(foreign) | set(table[n]) == {k for keys in table.values() for k in keys}


def test_planner_and_report_tables_come_from_the_registry():
    from softprop.engines import model_aliases
    from softprop.apps.experiments.common import walled_figure_preset
    from softprop.apps.experiments.walled import engine_labels, markers
    from softprop.apps.sorting import methods, walled_methods

    assert methods() == tuple(ENGINES)
    assert walled_methods() == {n: get(n).method_label for n in walled_engines()}
    assert engine_labels() == {n: get(n).label for n in walled_engines()}
    assert set(markers()) == set(walled_engines())
    assert all(walled_figure_preset(n, q) in get(n).figure_presets for n in walled_engines() for q in (True, False))
    assert model_aliases()["rbc"] == {"stokes": "rbc_stokes"}


def test_unknown_engine_is_a_one_line_error_with_a_suggestion():
    with pytest.raises(ParameterError, match=r"engine: must be one of stokes, lbm, slit.*did you mean 'slit'"):
        get("slitt")
    with pytest.raises(ParameterError, match="method: must be one of"):
        get(["lbm"], "method")


def test_legacy_name_reads_as_its_engine_and_cannot_be_taken():
    assert get("stokesian").name == "stokes" and engines.canonical("stokesian") == "stokes"
    with pytest.raises(ValueError, match="legacy name"):
        engines.register(EngineSpec(name="stokesian", label="x", method_label="x", description="x", walls=False))
    with pytest.raises(ValueError, match="registered already"):
        engines.register(get("slit"))


def test_a_registered_engine_is_listed_and_removed():
    toy = EngineSpec(name="toy", label="toy", method_label="Toy", description="a test's engine", walls=True)
    engines.register(toy)
    try:
        assert "toy" in walled_engines() and get("toy") is toy
    finally:
        engines.unregister("toy")
    assert "toy" not in ENGINES


def test_a_legacy_checkpoint_of_the_stokesian_engine_loads(tmp_path):
    import numpy as np

    from softprop.io import checkpoint

    checkpoint.save(tmp_path / "c.npz", {"x": np.arange(3.0)}, config_hash="h", engine="stokesian")
    arrays, meta = checkpoint.read(tmp_path / "c.npz", engine="stokes")
    assert meta["engine"] == "stokesian" and np.array_equal(arrays["x"], np.arange(3.0))
    with pytest.raises(ValueError, match="not 'lbm'"):
        checkpoint.read(tmp_path / "c.npz", engine="lbm")


def test_a_run_reports_the_engine_key():
    from softprop.api import run

    r = run("minimal", {"periods": 1, "samples_per_period": 40})
    assert r.summary["engine"] == "stokes" and r.summary["method"] == "stokes"


#: engine-name string literals (not docstrings) per module outside softprop/engines/, which may only shrink; the
#: engines' step classes, builders and keys live in their modules under engines/ (issue 39). What is left is not an
#: engine's name: extras.py and lbm/channel.py name the pip extra [lbm]; sickle.py's "stokes" is a figure parameter
#: (its Stokesian overrides' table), validation.py's are result keys, flows/domain.py's DOMAINS ("slit", "duct") the
#: geometry's name
ALLOWED = {"softprop/extras.py": 2, "softprop/lbm/channel.py": 2, "softprop/apps/experiments/sickle.py": 2,
           "softprop/apps/experiments/validation.py": 2, "softprop/flows/domain.py": 1}
NAMES = {"lbm", "slit", "stokes", "stokesian", "bim"}


def engine_literals(path: Path) -> list[int]:
    tree = ast.parse(path.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and n.body
            and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    return [n.lineno for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and n.value in NAMES and id(n) not in docs]


def test_no_new_engine_name_literal_outside_the_registry():
    over = []
    for path in sorted(PKG.rglob("*.py")):
        rel = str(path.relative_to(PKG.parent))
        if rel.startswith("softprop/engines/"):
            continue
        lines = engine_literals(path)
        if len(lines) > ALLOWED.get(rel, 0):
            over.append(f"{rel}: {len(lines)} engine-name literals (allowed {ALLOWED.get(rel, 0)}) at lines {lines}")
    assert not over, ("engine names outside softprop/engines (ask the registry: get(name).walls, "
                      "walled_engines(), DEFAULT_WALLED):\n" + "\n".join(over))


def test_the_ratchet_sees_a_literal():
    probe = PKG.parent.parent / "tests" / "unit" / "test_engine_registry.py"
    assert engine_literals(probe), "the literal scan finds nothing even in this file"
