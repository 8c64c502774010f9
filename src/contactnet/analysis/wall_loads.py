"""How the walls are loaded: wall-normal and shear stress on the side walls per band of height and
per angular sector, the floor load, the balance of the loads against the bed's weight, and the
Janssen fit of the wall stress against depth.

Every particle-wall contact (compute wall/gran/local) names its triangle, so the floor and the
walls are told apart by the triangle's normal, not by a guess from positions. The load on the wall
is minus the force on the particle; its normal part is taken along the contact normal (particle
centre to contact point), its shear part is the rest, of which the vertical component (positive
downward: the bed hangs on the walls) is the wall shear stress τ. Band and sector areas are the
mesh's own, clipped exactly, so a hopper's cone and a cuboid's corners are counted as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from contactnet.analysis.janssen import JanssenFit, fit_janssen
from contactnet.case.container_mesh import TriangleMesh, clip_polygon, polygon_area
from contactnet.errors import ContactnetError
from contactnet.io.wall_contacts import WallContactFrame

# A triangle within 10° of horizontal is floor (an outlet plate); within 10° of vertical it is a
# side wall, whose bands enter the Janssen fit; in between (a hopper's cone) it is a wall whose
# loads are counted in the balance but not fitted. 10° leaves the paper's walls (0° and 90°) and
# any usable hopper (half-angles of 15-45°) on the sides they belong to.
FLAT_COSINE = math.cos(math.radians(10.0))
VERTICAL_SINE = math.sin(math.radians(10.0))


def triangle_normals(mesh: TriangleMesh) -> np.ndarray:
    a = mesh.area_vectors()
    return a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-300)


def band_sector_areas(mesh: TriangleMesh, chosen: np.ndarray, z_edges: np.ndarray, sectors: int) -> np.ndarray:
    """(bands, sectors) area [m²] of the chosen triangles in each band of height and each angular
    sector (sector k spans angles 2πk/S to 2π(k+1)/S about the z axis; S = 1: the whole band),
    clipped exactly."""
    areas = np.zeros((len(z_edges) - 1, sectors))
    up = np.array([0.0, 0.0, 1.0])
    for t in np.flatnonzero(chosen):
        tri = mesh.points[mesh.triangles[t]]
        for b in range(len(z_edges) - 1):
            piece = clip_polygon(clip_polygon(tri, up, z_edges[b]), -up, -z_edges[b + 1])
            if piece.shape[0] < 3:
                continue
            if sectors == 1:
                areas[b, 0] += polygon_area(piece)
                continue
            for s in range(sectors):
                areas[b, s] += polygon_area(_sector_clip(piece, s, sectors))
    return areas


def _sector_clip(polygon: np.ndarray, sector: int, sectors: int) -> np.ndarray:
    """The part of a polygon in one angular sector (sectors >= 2, so a sector is at most π wide
    and is the intersection of two half-planes through the z axis)."""
    a0, a1 = 2.0 * math.pi * sector / sectors, 2.0 * math.pi * (sector + 1) / sectors
    # inside: counter-clockwise of the ray at a0 and clockwise of the ray at a1
    n0 = np.array([-math.sin(a0), math.cos(a0), 0.0])
    n1 = np.array([math.sin(a1), -math.cos(a1), 0.0])
    return clip_polygon(clip_polygon(polygon, n0, 0.0), n1, 0.0)


@dataclass(frozen=True)
class WallLoads:
    """The wall loads of one frame. Forces [N], stresses [Pa], heights [m] (the floor at z = 0, or lowered below it).

    z_edges (B+1,) and sectors S: the side-wall bands; normal_stress, shear_stress (B, S) and
    area (B, S); band_normal_stress, band_shear_stress (B,) over all sectors (nan where a band
    has no wall). weight: Σ m g of the particles; floor_load and wall_load: the vertical load each
    carries (downward positive); balance: (floor_load + wall_load)/weight − 1.
    """

    z_edges: np.ndarray
    sectors: int
    surface: float
    area: np.ndarray
    normal_stress: np.ndarray
    shear_stress: np.ndarray
    band_normal_stress: np.ndarray
    band_shear_stress: np.ndarray
    vertical_band: np.ndarray
    weight: float
    floor_load: float
    wall_load: float
    floor_area: float
    floor_contacts: int
    wall_contacts: int
    mobilised_friction: float
    janssen: JanssenFit | None = None
    janssen_problem: str | None = None

    @property
    def balance(self) -> float:
        # without gravity there is no weight to balance
        return (self.floor_load + self.wall_load) / self.weight - 1.0 if self.weight > 0 else float("nan")

    @property
    def depth(self) -> np.ndarray:
        """(B,) depth of each band's centre below the bed surface."""
        return self.surface - 0.5 * (self.z_edges[:-1] + self.z_edges[1:])

    def summary(self) -> dict:
        """What summary.json keeps."""
        fit = self.janssen.to_dict() if self.janssen is not None else None
        return {"weight_N": self.weight, "floor_load_N": self.floor_load, "wall_load_N": self.wall_load,
                "balance": self.balance, "floor_area_m2": self.floor_area,
                "floor_stress_Pa": self.floor_load / self.floor_area if self.floor_area > 0 else None,
                "floor_contacts": self.floor_contacts, "wall_contacts": self.wall_contacts,
                "mobilised_wall_friction": self.mobilised_friction, "bed_surface_m": self.surface,
                "z_edges_m": self.z_edges.tolist(), "sectors": self.sectors,
                "band_normal_stress_Pa": _listed(self.band_normal_stress),
                "band_shear_stress_Pa": _listed(self.band_shear_stress),
                "normal_stress_Pa": [_listed(r) for r in self.normal_stress],
                "shear_stress_Pa": [_listed(r) for r in self.shear_stress],
                "janssen": fit, "janssen_problem": self.janssen_problem}


