"""The package layering of ../shared/DESIGN.md, checked on the import graph of the source.

Lower layers never import higher ones (case, io <- physics <- engines <- analysis <- study,
paper <- commands), imports inside functions included, and no two modules import each other
through any chain. The graph is read with `ast` from the files, so a late import cannot hide
an edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

def _load_layers() -> dict[str, int]:
    """The layers as docs/architecture.md states them (docs/make_architecture.py holds them):
    one definition serves the page and this contract. Equal layers may import each other only
    within one package (study and paper are peers and stay independent of each other)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_architecture", SRC.parent / "docs" / "make_architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    layers = {unit: level for level, units in enumerate(module.LAYERS) for unit in units}
    layers["__init__"] = 0
    return layers


LAYERS = _load_layers()


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """module -> the contactnet modules it imports (anywhere in the file)."""
    modules = {module_name(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges: set[str] = set()
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    pkg = name.split(".") if is_package else name.split(".")[:-1]
                    pkg = pkg[: len(pkg) - (node.level - 1)]
                    base = ".".join(pkg + ([base] if base else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            for t in targets:
                if t in modules and t != name:
                    edges.add(t)
        graph[name] = edges
    return graph


def layer_of(module: str) -> tuple[str, int]:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    assert top in LAYERS, f"{module}: the top-level part {top!r} has no layer in this test; give it one"
    return top, LAYERS[top]


def test_every_module_has_a_layer():
    for module in import_graph():
        layer_of(module)


def test_lower_layers_never_import_higher_ones():
    bad = []
    for module, edges in import_graph().items():
        top, layer = layer_of(module)
        for target in edges:
            ttop, tlayer = layer_of(target)
            if tlayer > layer or (tlayer == layer and ttop != top and layer > 0):
                bad.append(f"{module} (layer {layer}, {top}) imports {target} (layer {tlayer}, {ttop})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycles():
    graph = import_graph()
    # a package's __init__ re-exporting its own modules is not a cycle of concern: drop the
    # edges from a package to its own submodules before looking for cycles
    pruned = {m: {t for t in e if not t.startswith(m + ".")} for m, e in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(pruned[m]):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(pruned):
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("planted", ["contactnet.analysis.pipeline", "contactnet.study.runner"])
def test_the_checker_sees_a_planted_upward_import(planted, tmp_path, monkeypatch):
    """The checker itself can fail: an upward import planted into a copy of io is reported."""
    import shutil
    copy = tmp_path / "src"
    shutil.copytree(SRC, copy)
    target = copy / "contactnet" / "io" / "frames.py"
    target.write_text(target.read_text() + f"\n\ndef _late():\n    import {planted}  # planted\n")
    monkeypatch.setattr(__import__(__name__), "SRC", copy)
    with pytest.raises(AssertionError, match="io.frames"):
        test_lower_layers_never_import_higher_ones()
