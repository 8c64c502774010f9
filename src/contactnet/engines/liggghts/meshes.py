"""STL meshes for LIGGGHTS (`fix mesh/surface`): the planar insertion face of a dispersed fill and
the container of mesh walls."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from contactnet.case import Case
from dataclasses import dataclass

from contactnet.case.container_mesh import TriangleMesh, cuboid_mesh, cylinder_mesh, joined, split_floor, write_stl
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


# The container as it stands at the end of the run, one mesh whose triangles are those of the
# deck's meshes one after the other (the analysis reads its wall contacts against it).
CONTAINER_MESH_NAME = "container.stl"
# With a settlement step the floor moves on its own: the walls and the floor are two meshes.
WALLS_MESH_NAME = "container_walls.stl"
FLOOR_MESH_NAME = "container_floor.stl"


@dataclass(frozen=True)
class DeckMesh:
    """A mesh the deck reads: its fix mesh/surface ID, its file and its triangles."""

    fix_id: str
    file: str
    mesh: TriangleMesh


def _generated(geometry: Geometry, height: float) -> TriangleMesh:
    if geometry.shape == "cylinder":
        return cylinder_mesh(geometry.half_width, height)
    return cuboid_mesh(geometry.half_width, height)


def deck_meshes(case: Case, geometry: Geometry) -> list[DeckMesh]:
    """The meshes of the walls, in the order wall/gran lists them (its mesh ids 0, 1, ...).

    Without a settlement step: the container, one mesh. With one: the side walls, reaching
    down to where the floor is lowered (the bed never sees a gap under them), and the floor
    at z = 0, which fix move/mesh lowers."""
    if case.settlement is None:
        return [DeckMesh("container", CONTAINER_MESH_NAME, container_mesh(case, geometry))]
    drop = case.settlement.drop(case.particles.diameter)
    walls, floor = split_floor(_generated(geometry, geometry.height + drop).translated([0.0, 0.0, -drop]))
    return [DeckMesh("container", WALLS_MESH_NAME, walls), DeckMesh("floor", FLOOR_MESH_NAME, floor.translated([0.0, 0.0, drop]))]


def container_mesh(case: Case, geometry: Geometry) -> TriangleMesh:
    """The container of a case as triangles for mesh walls, as it stands at the end of a run: the
    user's mesh, or the cuboid or cylinder of its geometry generated (the same meshio path writes
    all of them); with a settlement step the walls then the floor lowered below z = 0."""
    if case.container.mesh is not None:
        return case.container.mesh
    if case.settlement is not None:
        drop = case.settlement.drop(case.particles.diameter)
        walls, floor = (m.mesh for m in deck_meshes(case, geometry))
        return joined(walls, floor.translated([0.0, 0.0, -drop]))
    return _generated(geometry, geometry.height)
