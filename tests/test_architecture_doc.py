"""docs/architecture.md is generated from the code: it lists every module with its docstring's
first line, layer by layer, and it must equal what docs/make_architecture.py writes now."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("make_architecture", ROOT / "docs" / "make_architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_committed_page_is_what_the_code_generates():
    script = _script()
    assert (ROOT / "docs" / "architecture.md").read_text() == script.document(), (
        "docs/architecture.md is stale: run  python docs/make_architecture.py  and commit it")


def test_every_module_of_the_package_is_on_the_page():
    script = _script()
    listed = {name for units in script.LAYERS for unit in units for name, _ in script.unit_modules(unit)}
    src = ROOT / "src" / "contactnet"
    for path in src.rglob("*.py"):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts == ["__init__"]:
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
        assert ".".join(["contactnet", *parts]) in listed, f"{path} belongs to no layer of docs/make_architecture.py"
