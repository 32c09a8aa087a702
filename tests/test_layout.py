"""The package's layout: no import circles, and nothing below the facade knows the facade.

The import graph is read from the sources (every ``import`` and ``from ... import`` of a
``smarpod_pin`` module, at module level, under ``TYPE_CHECKING`` or inside a function),
so a circle cannot hide in a function body or a type-checking block.
"""

from __future__ import annotations

import ast
import re
from importlib import resources
from pathlib import Path

import smarpod_pin

#: Modules (and packages, with their submodules) above the facade: they may take a SmarPod.
ABOVE_FACADE = ("smarpod_pin.robot", "smarpod_pin.cli", "smarpod_pin.__main__", "smarpod_pin.thesis",
                "smarpod_pin.singularity_plots", "smarpod_pin.calibration", "smarpod_pin.virtual")


def _above(name: str) -> bool:
    return name == "smarpod_pin" or any(name == a or name.startswith(a + ".") for a in ABOVE_FACADE)


def _modules() -> dict[str, Path]:
    root = Path(str(resources.files(smarpod_pin)))
    out = {}
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).with_suffix("")
        parts = ["smarpod_pin", *rel.parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The ``smarpod_pin`` modules that module ``name`` imports, anywhere in its source."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            # "from . import x" imports the submodule x when there is one
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _is_package_parent(a: str, b: str) -> bool:
    """``a`` is a package whose ``__init__`` re-exports its submodule ``b``."""
    return b.startswith(a + ".")


def test_no_import_circles():
    graph = _graph()
    # A package's __init__ importing its own submodules is no circle of concepts; drop those edges.
    edges = {a: {b for b in bs if not _is_package_parent(a, b)} for a, bs in graph.items()}
    seen: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(n: str) -> None:
        seen[n] = 1
        stack.append(n)
        for m in sorted(edges.get(n, ())):
            if seen.get(m) == 1:
                cycles.append([*stack[stack.index(m):], m])
            elif m not in seen:
                visit(m)
        stack.pop()
        seen[n] = 2

    for n in sorted(edges):
        if n not in seen:
            visit(n)
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_nothing_below_the_facade_imports_it():
    graph = _graph()
    below = [n for n in graph if not _above(n)]
    assert "smarpod_pin.dgm.solver" in below and "smarpod_pin.preview.scene" in below
    offenders = sorted(n for n in below if "smarpod_pin.robot" in graph[n])
    assert not offenders, f"modules below the facade import smarpod_pin.robot: {offenders}"
    takes_facade = re.compile(r"robot: object|:\s*SmarPod\b|->\s*SmarPod\b|\bSmarPod\(")
    for n in below:  # not duck-typed either: no "robot: object" or SmarPod parameter, return, call
        src = _modules()[n].read_text(encoding="utf-8")
        assert not takes_facade.search(src), f"{n} takes or builds the facade"
