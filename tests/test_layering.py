"""The layers of the code as the architecture notes draw them, read from the sources with ``ast``.

``games -> engine``, ``training -> engine``, ``eval -> engine``, ``scripts -> everything``: the engine
imports nothing above it, training never imports eval (the trainer is handed its evaluation), games
never import training (the ``Learner`` protocol and ``EpisodeStats`` live in the engine), nothing but
scripts imports scripts, and no package's modules import each other in a loop at module level.
Imports inside functions count for the layers; only module-level imports make a cycle.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("engine", "games", "training", "eval", "scripts")

# package -> the packages it must not import (at module level or inside a function)
FORBIDDEN = {
    "engine": {"training", "eval", "games", "scripts"},
    "training": {"eval", "scripts", "games"},
    "games": {"training", "eval", "scripts"},
    "eval": {"scripts"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(path: Path, module: str) -> list[tuple[str, bool]]:
    """(imported module, at module level?) for every import in the file, relative ones resolved."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    top_level = {id(node) for node in tree.body}
    for node in tree.body:   # imports under a module-level if/try still run at import time
        if isinstance(node, (ast.If, ast.Try)):
            top_level |= {id(n) for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, id(node) in top_level) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            # ``from pkg import name`` may import the submodule pkg.name
            out.append((base, id(node) in top_level))
            out += [(f"{base}.{a.name}", id(node) in top_level) for a in node.names]
    return out


MODULES = _modules()
IMPORTS = {m: _imports(p, m) for m, p in MODULES.items()}


def _project_module(name: str) -> str | None:
    """The project module that an imported name refers to (a package or a module), or None."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_a_layer_imports_nothing_above_it(package):
    wrong = sorted({f"{m} imports {name}" for m, imports in IMPORTS.items() if m.split(".")[0] == package
                    for name, _ in imports if name.split(".")[0] in FORBIDDEN[package]})
    assert not wrong, "\n".join(wrong)


def test_nothing_but_scripts_imports_scripts():
    wrong = sorted({f"{m} imports {name}" for m, imports in IMPORTS.items() if not m.startswith("scripts")
                    for name, _ in imports if name.split(".")[0] == "scripts"})
    assert not wrong, "\n".join(wrong)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_inside_a_package():
    graph: dict[str, set[str]] = {}
    for m, imports in IMPORTS.items():
        package = m.split(".")[0]
        for name, top in imports:
            target = _project_module(name)
            # a package's __init__ is not a step of a cycle between its own modules
            if top and target and target != m and target.split(".")[0] == package and target != package \
                    and not MODULES[target].name == "__init__.py":
                graph.setdefault(m, set()).add(target)
    assert not _cycles(graph), "\n".join(" <-> ".join(c) for c in _cycles(graph))


def test_the_reader_sees_the_imports_it_checks():
    """Guard against a reader that finds nothing: known imports are seen, function-level ones too."""
    assert ("engine.game", True) in IMPORTS["eval.arena"]
    assert any(not top for name, top in IMPORTS["scripts.arena"] if name.startswith("eval."))
