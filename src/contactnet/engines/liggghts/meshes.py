"""STL meshes for LIGGGHTS: the planar insertion face of a dispersed fill (`fix mesh/surface`)."""

from __future__ import annotations

import math
from pathlib import Path

import meshio
import numpy as np

from contactnet.atomic import atomic_path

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
    path = Path(path)
    points, cells = insertion_face(shape, half_width, z)
    with atomic_path(path) as tmp:
        meshio.write_points_cells(str(tmp), points, [("triangle", cells)], file_format="stl", binary=False)
    return path
