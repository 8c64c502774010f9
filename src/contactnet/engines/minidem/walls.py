"""Static container walls: planes (floor, cuboid sides) and a vertical cylinder on the z axis.

Each wall reports, for every particle, its distance to the particle centre and the unit normal
pointing from the wall to the centre; a particle of radius R touches it when the distance is
below R. Walls are meshless primitives like LIGGGHTS `wall/gran ... primitive`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactnet.physics.parameters import Geometry


@dataclass(frozen=True)
class PlaneWall:
    """The plane through `point` with unit normal `normal` pointing into the container."""

    name: str
    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def gap(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance of each centre from the plane (N,) and the wall-to-particle normal (N, 3)."""
        n = np.asarray(self.normal)
        dist = (x - np.asarray(self.point)) @ n
        return dist, np.broadcast_to(n, x.shape)

    def describe(self) -> dict:
        return {"kind": "plane", "name": self.name, "point": list(self.point), "normal": list(self.normal)}


@dataclass(frozen=True)
class CylinderWall:
    """A cylinder of `radius` around the z axis (x = y = 0). Like LIGGGHTS `zcylinder` it pushes a
    sphere away from the surface on whichever side the sphere is (inward for a filled container)."""

    name: str
    radius: float

    def gap(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rho = np.hypot(x[:, 0], x[:, 1])
        side = np.sign(self.radius - rho)
        with np.errstate(invalid="ignore", divide="ignore"):
            radial = np.stack([x[:, 0] / rho, x[:, 1] / rho, np.zeros_like(rho)], axis=1)
        radial[~np.isfinite(radial)] = 0.0   # a centre on the axis is a cylinder radius away
        return np.abs(self.radius - rho), -side[:, None] * radial

    def describe(self) -> dict:
        return {"kind": "zcylinder", "name": self.name, "radius": self.radius, "axis": [0.0, 0.0]}


Wall = PlaneWall | CylinderWall


def floor() -> PlaneWall:
    return PlaneWall("floor", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def container_walls(geometry: Geometry) -> list[Wall]:
    """The walls of a case's container: the floor at z = 0 plus four side planes (cuboid) or
    a cylinder (cylinder); the top is open as in the decks."""
    h = geometry.half_width
    if geometry.shape == "cylinder":
        return [floor(), CylinderWall("side", h)]
    return [floor(),
            PlaneWall("x_lo", (-h, 0.0, 0.0), (1.0, 0.0, 0.0)), PlaneWall("x_hi", (h, 0.0, 0.0), (-1.0, 0.0, 0.0)),
            PlaneWall("y_lo", (0.0, -h, 0.0), (0.0, 1.0, 0.0)), PlaneWall("y_hi", (0.0, h, 0.0), (0.0, -1.0, 0.0))]
