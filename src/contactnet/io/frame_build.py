"""Named columns to AtomFrame/ContactFrame, with the checks every format shares.

Text and VTK readers both end here, so an id that is not an integer, a repeated atom id, a
missing column or a radius that is not positive is refused alike, at the row it is in.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError, locate
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.io.pair_keywords import INTEGER_KEYWORDS, PAIR_KEYWORD_COLUMNS
from contactnet.io.problems import FIX_CORRUPT, FIX_IDS

# float64 holds every integer exactly up to 2**53; beyond that an id could be off by one.
_MAX_EXACT_INT = 2.0**53


@dataclass(frozen=True)
class RowLocator:
    """Names the place of a row in error messages: a file line for text, a point for VTK."""

    path: Path
    timestep: int | None
    first_line: int | None = None
    unit: str = "row"

    def label(self, row: int) -> str:
        if self.first_line is not None:
            return f"line {self.first_line + row}"
        return f"{self.unit} {row}"

    def where(self, row: int | None = None) -> str:
        """The row's place; without a row, the frame (for text: its column-names line)."""
        if self.first_line is not None:
            line = self.first_line - 1 if row is None else self.first_line + row
            return locate(self.path, line=line, timestep=self.timestep)
        base = locate(self.path, timestep=self.timestep)
        return base if row is None else f"{base}, {self.unit} {row}"


@dataclass(frozen=True)
class Box:
    """BOX BOUNDS of a frame: (3, 2) bounds as printed, tilt (xy, xz, yz) or None, flags."""

    bounds: np.ndarray
    tilt: np.ndarray | None
    flags: str


def as_integers(values: np.ndarray, name: str, rows: RowLocator) -> np.ndarray:
    """Values as int64, refusing any that are not whole numbers (ids are never rounded)."""
    with np.errstate(invalid="ignore"):  # NaN, inf and values beyond int64 cast to garbage...
        ints = values.astype(np.int64)
        bad = ints != values  # ...which differs from them, as a fraction does
    if bad.any() or (ints.size and max(int(ints.max()), -int(ints.min())) >= _MAX_EXACT_INT):
        with np.errstate(invalid="ignore"):
            bad |= np.abs(values) >= _MAX_EXACT_INT
        row = int(np.flatnonzero(bad)[0])
        raise ContactnetError(f"'{name}' value {values[row]:.17g} is not an integer: ids and flags "
                              "must be whole numbers and are never rounded", rows.where(row), fix=FIX_IDS)
    return ints


_COORDINATE_SETS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
_VELOCITY = ("vx", "vy", "vz")
_INTEGER_COLUMNS = frozenset({"type", "mol", "ix", "iy", "iz", "proc"})


