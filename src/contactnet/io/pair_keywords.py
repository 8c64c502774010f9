"""Meaning of the c_ID[k] columns of a `compute pair/gran/local` dump.

LIGGGHTS writes the quantities of pair/gran/local in an order fixed by its source
(`compute_pair_gran_local.cpp`, `add_pair`), whatever order the user lists the keywords in,
and `dump local` names them only `c_ID[1] c_ID[2] ...`. So the meaning of column k follows
from the keyword set alone; this module holds that mapping and turns an ENTRIES header
into column names.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence

from contactnet.errors import ContactnetError

# LIGGGHTS 3.8.0 order (checked with the Debian binary: `pos id force delta` gives 13 columns,
# `delta pos` gives pos first, no keyword at all gives 25). `history` has as many values as
# the pair style keeps (dnum); 3 is the `tangential history` model this project uses.
PAIR_KEYWORD_COLUMNS: dict[str, tuple[str, ...]] = {
    "pos": ("xi", "yi", "zi", "xj", "yj", "zj"),
    "vel": ("vxi", "vyi", "vzi", "vxj", "vyj", "vzj"),
    "id": ("id_i", "id_j", "periodic"),
    "force": ("fx", "fy", "fz"),
    "force_normal": ("fnx", "fny", "fnz"),
    "force_tangential": ("ftx", "fty", "ftz"),
    "torque": ("tqx", "tqy", "tqz"),
    "torque_normal": ("tqnx", "tqny", "tqnz"),
    "torque_tangential": ("tqtx", "tqty", "tqtz"),
    "history": ("hist1", "hist2", "hist3"),
    "contactArea": ("contact_area",),
    "delta": ("delta",),
    "contactPoint": ("cpx", "cpy", "cpz"),
    "ms_id": ("ms_id_i", "ms_id_j"),
    "heatFlux": ("heat_flux",),
}

# What `compute ID all pair/gran/local` stores when no keyword is given.
DEFAULT_KEYWORDS: tuple[str, ...] = ("pos", "vel", "id", "force", "torque", "history", "contactArea")

# Keywords whose values are ids or flags: read as integers, never rounded.
INTEGER_KEYWORDS = frozenset({"id", "ms_id"})

_COMPUTE_REF = re.compile(r"c_([A-Za-z0-9_]+)\[(\d+)\]")
_COLUMN_KEYWORD = {col: kw for kw, cols in PAIR_KEYWORD_COLUMNS.items() for col in cols}

PAIR_KEYWORDS_FIX = ("pass the keywords of your compute pair/gran/local, in any order, e.g. "
                     "`--pair-keywords pos,id,force,delta` (keywords=['pos','id','force','delta']), "
                     "or a run folder with run.json")


def normalize_keywords(keywords: Sequence[str] | str) -> tuple[str, ...]:
    """Return the keyword set in LIGGGHTS's fixed order, validated.

    Accepts a sequence or one comma/space separated string ("pos,id,force,delta"). An empty
    set means what LIGGGHTS stores by default (no keyword on the compute line).
    """
    words = re.split(r"[,\s]+", keywords) if isinstance(keywords, str) else list(keywords)
    given = {str(w).strip() for w in words if str(w).strip()}
    unknown = sorted(given - PAIR_KEYWORD_COLUMNS.keys())
    if unknown:
        raise ContactnetError(f"unknown compute pair/gran/local keyword(s): {', '.join(unknown)}",
                              fix=_unknown_fix(unknown))
    if not given:
        return DEFAULT_KEYWORDS
    return tuple(kw for kw in PAIR_KEYWORD_COLUMNS if kw in given)


def _unknown_fix(unknown: list[str]) -> str:
    hints = [f"'{w}' -> '{m[0]}'" for w in unknown
             if (m := difflib.get_close_matches(w, PAIR_KEYWORD_COLUMNS, n=1))]
    known = "valid keywords: " + ", ".join(PAIR_KEYWORD_COLUMNS)
    return f"did you mean {', '.join(hints)}? {known}" if hints else known


def pair_columns(keywords: Sequence[str] | str) -> list[str]:
    """Column names, in LIGGGHTS's fixed order, that a keyword set of pair/gran/local yields.

    The user's keyword order does not matter: ['delta', 'pos'] gives the six pos columns first.
    Example: ['pos','id','force','delta'] -> ['xi','yi','zi','xj','yj','zj','id_i','id_j',
    'periodic','fx','fy','fz','delta'].
    """
    return [col for kw in normalize_keywords(keywords) for col in PAIR_KEYWORD_COLUMNS[kw]]


def describe_keywords(keywords: Sequence[str]) -> str:
    """'pos(6) id(3) force(3) delta(1) = 13 columns' for error messages."""
    parts = [f"{kw}({len(PAIR_KEYWORD_COLUMNS[kw])})" for kw in keywords]
    return f"{' '.join(parts)} = {sum(len(PAIR_KEYWORD_COLUMNS[kw]) for kw in keywords)} columns"


def keywords_from_names(names: Sequence[str]) -> tuple[str, ...] | None:
    """The keyword set whose column names the header spells out, or None if it does not.

    Our own writer names the columns (xi yi zi ... delta), so such a dump needs no keywords.
    Every name must belong to a keyword, and every keyword must be complete.
    """
    if not names or any(n not in _COLUMN_KEYWORD for n in names) or len(set(names)) != len(names):
        return None
    found = {_COLUMN_KEYWORD[n] for n in names}
    if sum(len(PAIR_KEYWORD_COLUMNS[kw]) for kw in found) != len(names):
        return None
    return tuple(kw for kw in PAIR_KEYWORD_COLUMNS if kw in found)


def _compute_indices(names: Sequence[str]) -> list[int] | None:
    """[k, ...] if every name is c_ID[k] of one compute ID, else None."""
    matches = [_COMPUTE_REF.fullmatch(n) for n in names]
    if not matches or not all(matches) or len({m.group(1) for m in matches}) != 1:
        return None
    return [int(m.group(2)) for m in matches]


def resolve_entry_names(names: Sequence[str], keywords: Sequence[str] | str | None,
                        where: str) -> list[str]:
    """Turn the names of an `ITEM: ENTRIES` header into our column names.

    With keywords=None the header must already name its columns (our writer's dumps);
    c_ID[k] headers then raise, asking for the keywords. With keywords, a c_ID[1..m] header
    must have exactly as many columns as the keyword set implies, and a named header must
    match the keyword set.
    """
    named = keywords_from_names(names)
    if keywords is None:
        if named is not None:
            return list(names)
        raise ContactnetError(
            f"the dump local columns ({_preview(names)}) do not say which quantity they hold",
            where, fix=PAIR_KEYWORDS_FIX)
    wanted = normalize_keywords(keywords)
    if named is not None:
        if named != wanted:
            raise ContactnetError(
                f"the dump names its columns for keywords {','.join(named)}, "
                f"but keywords {','.join(wanted)} were given", where,
                fix="drop the keywords (the header names the columns) or pass the matching ones")
        return list(names)
    return _names_for_compute_columns(names, wanted, where)


def _names_for_compute_columns(names: Sequence[str], wanted: tuple[str, ...], where: str) -> list[str]:
    expected = pair_columns(wanted)
    indices = _compute_indices(names)
    if indices is None:
        raise ContactnetError(
            f"cannot map the dump local columns ({_preview(names)}) to compute pair/gran/local "
            "quantities: expected c_ID[1] c_ID[2] ... of one compute", where,
            fix="dump all columns of the compute in order: dump ID all local N file c_ID[1] c_ID[2] ...")
    if len(names) != len(expected):
        raise ContactnetError(
            f"the dump has {len(names)} columns, but the keyword set {','.join(wanted)} "
            f"implies {len(expected)}: {describe_keywords(wanted)}", where,
            fix="pass the exact keywords of the compute pair/gran/local line (history counts "
                "3 values, as with `tangential history`), and dump all of its columns")
    if indices != list(range(1, len(names) + 1)):
        raise ContactnetError(
            f"the dump local columns are not c_ID[1] .. c_ID[{len(names)}] in order ({_preview(names)})",
            where, fix="dump all columns of the compute in order: c_ID[1] c_ID[2] ...")
    return expected


def _preview(names: Sequence[str], limit: int = 6) -> str:
    shown = " ".join(names[:limit])
    return shown + (f" ... ({len(names)} in all)" if len(names) > limit else "") if names else "none"