def _listed(values: np.ndarray) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(values, float)]


def wall_loads(contacts: WallContactFrame, mesh: TriangleMesh, *, weight: float, surface: float,
               band_height: float, sectors: int = 4, bulk_density: float | None = None,
               gravity: float = 9.81, hydraulic_radius: float | None = None) -> WallLoads:
    """The wall loads of a frame (module doc) on a container mesh whose triangles the contacts
    name; bands of `band_height` [m] from the floor to the bed `surface`. With bulk_density and
    hydraulic_radius the vertical side-wall bands are fitted with Janssen's law."""
    if sectors < 2:
        raise ContactnetError(f"wall loads need at least 2 angular sectors, got {sectors}", "wall loads",
                              "use sectors >= 2")
    if contacts.n and int(contacts.triangle_id.max()) >= mesh.triangles.shape[0]:
        raise ContactnetError(f"the wall contacts name triangle {int(contacts.triangle_id.max())}, the container mesh "
                              f"has {mesh.triangles.shape[0]}", str(contacts.source or "wall contacts"),
                              "analyse the wall contacts with the container.stl of the same run")
    normals = triangle_normals(mesh)
    flat = np.abs(normals[:, 2]) >= FLAT_COSINE
    vertical = np.abs(normals[:, 2]) <= VERTICAL_SINE
    on_floor = flat[contacts.triangle_id]
    load = -contacts.force                                   # what the particles do to the walls
    n = contacts.normals()
    normal_part = np.einsum("ij,ij->i", load, n)
    shear_down = -(load - normal_part[:, None] * n)[:, 2]    # vertical shear, downward positive
    floor_load = float(np.sum(-load[on_floor, 2]))
    wall_load = float(np.sum(-load[~on_floor, 2]))

    # bands from the floor up: z = 0, or below it where a settlement step has lowered the floor
    floor_z = min(0.0, float(mesh.points[:, 2].min()))
    bands = max(1, int(math.ceil((surface - floor_z) / band_height)))
    z_edges = floor_z + np.linspace(0.0, bands * band_height, bands + 1)
    area = band_sector_areas(mesh, ~flat, z_edges, sectors)
    point = contacts.contact_point
    band = np.clip(np.searchsorted(z_edges, point[:, 2], side="right") - 1, 0, bands - 1)
    angle = np.mod(np.arctan2(point[:, 1], point[:, 0]), 2.0 * math.pi)
    sector = np.minimum((angle / (2.0 * math.pi) * sectors).astype(np.int64), sectors - 1)
    side = ~on_floor
    force_n, force_t = np.zeros((bands, sectors)), np.zeros((bands, sectors))
    np.add.at(force_n, (band[side], sector[side]), normal_part[side])
    np.add.at(force_t, (band[side], sector[side]), shear_down[side])
    with np.errstate(invalid="ignore", divide="ignore"):
        normal_stress = np.where(area > 0, force_n / area, np.nan)
        shear_stress = np.where(area > 0, force_t / area, np.nan)
        band_area = area.sum(axis=1)
        band_n = np.where(band_area > 0, force_n.sum(axis=1) / band_area, np.nan)
        band_t = np.where(band_area > 0, force_t.sum(axis=1) / band_area, np.nan)
    vertical_area = band_sector_areas(mesh, vertical, z_edges, 1)[:, 0]
    # a band is fitted when it is (almost) all vertical wall and lies below the surface
    vertical_band = (vertical_area > 0.99 * band_area) & (band_area > 0) & (z_edges[1:] <= surface)
    total_n = float(np.sum(normal_part[side]))
    loads = WallLoads(z_edges, sectors, float(surface), area, normal_stress, shear_stress, band_n, band_t,
                      vertical_band, float(weight), floor_load, wall_load, _floor_area(mesh, flat),
                      int(on_floor.sum()), int(side.sum()),
                      float(np.sum(shear_down[side]) / total_n) if total_n > 0 else float("nan"))
    if bulk_density is None or hydraulic_radius is None:
        return loads
    depth = loads.depth
    try:
        fit = fit_janssen(depth[vertical_band], band_n[vertical_band], bulk_density, gravity, hydraulic_radius)
        return replace(loads, janssen=fit)
    except ContactnetError as exc:
        return replace(loads, janssen_problem=exc.what)


def _floor_area(mesh: TriangleMesh, flat: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(mesh.area_vectors()[flat], axis=1)))
