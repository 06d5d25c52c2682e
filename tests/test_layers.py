"""The import graph of ``meshless`` is layered: no module imports one of a higher layer, the
method families of the hydro engine do not import each other, and there is no import cycle.

Layers, lowest first (ARCHITECTURE: engine primitives < flavours < run < studies/CLI):

0. ground: geometry, kernels, progress, metrics, timestepping, io, errors
1. point-set tools: neighbors, particles, estimators, mls
2. references: reference.riemann, reference.fem, reference.acoustic, reference.grid (the pyro
   adapter: the problem passes its initial profile and metric)
3. engine primitives: hydro.state, eos, viscosity, external, pairkernels, pairlist, scheme,
   stages, defaults
4. families: hydro.sph, hydro.mfm, hydro.efg, problems, galerkin (none imports another)
5. the engine: hydro.steploop, integrate, checkpoint, run, hydro (the package)
6. front ends: study, report, plot, testing, cli

Imports inside functions count: a lazy import is still a dependency.  The check reads the
source (``ast``), so it runs without importing anything.
"""
from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "meshless"

#: module prefix -> layer; the longest matching prefix decides
LAYERS = {
    "meshless": 0, "meshless.geometry": 0, "meshless.kernels": 0, "meshless.progress": 0,
    "meshless.metrics": 0, "meshless.timestepping": 0, "meshless.io": 0, "meshless.errors": 0,
    "meshless.neighbors": 1, "meshless.particles": 1, "meshless.estimators": 1,
    "meshless.mls": 1,
    "meshless.reference": 2, "meshless.reference.riemann": 2, "meshless.reference.fem": 2,
    "meshless.reference.acoustic": 2, "meshless.reference.grid": 2,
    "meshless.hydro.state": 3, "meshless.hydro.eos": 3, "meshless.hydro.viscosity": 3,
    "meshless.hydro.pairkernels": 3, "meshless.hydro.pairlist": 3, "meshless.hydro.scheme": 3,
    "meshless.hydro.external": 3, "meshless.hydro.stages": 3, "meshless.hydro.defaults": 3,
    "meshless.hydro.sph": 4, "meshless.hydro.mfm": 4, "meshless.hydro.efg": 4,
    "meshless.problems": 4, "meshless.galerkin": 4,
    "meshless.hydro": 5, "meshless.hydro.steploop": 5, "meshless.hydro.integrate": 5,
    "meshless.hydro.checkpoint": 5, "meshless.hydro.run": 5,
    "meshless.study": 6, "meshless.report": 6, "meshless.plot": 6, "meshless.testing": 6,
    "meshless.cli": 6, "meshless.cli_run": 6, "meshless.__main__": 6,
}
#: the families of layer 4: a module of one never imports a module of another
FAMILIES = ("meshless.hydro.sph", "meshless.hydro.mfm", "meshless.hydro.efg",
            "meshless.problems", "meshless.galerkin")


def layer(module: str) -> int:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in LAYERS:
            return LAYERS[name]
    raise KeyError(f"module {module!r} has no layer: add it to LAYERS in tests/test_layers.py")


def family(module: str):
    return next((f for f in FAMILIES if module == f or module.startswith(f + ".")), None)


def module_sources(root=ROOT) -> dict:
    """{dotted module name: source text} of every module under ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path.read_text()
    return out


def imports(name: str, source: str, known: set) -> set:
    """The meshless modules ``name`` imports (``from a import b`` counts a.b when b is a module)."""
    tree = ast.parse(source)
    package = name if name in known and any(k.startswith(name + ".") for k in known) else \
        name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                pkg = pkg[:len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            found.add(base)
            for a in node.names:
                if f"{base}.{a.name}" in known:
                    found.add(f"{base}.{a.name}")
    return {m for m in found if m == "meshless" or m.startswith("meshless.")}


def violations(sources: dict) -> list[str]:
    """Every import that goes up a layer or across families, and every cycle (as text)."""
    known = set(sources)
    graph = {name: imports(name, src, known) - {name} for name, src in sources.items()}
    bad = []
    for name, targets in sorted(graph.items()):
        for t in sorted(targets):
            if t == "meshless" or name == "meshless":
                continue        # the package's own lazy re-exports
            if name.startswith(t + "."):
                continue        # a module importing its own package (its __init__)
            if layer(t) > layer(name):
                bad.append(f"{name} (layer {layer(name)}) imports {t} (layer {layer(t)})")
            ft, fn = family(t), family(name)
            if ft and fn and ft != fn:
                bad.append(f"{name} imports {t}: families {fn} and {ft} must not import each other")
    # cycles among modules that are not packages importing their own children
    state = {}

    def visit(n, stack):
        state[n] = 1
        for t in graph.get(n, ()):
            if t not in graph or t.startswith(n + ".") or n.startswith(t + "."):
                continue
            if state.get(t) == 1:
                bad.append("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t, stack + [t])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])
    return bad


def test_every_module_has_a_layer():
    missing = []
    for name in module_sources():
        try:
            layer(name)
        except KeyError:
            missing.append(name)
    assert missing == []


def test_imports_are_layered():
    assert violations(module_sources()) == []


@pytest.mark.parametrize("module, planted, expect", [
    ("meshless.hydro.state", "from meshless.hydro import run\n", "imports meshless.hydro.run"),
    ("meshless.kernels", "import meshless.neighbors\n", "imports meshless.neighbors"),
    ("meshless.hydro.mfm.scheme", "from meshless.hydro.sph import volume_element\n",
     "families meshless.hydro.mfm and meshless.hydro.sph"),
    ("meshless.hydro.pairkernels", "def f():\n    from meshless.hydro import integrate\n",
     "imports meshless.hydro.integrate"),
])
def test_a_planted_import_is_caught(module, planted, expect):
    sources = module_sources()
    sources[module] = sources[module] + "\n" + planted
    found = violations(sources)
    assert any(expect in v for v in found), found
