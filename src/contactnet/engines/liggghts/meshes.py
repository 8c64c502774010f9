"""STL meshes for LIGGGHTS (`fix mesh/surface`): the planar insertion face of a dispersed fill and
the container of mesh walls."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from contactnet.case import Case
from contactnet.case.container_mesh import TriangleMesh, cuboid_mesh, cylinder_mesh, write_stl
from contactnet.physics.parameters import Geometry

# A disc is a fan of this many triangles: its area is within 0.3 % of the circle's,
# (n/2pi) sin(2pi/n) = 0.9971 for n = 48, close enough for a stream's footprint.
DISC_SEGMENTS = 48


def insertion_face(shape: str, half_width: float, z: float,
                   segments: int = DISC_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Points (P, 3) and triangles (T, 3) of a horizontal face at height z centred on the axis:
    a disc of radius half_width for shape 'cylinder', a square of half side half_width for 'block'."""
    if shape == "cylinder":
        angles = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
        rim = np.column_stack([half_width * np.cos(angles), half_width * np.sin(angles), np.full(segments, z)])
        points = np.vstack([[0.0, 0.0, z], rim])
        cells = np.array([[0, 1 + i, 1 + (i + 1) % segments] for i in range(segments)])
    elif shape == "block":
        h = half_width
        points = np.array([[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]])
        cells = np.array([[0, 1, 2], [0, 2, 3]])
    else:
        raise ValueError(f"insertion face shape must be 'cylinder' or 'block', not {shape!r}")
    return points, cells


def write_insertion_face(path: str | Path, shape: str, half_width: float, z: float) -> Path:
    """Write the insertion face as an ASCII STL (LIGGGHTS reads ASCII STL) via a temporary name."""
    points, cells = insertion_face(shape, half_width, z)
    return write_stl(path, TriangleMesh(points, cells))


CONTAINER_MESH_NAME = "container.stl"


def container_mesh(case: Case, geometry: Geometry) -> TriangleMesh:
    """The container of a case as triangles for mesh walls: the user's mesh, or the cuboid or
    cylinder of its geometry generated (the same meshio path writes all of them)."""
    if case.container.mesh is not None:
        return case.container.mesh
    if geometry.shape == "cylinder":
        return cylinder_mesh(geometry.half_width, geometry.height)
    return cuboid_mesh(geometry.half_width, geometry.height)
