"""A case's identity: its normalised content (every value after defaults, nothing from the file's
spelling) and a hash of it, plus the differences between two such contents in words.

Two cases with equal hashes describe the same scene: a run made from one may stand for the
other. The name, the description and the source file are labels, not content: they are left out
of the hash, so renaming a case does not invalidate its runs, while any physical change does.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from typing import Any

import numpy as np

from contactnet.case.model import Case, Container

# fields that label a case without changing what is simulated
LABEL_FIELDS = ("name", "description", "source", "text")
# fields added after cases were first hashed: at their default they are left out, so that the
# hash of every earlier case (and the reuse of its runs) stays as it was
LATER_FIELDS = {Case: {"mixture": None, "settlement": None}, Container: {"walls": "primitive", "mesh": None, "mesh_file": None}}


def _at_default(value: Any, default: Any) -> bool:
    return value is None if default is None else value == default


def _plain(value: Any) -> Any:
    """JSON-ready form of a case value: dataclasses as dicts, sets sorted, floats exact (repr)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        later = LATER_FIELDS.get(type(value), {})
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not (f.name in later and _at_default(getattr(value, f.name), later[f.name]))}
    if isinstance(value, np.ndarray):
        # a mesh's points and triangles: their bytes identify them (any change of the file changes it)
        return hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
    if isinstance(value, (frozenset, set)):
        return sorted(_plain(v) for v in value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, float):
        # repr keeps every bit; inf/nan have no JSON literal
        return repr(value) if not math.isfinite(value) else value
    if hasattr(value, "__fspath__"):
        return str(value)
    return value


def normalised_case(case: Case) -> dict[str, Any]:
    """Every field of the case after defaults, as plain JSON values, labels left out."""
    later = LATER_FIELDS[Case]
    return {f.name: _plain(getattr(case, f.name)) for f in dataclasses.fields(case)
            if f.name not in LABEL_FIELDS and not (f.name in later and _at_default(getattr(case, f.name), later[f.name]))}


def case_hash(case: Case) -> str:
    """SHA-256 (first 16 hex digits) of the normalised case: equal for equal scenes."""
    text = json.dumps(normalised_case(case), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for k, v in data.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: data}


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """What changed between two normalised cases, one line per key: `particles.friction 0.3 → 0.9`."""
    a, b = _flatten(old), _flatten(new)
    lines = []
    for key in sorted(set(a) | set(b)):
        if a.get(key, "<absent>") != b.get(key, "<absent>"):
            lines.append(f"{key} {a.get(key, '<absent>')} → {b.get(key, '<absent>')}")
    return lines
