"""The import graph runs one way: config -> excitation/model/contact -> _kernels -> analysis -> rules ->
study/monitoring -> report -> api -> cli. Every ``import`` of every module (also the ones inside functions) is
parsed with ast. Within a layer there are no cycles either (between modules, and between the packages), and no
module imports another module's private (underscore) names."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import settlecheck

PACKAGE = Path(settlecheck.__file__).parent

LAYERS = [
    ("base", ["settlecheck", "settlecheck.errors", "settlecheck.units", "settlecheck._resources"]),
    ("config", ["settlecheck.config"]),
    ("excitation/model", ["settlecheck.excitation", "settlecheck.model", "settlecheck.contact"]),
    ("_kernels", ["settlecheck._kernels"]),
    ("analysis", ["settlecheck.analysis", "settlecheck.bench", "settlecheck.bench_cli"]),
    ("rules", ["settlecheck.rules"]),
    ("study", ["settlecheck.study", "settlecheck.results", "settlecheck.monitoring", "settlecheck.deformation_study"]),
    ("report", ["settlecheck.report"]),
    ("api", ["settlecheck.api"]),
    ("cli", ["settlecheck.cli", "settlecheck.__main__"]),
]


def layer_of(module: str) -> int:
    """Index of the layer of a module (the most specific prefix wins)."""
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            matches = module == p or (p != "settlecheck" and module.startswith(p + "."))
            if matches and len(p) > best_len:
                best, best_len = i, len(p)
    if best is None:
        raise AssertionError(f"module {module} has no layer; add it to LAYERS")
    return best


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_module(name: str) -> bool:
    p = PACKAGE.parent.joinpath(*name.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def imported_modules(path: Path) -> set[str]:
    """settlecheck modules imported anywhere in a file; ``from pkg import name`` counts as ``pkg.name``
    when that is a module and as ``pkg`` otherwise."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "settlecheck"}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            if node.module is None or node.module.split(".")[0] != "settlecheck":
                continue
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if _is_module(sub) else node.module)
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_layer():
    for path in MODULES:
        layer_of(module_name(path))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_run_one_way(path):
    me = module_name(path)
    mine = layer_of(me)
    for dep in imported_modules(path):
        theirs = layer_of(dep)
        assert theirs <= mine, f"{me} ({LAYERS[mine][0]}) imports {dep} ({LAYERS[theirs][0]}): against the layer order"


def test_the_check_can_fail(tmp_path):
    """The parser sees an upward import inside a function."""
    f = tmp_path / "bad.py"
    f.write_text("def f():\n    from settlecheck.report.render import render_html\n")
    deps = imported_modules(f)
    assert deps == {"settlecheck.report.render"} and layer_of("settlecheck.report.render") > layer_of(
        "settlecheck.analysis.sweep"
    )


def _graph() -> dict[str, set[str]]:
    """Module import graph of the package (every import, also inside functions), modules only."""
    return {module_name(p): {d for d in imported_modules(p) if d != module_name(p)} for p in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _package(module: str) -> str:
    """The package a module belongs to below ``settlecheck`` (``settlecheck.model.rail`` -> ``settlecheck.model``;
    top-level modules are their own package)."""
    parts = module.split(".")
    return ".".join(parts[:2])


# ``settlecheck/__init__.py`` re-exports the API lazily; the version modules import ``settlecheck`` for its
# version only, so the package itself is no node of the cycle check
ROOT = "settlecheck"


def test_no_import_cycles_between_modules():
    graph = {m: deps - {ROOT} for m, deps in _graph().items() if m != ROOT}
    assert _cycles(graph) == []


def test_no_import_cycles_between_packages():
    """Within a layer the packages import one way too (e.g. the model may use the line geometry, but then the
    excitation may not use the model and be used by it)."""
    pkg: dict[str, set[str]] = {}
    for m, deps in _graph().items():
        if m == ROOT:
            continue
        pkg.setdefault(_package(m), set()).update(_package(d) for d in deps if d != ROOT and _package(d) != _package(m))
    assert _cycles(pkg) == []


def _private_imports(path: Path) -> list[str]:
    """``from settlecheck.x import _name`` of a private name of another module (a module's own private
    helpers are its own business; a private *module* imported by its package, e.g. ``_kernels``, is fine)."""
    me = _name_of(path)
    bad = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "settlecheck":
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                if a.name.startswith("_") and not a.name.startswith("__") and not _is_module(sub) and node.module != me:
                    bad.append(f"{me}: from {node.module} import {a.name}")
    return bad


def test_no_private_names_imported_across_modules():
    bad = [b for p in MODULES for b in _private_imports(p)]
    assert bad == []


def test_the_cycle_and_private_checks_can_fail(tmp_path):
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    f = tmp_path / "bad.py"
    f.write_text("from settlecheck.analysis.simulate import _secret\nfrom settlecheck import _kernels\n")
    assert _private_imports(f) == ["bad: from settlecheck.analysis.simulate import _secret"]


def _name_of(path: Path) -> str:
    """Module name of a file of the package; the file's stem outside it (the self-tests)."""
    try:
        return module_name(path)
    except ValueError:
        return path.stem
