"""The package's import graph: layers point down, no cycles, no private names across modules.

Every import is counted, also those inside functions (a lazy import hides a cycle from the interpreter, not
from the design). Layers (docs/architecture.md): base -> kernels -> run core -> experiments / sorting -> cli.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PKG = SRC / "softprop"

LAYERS = {
    0: ("softprop", "softprop.errors", "softprop.hashing", "softprop.units", "softprop.progress", "softprop.data"),
    1: ("softprop.engines.registry", "softprop.engines.protocol", "softprop.flows", "softprop.models", "softprop.hydro", "softprop.lbm.channel",
        "softprop.lbm.ibm", "softprop.lbm.drive", "softprop.lbm", "softprop.analysis", "softprop.theory"),
    # the engines' modules (step class + build) sit with the run core: they read the config and the loop's
    # settings; the registry and the protocol types below them are what the kernels' layer may see
    2: ("softprop.engines", "softprop.core", "softprop.io", "softprop.config", "softprop.core.simulate", "softprop.lbm.run", "softprop.core.sweep",
        "softprop.core.points", "softprop.api", "softprop.config.lattice", "softprop.config.walled_models"),
    3: ("softprop.apps",),
    4: ("softprop.cli", "softprop.__main__"),
}


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def layer(mod: str) -> int:
    best, found = -1, None
    for lv, prefixes in LAYERS.items():
        for pre in prefixes:
            if (mod == pre or mod.startswith(pre + ".")) and len(pre) > best:
                best, found = len(pre), lv
    assert found is not None, f"{mod} is in no layer of test_layers.LAYERS (add it, and to docs/architecture.md)"
    return found


def resolve(name: str) -> str | None:
    """The module of the package that ``name`` (a module or a module attribute) refers to."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def imports(mod: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) of every softprop import in ``mod``."""
    tree = ast.parse(MODULES[mod].read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("softprop"):
                    out.append((resolve(a.name), None, node.lineno))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.startswith("softprop"):
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                if sub in MODULES:
                    out.append((sub, None, node.lineno))
                else:
                    out.append((resolve(node.module), a.name, node.lineno))
    return [(m, n, ln) for m, n, ln in out if m is not None and m != mod]


GRAPH = {m: imports(m) for m in MODULES}


def test_every_module_has_a_layer():
    for m in MODULES:
        layer(m)


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_imports_point_down(mod):
    for dep, _, line in GRAPH[mod]:
        # a package's __init__ may name its own submodules
        if mod and dep.startswith(mod + ".") and MODULES[mod].name == "__init__.py":
            continue
        assert layer(dep) <= layer(mod), f"{mod}:{line} imports {dep} (layer {layer(dep)} above {layer(mod)})"


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_no_private_names_across_modules(mod):
    for dep, name, line in GRAPH[mod]:
        private = name is not None and name.startswith("_") and not (name.startswith("__") and name.endswith("__"))
        assert not private, f"{mod}:{line} imports the private {dep}.{name}"


def test_core_imports_neither_cli_nor_experiments():
    for mod in MODULES:
        if layer(mod) <= 2:
            for dep, _, line in GRAPH[mod]:
                assert not dep.startswith(("softprop.cli", "softprop.apps.experiments")), f"{mod}:{line} imports {dep}"


def test_no_import_cycles():
    edges = {m: {d for d, _, _ in GRAPH[m] if not (MODULES[m].name == "__init__.py" and d.startswith(m + "."))}
             for m in MODULES}
    # package __init__ files are imported with their submodules; count only real module-to-module edges
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(edges[m]):
            if state.get(d) == 1:
                cycle = stack[stack.index(d):] + [d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(MODULES):
        if m not in state:
            visit(m)


def test_the_graph_walk_sees_module_and_lazy_imports():
    """The checks above are not vacuous: the walk finds top-level, lazy and from-imports."""
    deps = {d for d, _, _ in GRAPH["softprop.core.simulate"]}
    assert {"softprop.core.execute", "softprop.config"} <= deps
    assert any(n == "StokesianSystem" for _, n, _ in GRAPH["softprop.engines.stokes"])
    # lazy (function-level) imports count too
    assert "softprop.core.execute" in {d for d, _, _ in GRAPH["softprop.api"]}


def test_no_engine_name_compared_outside_the_registry():
    """A new engine touches its module, its config keys and its registry entry only: no code compares an
    engine's name (``engine.name == "lbm"``, ``cfg.engine == "slit"``) outside the engines' own modules."""
    names = {"lbm", "slit", "stokes", "stokesian", "bim"}
    bad = []
    for mod, path in MODULES.items():
        if mod.startswith("softprop.engines."):
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if not isinstance(node, ast.Compare):
                continue
            sides = [node.left, *node.comparators]
            lits = [s for s in sides if isinstance(s, ast.Constant) and s.value in names]
            if lits and any("engine" in ast.unparse(s) for s in sides if s not in lits):
                bad.append(f"{mod}:{node.lineno}: {ast.unparse(node)}")
    assert not bad, "engine names compared outside the registry:\n" + "\n".join(bad)
