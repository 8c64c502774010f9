"""A container a user gives as a mesh file (`[container] shape = "mesh"`): read, checked and moved
to the project's conventions (axis z through the centre of its footprint, lowest point at z = 0).

The checks are those a wrong export gives: a file that is not there or not a mesh, holes other
than the open top, triangles whose normals disagree, a mesh in millimetres read as metres (or
the reverse), and an outlet or a container narrower than the particles.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from contactnet.case.container_mesh import TriangleMesh, misoriented_edges, open_edges, radius_profile, read_mesh
from contactnet.errors import ContactnetError

MESH_UNITS = {"m": 1.0, "mm": 1e-3}
# A container is at least this many particle diameters wide and at most this many. A factor
# of 1000 (mm read as m, or m as mm) takes any real silo out of this range: the paper's box is
# 9.6 d wide, and a 10 m silo of 2 mm seeds, 5000 d, is about the largest anyone simulates.
MIN_WIDTH_IN_DIAMETERS = 1.0
MAX_WIDTH_IN_DIAMETERS = 5000.0
# Points this close to the rim (relative to the mesh height) belong to the open top: STL's
# float32 coordinates are good to about 1e-7, so 1e-6 takes them all and nothing lower.
RIM_TOLERANCE = 1e-6


def load_user_mesh(path: Path, units: str, diameter: float, where: Callable[[str], str]) -> TriangleMesh:
    """The mesh at `path` in metres, moved to the conventions, after every check; `where(key)`
    locates an error at a [container] key ('file', 'units')."""
    mesh = _read(path, where("file"))
    mesh = mesh.scaled(MESH_UNITS[units])
    lo, hi = mesh.extent()
    mesh = mesh.translated([-(lo[0] + hi[0]) / 2.0, -(lo[1] + hi[1]) / 2.0, -lo[2]])
    _check_closed(mesh, path, where("file"))
    _check_units(mesh, units, diameter, where("units"))
    _check_outlet(mesh, diameter, where("file"))
    return mesh


def _read(path: Path, where: str) -> TriangleMesh:
    if not path.is_file():
        raise ContactnetError(f"the container mesh {str(path)!r} does not exist", where,
                              "give container.file relative to the case file (e.g. file = \"silo.stl\")")
    try:
        return read_mesh(path)
    except Exception as exc:     # meshio raises many types (ReadError, ValueError, struct.error)
        raise ContactnetError(f"cannot read the container mesh {str(path)!r}: {exc}", where,
                              "give an STL file (ASCII or binary) of the container's triangles") from None


def _check_closed(mesh: TriangleMesh, path: Path, where: str) -> None:
    """The only hole allowed is the open top: every open edge must lie on the rim."""
    edges = open_edges(mesh)
    height = float(np.ptp(mesh.points[:, 2])) or 1.0
    below = mesh.points[edges, 2].max(axis=1) < mesh.points[:, 2].max() - RIM_TOLERANCE * height \
        if edges.size else np.zeros(0, dtype=bool)
    if np.any(below):
        hole = mesh.points[edges[below]].reshape(-1, 3)
        raise ContactnetError(
            f"the container mesh {path.name!r} is open below its rim: {int(below.sum())} edge(s) belong to one "
            f"triangle only, between z = {hole[:, 2].min():.4g} and {hole[:, 2].max():.4g} m (after moving its lowest "
            f"point to z = 0), e.g. at ({hole[0, 0]:.4g}, {hole[0, 1]:.4g}, {hole[0, 2]:.4g}); particles would leak out",
            where, "close the mesh (only the top may be open), e.g. with 'merge by distance' and 'fill holes' in your "
                   "CAD tool, and export it again")
    bad = misoriented_edges(mesh)
    if bad:
        raise ContactnetError(
            f"the container mesh {path.name!r} has {bad} edge(s) where neighbouring triangles face opposite ways",
            where, "recalculate the normals consistently (all outward) in your CAD tool and export it again")


def _check_units(mesh: TriangleMesh, units: str, diameter: float, where: str) -> None:
    lo, hi = mesh.extent()
    width = float(2.0 * np.hypot(mesh.points[:, 0], mesh.points[:, 1]).max())
    ratio = width / diameter
    other = "mm" if units == "m" else "m"
    if not MIN_WIDTH_IN_DIAMETERS <= ratio <= MAX_WIDTH_IN_DIAMETERS:
        size = "small" if ratio < MIN_WIDTH_IN_DIAMETERS else "large"
        raise ContactnetError(
            f"read in {units!r}, the container mesh is {width:.4g} m wide and {hi[2] - lo[2]:.4g} m high: "
            f"{ratio:.4g} particle diameters ({diameter:g} m) across, too {size} for a container "
            f"({MIN_WIDTH_IN_DIAMETERS:g} to {MAX_WIDTH_IN_DIAMETERS:g} diameters)",
            where, f"set container.units to the units the mesh was drawn in (units = \"{other}\"?), "
                   "or check particles.diameter")


def _check_outlet(mesh: TriangleMesh, diameter: float, where: str) -> None:
    """The narrowest cross-section at the bottom (a hopper's outlet plate) must take a particle."""
    outlet = float(radius_profile(mesh, np.array([0.0]))[0])
    if np.isfinite(outlet) and 2.0 * outlet < diameter:
        raise ContactnetError(
            f"the container's outlet (its bottom, z = 0) is {2.0 * outlet:.4g} m across, narrower than one particle "
            f"(particles.diameter = {diameter:g} m): particles would jam above it, not rest on it",
            where, "widen the outlet in the mesh, or use smaller particles")