def unique_names(names: Sequence[str]) -> list[str]:
    """Header names with repeats renamed name#2, name#3 (LIGGGHTS allows `type type`)."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def build_atom_frame(named: Mapping[str, np.ndarray], *, timestep: int, path: Path, box: Box | None,
                     radius: float | None, rows: RowLocator) -> AtomFrame:
    """AtomFrame from per-atom columns by dump name (id, x y z or xs.. / xu.., radius or diameter).

    Columns not used for ids, positions, radii and velocities go to AtomFrame.columns.
    """
    coords = next((axes for axes in _COORDINATE_SETS if all(a in named for a in axes)), None)
    radius_name = next((n for n in ("radius", "diameter") if n in named), None)
    if "id" not in named or coords is None or (radius_name is None and radius is None):
        _raise_missing(named, coords, radius_name, radius, rows)
    ids = as_integers(named["id"], "id", rows)
    _refuse_duplicate_ids(ids, rows)
    positions = _positions(named, coords, box, rows)
    radii = _radii(named, radius_name, radius, rows)
    velocities = np.column_stack([named[v] for v in _VELOCITY]) if all(v in named for v in _VELOCITY) else None
    used = {"id", *coords, *([radius_name] if radius_name else []), *(_VELOCITY if velocities is not None else ())}
    columns = {name: as_integers(values, name, rows) if name in _INTEGER_COLUMNS else values
               for name, values in named.items() if name not in used}
    return AtomFrame(timestep=timestep, ids=ids, positions=positions, radii=radii, velocities=velocities,
                     box=None if box is None else box.bounds, columns=columns, source=path)


def _raise_missing(named: Mapping[str, np.ndarray], coords, radius_name, radius, rows: RowLocator) -> None:
    missing = [what for what, ok in (("id", "id" in named),
                                     ("x y z (or xs ys zs, xu yu zu, xsu ysu zsu)", coords is not None),
                                     ("radius or diameter (or pass radius=)", radius_name or radius is not None))
               if not ok]
    raise ContactnetError(f"missing required column(s): {'; '.join(missing)}. The dump has: "
                          f"{' '.join(named) or 'no columns'}", rows.where(),
                          fix="write them, e.g. `dump d all custom N file id type x y z vx vy vz radius`, "
                              "or give a constant radius (radius=, --radius) when all spheres are alike")


def _refuse_duplicate_ids(ids: np.ndarray, rows: RowLocator) -> None:
    if ids.size and _ids_dense_and_unique(ids):  # the usual case, in O(n) instead of a sort
        return
    order = np.argsort(ids, kind="stable")
    repeated = np.flatnonzero(ids[order][1:] == ids[order][:-1])
    if repeated.size:
        first, second = int(order[repeated[0]]), int(order[repeated[0] + 1])
        raise ContactnetError(f"duplicate atom id {ids[first]} (first at {rows.label(first)})",
                              rows.where(second), fix="atom ids must be unique in a frame; " + FIX_CORRUPT)


def _ids_dense_and_unique(ids: np.ndarray) -> bool:
    """True if the ids span a range at most a few times their number and none repeats."""
    low, high = int(ids.min()), int(ids.max())
    if high - low > 4 * ids.size + 1024:
        return False
    return int(np.bincount(ids - low).max()) <= 1


def _positions(named: Mapping[str, np.ndarray], coords: tuple[str, str, str], box: Box | None,
               rows: RowLocator) -> np.ndarray:
    raw = np.column_stack([named[a] for a in coords])
    if not coords[0].startswith("xs"):
        return raw
    if box is None:
        raise ContactnetError("scaled coordinates (xs ys zs) need the BOX BOUNDS, which this frame lacks",
                              rows.where(), fix="dump x y z instead of xs ys zs")
    return unscale(raw, box)


def unscale(scaled: np.ndarray, box: Box) -> np.ndarray:
    """x = lo + s·L (plus tilt terms for a triclinic box, whose printed bounds enclose the tilt)."""
    lo, hi = box.bounds[:, 0].copy(), box.bounds[:, 1].copy()
    xy, xz, yz = box.tilt if box.tilt is not None else (0.0, 0.0, 0.0)
    lo[0] -= min(0.0, xy, xz, xy + xz)
    hi[0] -= max(0.0, xy, xz, xy + xz)
    lo[1] -= min(0.0, yz)
    hi[1] -= max(0.0, yz)
    length = hi - lo
    out = lo + scaled * length
    out[:, 0] += scaled[:, 1] * xy + scaled[:, 2] * xz
    out[:, 1] += scaled[:, 2] * yz
    return out


def _radii(named: Mapping[str, np.ndarray], radius_name: str | None, radius: float | None,
           rows: RowLocator) -> np.ndarray:
    n = len(named["id"])
    if radius_name is None:
        if not (math.isfinite(radius) and radius > 0):
            raise ContactnetError(f"radius={radius!r} must be a positive number", rows.where(),
                                  fix="pass the sphere radius in metres")
        return np.full(n, float(radius))
    radii = named[radius_name] / 2.0 if radius_name == "diameter" else np.asarray(named[radius_name])
    bad = np.flatnonzero(~(radii > 0))
    if bad.size:
        row = int(bad[0])
        raise ContactnetError(f"{radius_name} {named[radius_name][row]:.17g} is not positive",
                              rows.where(row), fix=FIX_CORRUPT)
    return radii


CONTACT_ID_NAMES = frozenset(c for kw in INTEGER_KEYWORDS for c in PAIR_KEYWORD_COLUMNS[kw])


def build_contact_frame(named: Mapping[str, np.ndarray], *, timestep: int, path: Path, count: int,
                        rows: RowLocator) -> ContactFrame:
    """ContactFrame from per-contact columns named as in PAIR_KEYWORD_COLUMNS.

    Ids absent (no `id` keyword, or a VTK file without them) become -1. columns holds each
    complete keyword by name ((M,) or (M, k)); names outside any keyword go by their own name.
    """
    ints = {name: as_integers(values, name, rows) for name, values in named.items() if name in CONTACT_ID_NAMES}
    values = {**named, **ints}
    unknown = np.full(count, -1, dtype=np.int64)
    columns: dict[str, np.ndarray] = {}
    consumed = {"id_i", "id_j"}
    for keyword, cols in PAIR_KEYWORD_COLUMNS.items():
        if all(c in values for c in cols):
            columns[keyword] = values[cols[0]] if len(cols) == 1 else np.column_stack([values[c] for c in cols])
            consumed.update(cols)
    columns.update({name: v for name, v in values.items() if name not in consumed})
    pos = columns.get("pos")
    return ContactFrame(timestep=timestep, id_i=values.get("id_i", unknown), id_j=values.get("id_j", unknown),
                        pos_i=None if pos is None else pos[:, :3], pos_j=None if pos is None else pos[:, 3:],
                        force=columns.get("force"), force_normal=columns.get("force_normal"),
                        delta=columns.get("delta"), columns=columns, source=path)

