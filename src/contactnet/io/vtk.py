"""VTK dumps of LIGGGHTS: `dump custom/vtk` (atoms) and `dump local/gran/vtk` (contacts).

Three containers (vtk_legacy: legacy `.vtk`; vtk_xml: `.vtu` and `.vtp`), one intermediate
(vtk_data.VtkData) and here one conversion per frame kind. Which container a file is, and
whether it holds particles or contacts, is read from its content (vtk_sniff), never from its
name. A VTK file holds one frame; its timestep is the last number in the file name. Points
are float32 in LIGGGHTS's VTK output, so positions carry about 7 significant digits.
local/gran/vtk writes the two particle centres of a contact as points and one LINE cell per
contact (three when the compute has `contactPoint`: i-j, i-cp, j-cp, collapsed here), with
cell data id1 id2 (only with the `id` keyword; otherwise ids are -1 and the analysis must
match pos_i/pos_j to atoms), force, force_normal, delta, ...
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from functools import partial
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError
from contactnet.io.compression import strip_gzip_suffix
from contactnet.io.frame_build import RowLocator, build_atom_frame, build_contact_frame
from contactnet.io.frames import AtomFrame, ContactFrame, PendingFrame
from contactnet.io.pair_keywords import PAIR_KEYWORD_COLUMNS
from contactnet.io.timestep_names import timestep_from_name
from contactnet.io.vtk_data import FIX_VTK, VtkData, as_rows
from contactnet.io.vtk_legacy import read_legacy
from contactnet.io.vtk_sniff import LEGACY, VTP, VTU, container_of, kind_of
from contactnet.io.vtk_xml import read_vtp, read_vtu

__all__ = ["LEGACY", "VTP", "VTU", "container_of", "kind_of", "has_vtk_name", "read_vtk_data", "atoms_from_vtk",
           "contacts_from_vtk", "scan_atom_frames", "scan_contact_frames"]

VTK_SUFFIXES = (".vtk", ".vtu", ".vtp")

# local/gran/vtk cell-data names -> our column names (pair_keywords), checked with LIGGGHTS 3.8.0.
_CONTACT_ARRAYS: dict[str, tuple[str, ...]] = {
    "id1": ("id_i",), "id2": ("id_j",),
    "vel1": PAIR_KEYWORD_COLUMNS["vel"][:3], "vel2": PAIR_KEYWORD_COLUMNS["vel"][3:],
    "contact_area": ("contact_area",), "contactArea": ("contact_area",),
    "heat_flux": ("heat_flux",), "heatFlux": ("heat_flux",),
    **{kw: PAIR_KEYWORD_COLUMNS[kw] for kw in ("force", "force_normal", "force_tangential", "torque",
                                               "torque_normal", "torque_tangential", "delta", "history")},
}


def has_vtk_name(path: Path) -> bool:
    """True for .vtk/.vtu/.vtp names (also with .gz): only to leave LIGGGHTS's *_boundingBox_*
    companions out of patterns; what a file holds is told by its content."""
    return _suffix(path) in VTK_SUFFIXES


def _suffix(path: Path) -> str:
    return Path(strip_gzip_suffix(path.name.lower())).suffix


def read_vtk_data(path: Path, container: str) -> VtkData:
    """Parse a file of one of the three containers ('vtk', 'vtu', 'vtp': container_of)."""
    reader = {LEGACY: read_legacy, VTU: read_vtu, VTP: read_vtp}[container]
    data = reader(path)
    if data.lines is not None and len(data.lines) and data.lines.max() >= len(data.points):
        raise ContactnetError("a cell refers to a point that does not exist", str(path), fix=FIX_VTK)
    return data


def _split_components(name: str, values: np.ndarray, axes: Sequence[str]) -> dict[str, np.ndarray]:
    """'v' (N, 3) -> vx vy vz: LIGGGHTS merges a dump's x/y/z triplets into one VTK array."""
    if values.ndim == 1:
        return {name: values}
    if values.shape[1] == len(axes):
        return {name + axis: values[:, k] for k, axis in enumerate(axes)}
    return {f"{name}[{k + 1}]": values[:, k] for k in range(values.shape[1])}


