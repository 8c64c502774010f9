"""Change keys of a case file's text (Case.replace): the edited text is parsed again, so a
replaced case is validated like a loaded one, and the text that run.json records, which the
analysis reads the material and container from, always says what was run.

Only the value of a changed key is rewritten; its comment and every other line stay, and a key
or section the file lacks is added. Values are written as TOML literals.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Mapping

from contactnet.errors import ContactnetError


def toml_value(value: Any, key: str) -> str:
    """A Python value as a TOML literal: bool, int, float, str, lists of them, dicts as inline tables."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ContactnetError(f"{key} = {value} is not a finite number", key, "give a finite number")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)       # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple, set, frozenset)):
        items = sorted(value) if isinstance(value, (set, frozenset)) else value
        return "[" + ", ".join(toml_value(v, key) for v in items) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {toml_value(v, key)}" for k, v in value.items()) + " }"
    raise ContactnetError(f"{key}: a {type(value).__name__} cannot be written in a case file", key,
                          "give a number, a string, true/false, a list or a dict")


def _comment(rest: str) -> str:
    """The '# ...' comment at the end of a value's text, outside strings ('' when none)."""
    quote = None
    for i, ch in enumerate(rest):
        if quote:
            if ch == quote and rest[i - 1] != "\\":
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return rest[i:]
    return ""


def _value_lines(lines: list[str], first: int) -> int:
    """How many lines the value starting on lines[first] spans (an array may continue)."""
    depth, end = 0, first
    for end in range(first, len(lines)):
        code = lines[end]
        code = code[:len(code) - len(_comment(code))]
        depth += code.count("[") + code.count("{") - code.count("]") - code.count("}")
        if depth <= 0:
            break
    return end - first + 1


def _section_span(lines: list[str], section: str) -> tuple[int, int] | None:
    """(first line after the header, end) of [section]; the top level for ''; None when absent."""
    headers = [i for i, line in enumerate(lines) if re.match(r"^\s*\[", line)]
    if not section:
        return 0, headers[0] if headers else len(lines)
    pattern = re.compile(r"^\s*\[\s*" + re.escape(section) + r"\s*\]")
    for n, i in enumerate(headers):
        if pattern.match(lines[i]):
            return i + 1, headers[n + 1] if n + 1 < len(headers) else len(lines)
    return None


def set_key(text: str, dotted_key: str, value: Any) -> str:
    """The case text with `section.key` (or a top-level `key`) set to value."""
    section, _, key = dotted_key.rpartition(".")
    lines = text.splitlines()
    literal = toml_value(value, dotted_key)
    span = _section_span(lines, section)
    if span is None:
        lines += ["", f"[{section}]", f"{key} = {literal}"]
        return "\n".join(lines) + "\n"
    start, end = span
    pattern = re.compile(r"^(\s*)" + re.escape(key) + r"\s*=(.*)$")
    for i in range(start, end):
        found = pattern.match(lines[i])
        if found:
            count = _value_lines(lines, i)
            comment = _comment(lines[i + count - 1]) if count > 1 else _comment(found.group(2))
            lines[i:i + count] = [f"{found.group(1)}{key} = {literal}" + (f"  {comment}" if comment else "")]
            return "\n".join(lines) + "\n"
    # a new key goes after the section's last non-blank line
    at = end
    while at > start and not lines[at - 1].strip():
        at -= 1
    lines.insert(at, f"{key} = {literal}")
    return "\n".join(lines) + "\n"


def edit_text(text: str, changes: Mapping[str, Any]) -> str:
    """The case text with every dotted key of `changes` set (see set_key)."""
    for dotted_key, value in changes.items():
        text = set_key(text, dotted_key, value)
    return text
