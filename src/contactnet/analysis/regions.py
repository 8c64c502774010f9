"""The bulk and the wall-affected layer of a packing in its container.

Near a flat wall or the floor a packing orders over a few diameters, so a measure of the bulk
must leave that layer out. A point is in the bulk when it is farther than `layer` from every
side wall and from the floor, and deeper than `layer` below the bed's free surface; the rest of
the bed is the wall layer. Contacts are assigned by their midpoint. The volumes are exact for
the container's shape (a cylinder's bulk is a cylinder, not a box), as the Love–Weber stress of
a region needs its volume.

`container` is any object with `shape` ("cuboid" or "cylinder"), `centre_xy`, `half_widths`
and `floor_z` (analysis.stats's container geometry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


def base_area(container: Any, inset: float = 0.0) -> float:
    """Cross-section [m²] of the container shrunk by `inset` from every side wall."""
    hx, hy = (max(h - inset, 0.0) for h in container.half_widths)
    if container.shape == "cylinder":
        return math.pi * hx * hx
    return 4.0 * hx * hy


def side_wall_distance(points: np.ndarray, container: Any) -> np.ndarray:
    """Distance [m] of each point (N, 3) from the nearest side wall (negative outside)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    dx = points[:, 0] - container.centre_xy[0]
    dy = points[:, 1] - container.centre_xy[1]
    hx, hy = container.half_widths
    if container.shape == "cylinder":
        return hx - np.hypot(dx, dy)
    return np.minimum(hx - np.abs(dx), hy - np.abs(dy))


@dataclass(frozen=True)
class Region:
    """A part of the bed: which points (of those given) lie in it, and its volume [m³]."""

    name: str
    inside: np.ndarray
    volume: float


def bed_regions(points: np.ndarray, container: Any, bed_top: float, layer: float) -> dict[str, Region]:
    """The whole bed, its bulk and its wall layer (of thickness `layer` [m]) for `points`
    (contact midpoints, (N, 3)); the bed spans floor_z..bed_top."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    height = max(bed_top - container.floor_z, 0.0)
    whole_volume = base_area(container) * height
    z = points[:, 2] - container.floor_z
    bulk = (side_wall_distance(points, container) > layer) & (z > layer) & (z < height - layer)
    bulk_volume = base_area(container, layer) * max(height - 2.0 * layer, 0.0)
    return {
        "whole": Region("whole", np.ones(len(points), bool), whole_volume),
        "bulk": Region("bulk", bulk, bulk_volume),
        "wall_layer": Region("wall_layer", ~bulk, whole_volume - bulk_volume),
    }