def atoms_from_vtk(path: Path, timestep: int, radius: float | None = None, *, container: str) -> AtomFrame:
    """AtomFrame from a custom/vtk file: points plus point data id, type, v, radius, ..."""
    data = read_vtk_data(path, container)
    rows = RowLocator(path, timestep, unit="point")
    if "id" not in data.point_data and data.lines is not None:
        raise ContactnetError("this VTK file holds contacts (LINE cells, no point data 'id')", rows.where(),
                              fix="read it with read_contacts / iter_contact_frames")
    named = {axis: data.points[:, k] for k, axis in enumerate("xyz")}
    for name, values in data.point_data.items():
        if len(values) != len(data.points):
            raise ContactnetError(f"point data '{name}' has {len(values)} rows for {len(data.points)} points",
                                  rows.where(), fix=FIX_VTK)
        named.update(_split_components(name, values, ("x", "y", "z")))
    return build_atom_frame(named, timestep=timestep, path=path, box=None, radius=radius, rows=rows)


def contacts_from_vtk(path: Path, timestep: int, *, container: str) -> ContactFrame:
    """ContactFrame from a local/gran/vtk file: LINE cells between the two particle centres."""
    data = read_vtk_data(path, container)
    rows = RowLocator(path, timestep, unit="cell")
    if data.lines is None:
        if len(data.points):
            raise ContactnetError("this VTK file has no LINE cells: not a local/gran/vtk contact dump",
                                  rows.where(), fix="read atom dumps with read_atoms / iter_atom_frames")
        data.lines = np.empty((0, 2), dtype=np.int64)  # LIGGGHTS writes only POINTS 0 without contacts
    lines, cell_data, contact_points = _collapse_contact_point_triples(data.lines, data.cell_data)
    if lines.shape[1] != 2:
        raise ContactnetError("contact cells must be two-point lines", rows.where(), fix=FIX_VTK)
    named: dict[str, np.ndarray] = {}
    for end, cols in ((0, PAIR_KEYWORD_COLUMNS["pos"][:3]), (1, PAIR_KEYWORD_COLUMNS["pos"][3:])):
        named.update(zip(cols, data.points[lines[:, end]].T))
    if contact_points is not None:
        named.update(zip(PAIR_KEYWORD_COLUMNS["contactPoint"], data.points[contact_points].T))
    for name, values in cell_data.items():
        if len(values) != len(lines):
            raise ContactnetError(f"cell data '{name}' has {len(values)} rows for {len(lines)} contacts",
                                  rows.where(), fix=FIX_VTK)
        named.update(_contact_columns(name, values))
    return build_contact_frame(named, timestep=timestep, path=path, count=len(lines), rows=rows)


def _contact_columns(name: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """Cell data of local/gran/vtk under our column names; unknown arrays keep their own."""
    table = as_rows(values)
    cols = _CONTACT_ARRAYS.get(name)
    if cols and table.shape[1] == len(cols):
        return dict(zip(cols, table.T))
    return _split_components(name, values, ("x", "y", "z"))


def _collapse_contact_point_triples(lines: np.ndarray, cell_data: dict[str, np.ndarray]):
    """With `contactPoint`, local/gran/vtk writes each contact as three lines (i-j, i-cp, j-cp)
    carrying the same data; keep one line per contact and the contact point's index."""
    if len(lines) == 0 or len(lines) % 3 or lines.shape[1] != 2:
        return lines, cell_data, None
    a, b, c = lines[0::3], lines[1::3], lines[2::3]
    pattern = (a[:, 0] == b[:, 0]).all() and (a[:, 1] == c[:, 0]).all() and (b[:, 1] == c[:, 1]).all()
    same = all((v[0::3] == v[1::3]).all() and (v[0::3] == v[2::3]).all() for v in cell_data.values())
    if not (pattern and same):
        return lines, cell_data, None
    return a, {k: v[0::3] for k, v in cell_data.items()}, b[:, 1]


def _timestep(path: Path) -> int:
    timestep = timestep_from_name(path)
    if timestep is None:
        raise ContactnetError("a VTK dump's timestep comes from its file name, which has no number",
                              str(path), fix=f"rename it with the timestep, e.g. {Path(path).stem}_1000{_suffix(path)}")
    return timestep


def _pending(timestep: int, load) -> PendingFrame:
    return PendingFrame(timestep, load, load)  # nothing is held between scan and load: reload is load


def scan_atom_frames(path: Path, radius: float | None = None, *, container: str) -> Iterator[PendingFrame]:
    """The one frame of a custom/vtk file, parsed when loaded."""
    timestep = _timestep(path)
    yield _pending(timestep, partial(atoms_from_vtk, path, timestep, radius, container=container))


def scan_contact_frames(path: Path, keywords: Sequence[str] | str | None = None, *,
                        container: str) -> Iterator[PendingFrame]:
    """The one frame of a local/gran/vtk file, parsed when loaded (its arrays are named, so
    keywords are not needed and are ignored)."""
    timestep = _timestep(path)
    yield _pending(timestep, partial(contacts_from_vtk, path, timestep, container=container))

