"""Voronoi local packing fraction of each particle, bounded by the real container.

A particle's local packing fraction is its volume over the volume of its Voronoi cell:
φ_i = (4/3)π r_i³ / V_i. The cells tile the container up to the bed's top, so the side walls
and the floor bound the cells of the particles beside them: a cylinder's wall is a cylinder,
not its bounding box. The free surface is no wall; the cells of the top layer are closed by a
lid at the highest particle top, so they belong to the wall layer, never to the bulk.

Library: voro++ through pyvoro2 (a maintained binding; benchmarks/bench_voronoi.py measures it
against scipy.spatial.Voronoi with mirrored walls and a convex hull per cell). pyvoro2 bounds
cells by a box only. A cuboid container is that box. A cylinder is its bounding box, and every
cell that reaches out of the cylinder is clipped by the planes of a regular polygon of
WALL_FACETS sides whose area equals the circle's: the cells then sum to the container's volume
exactly, and the polygon departs from the circle by at most `max_radial_deviation`
(`cylinder_facets`), a few 1e-4 diameters for the paper's cylinder, the bound of any cell's
error as a thickness.

Coordinates are handed to voro++ in units of the mean diameter, so that its absolute
tolerances (near-duplicate points within 1e-5) are relative to the particle size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from contactnet.analysis.order import neighbours_within
from contactnet.analysis.regions import bed_regions, side_wall_distance
from contactnet.errors import ContactnetError

# one facet per degree: the paper's cylinder (R = 10.3 d) departs from it by 4e-4 d at most
WALL_FACETS = 360
PROFILE_SLAB_IN_DIAMETERS = 1.0
# bins of 0.02 over 0-1: the bulk of a packing lies in 0.5-0.75, its surface reaches far below
HISTOGRAM_EDGES = np.linspace(0.0, 1.0, 51)


class VoronoiUnavailable(ContactnetError):
    """The Voronoi library is not installed."""


def _pyvoro2():
    try:
        import pyvoro2
    except ImportError:
        raise VoronoiUnavailable("the Voronoi packing fraction needs the pyvoro2 package, which is not installed",
                                 "import pyvoro2",
                                 "install it: pip install 'pyvoro2>=0.8' (a dependency of contactnet)") from None
    return pyvoro2


@dataclass(frozen=True)
class PolygonWall:
    """The regular polygon that stands for a circle of radius R: facet k has the outward unit
    normal at angle 2πk/K and lies at distance `apothem` from the axis."""

    facets: int
    apothem: float
    max_radial_deviation: float


def cylinder_facets(radius: float, facets: int = WALL_FACETS) -> PolygonWall:
    """The K-gon of the same area as the circle, K a tan(π/K) a = π R², and its largest radial
    distance from the circle (at a facet's middle, R - a, or at a corner, a/cos(π/K) - R)."""
    half = math.pi / facets
    apothem = radius * math.sqrt(math.pi / (facets * math.tan(half)))
    deviation = max(radius - apothem, apothem / math.cos(half) - radius)
    return PolygonWall(facets, apothem, deviation)


def _beyond_wall(vertices: np.ndarray, wall: PolygonWall, centre_xy: np.ndarray) -> np.ndarray:
    """(V,) bool: the vertex lies beyond the polygon's binding facet (the one nearest in angle)."""
    rel = vertices[:, :2] - centre_xy
    radius = np.hypot(rel[:, 0], rel[:, 1])
    angle = np.arctan2(rel[:, 1], rel[:, 0])
    step = 2.0 * math.pi / wall.facets
    nearest = np.round(angle / step)
    return radius * np.cos(angle - nearest * step) > wall.apothem * (1.0 + 1e-12)


def _clipped_volume(vertices: np.ndarray, site: np.ndarray, wall: PolygonWall, centre_xy: np.ndarray) -> float:
    """Volume inside the polygonal wall of a convex cell (its vertices (V, 3)) that some vertex
    leaves: the cell's own planes (its convex hull's) and the facets the vertices lie beyond."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    beyond = _beyond_wall(vertices, wall, centre_xy)
    rel = vertices[beyond, :2] - centre_xy
    radius = np.hypot(rel[:, 0], rel[:, 1])
    angle = np.arctan2(rel[:, 1], rel[:, 0])
    step = 2.0 * math.pi / wall.facets
    # every facet that some vertex lies beyond: |angle - θ_k| < arccos(a / r)
    reach = np.arccos(np.minimum(wall.apothem / radius, 1.0))
    lo, hi = np.ceil((angle - reach) / step).astype(int), np.floor((angle + reach) / step).astype(int)
    facets = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in zip(lo, hi)]) % wall.facets)
    normals = np.column_stack([np.cos(facets * step), np.sin(facets * step), np.zeros(len(facets))])
    offsets = wall.apothem + normals[:, :2] @ centre_xy
    walls = np.column_stack([normals, -offsets])
    # the site lies inside its cell and, a radius from the wall, inside the polygon
    halfspaces = np.concatenate([ConvexHull(vertices).equations, walls])
    points = HalfspaceIntersection(halfspaces, site).intersections
    return float(ConvexHull(points).volume)


def _tessellate(pyvoro2, points: np.ndarray, lengths: tuple[float, float, float], vertices: bool) -> list[dict]:
    """voro++'s cells of points (N, 3) in the box [0, L]³ (units of the mean diameter).

    pyvoro2.compute checks its input in Python before the C++ call (a per-point scan for
    points closer than voro++ can resolve, 1e-5, and per-element validation): 2/3 of the time
    of a box (benchmarks/bench_voronoi.py). The same check is done here with a cell search
    (order.neighbours_within: numpy for small sets, a k-d tree for large) and the C++
    tessellation called as compute calls it; a pyvoro2 whose internals differ is called the
    public way (test_voronoi holds both to the same volumes)."""
    close_i, close_j, _ = neighbours_within(points, BACKEND_SAFETY_DISTANCE)
    if len(close_i):
        i, j = int(close_i[0]), int(close_j[0])
        raise ContactnetError(f"{len(close_i)} pair(s) of particle centres lie closer than "
                              f"{BACKEND_SAFETY_DISTANCE:g} mean diameters (first: indices {i} and {j}), "
                              "which voro++ cannot resolve", "the atom frame's positions",
                              "remove the duplicated particles from the dump")
    box = pyvoro2.Box(tuple((0.0, float(length)) for length in lengths))
    try:
        from pyvoro2 import _core
        from pyvoro2._internal.spatial.domain_geometry import geometry3d
        native = _core.compute_box_standard
    except ImportError:
        return pyvoro2.compute(points, domain=box, output="cells", return_vertices=vertices,
                               return_faces=False, return_adjacency=False)
    geometry = geometry3d(box)
    blocks = geometry.resolve_block_counts(n_sites=len(points), blocks=None, block_size=None)
    return native(np.ascontiguousarray(points, dtype=np.float64), np.arange(len(points), dtype=np.int32),
                  geometry.native_bounds, blocks, geometry.periodic_axes, INIT_MEMORY, (vertices, False, False))


# voro++'s resolution (pyvoro2's BACKEND_SAFETY_DISTANCE): closer points raise in pyvoro2.compute
BACKEND_SAFETY_DISTANCE = 1e-5
INIT_MEMORY = 8          # voro++'s initial particles per block, pyvoro2.compute's default


@dataclass(frozen=True)
class VoronoiPacking:
    """Per-particle Voronoi cell volumes [m³] and local packing fractions; the container
    volume the cells tile, and (cylinder) the polygon that stands for its wall."""

    cell_volume: np.ndarray        # (N,)
    solid_volume: np.ndarray       # (N,) (4/3)π r³
    local_fraction: np.ndarray     # (N,) solid / cell volume
    container_volume: float        # base area (exact for the polygon: it has the circle's) × height
    lid_z: float
    wall: PolygonWall | None
    clipped: int                   # cells clipped by the cylinder wall


def voronoi_cells(positions: np.ndarray, radii: np.ndarray, container: Any, lid_z: float) -> VoronoiPacking:
    """Voronoi cells of particles (N, 3) of radii (N,) in `container` (shape, centre_xy,
    half_widths, floor_z), closed at z = lid_z (the bed's top)."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    n = len(positions)
    centre = np.asarray(container.centre_xy, dtype=float)
    hx, hy = container.half_widths
    wall = cylinder_facets(hx) if container.shape == "cylinder" else None
    height = lid_z - container.floor_z
    area = math.pi * hx * hx if wall is not None else 4.0 * hx * hy
    inside = side_wall_distance(positions, container) > 0.0
    inside &= (positions[:, 2] > container.floor_z) & (positions[:, 2] < lid_z)
    if n and not inside.all():
        first = int(np.flatnonzero(~inside)[0])
        raise ContactnetError(
            f"{int((~inside).sum())} particle centre(s) lie outside the container that bounds the Voronoi cells "
            f"(first: index {first} at {positions[first].tolist()})",
            f"container {container.shape}, half widths {container.half_widths}, floor z {container.floor_z}",
            "give the container the particles were poured into (--container, or the run's record)")
    if n == 0:
        return VoronoiPacking(np.zeros(0), np.zeros(0), np.zeros(0), area * max(height, 0.0), lid_z, wall, 0)
    pyvoro2 = _pyvoro2()
    scale = 2.0 * float(np.mean(radii))
    origin = np.array([centre[0] - hx, centre[1] - hy, container.floor_z])
    # only a cylinder's cells need their vertices (to be clipped)
    cells = _tessellate(pyvoro2, (positions - origin) / scale, (2.0 * hx / scale, 2.0 * hy / scale, height / scale),
                        wall is not None)
    ids = np.fromiter((cell["id"] for cell in cells), dtype=np.int64, count=len(cells))
    volume = np.zeros(n)
    volume[ids] = np.fromiter((cell["volume"] for cell in cells), dtype=float, count=len(cells))
    clipped = 0
    if wall is not None:
        local_wall = PolygonWall(wall.facets, wall.apothem / scale, wall.max_radial_deviation / scale)
        local_centre = (centre - origin[:2]) / scale
        counts = np.fromiter((len(cell["vertices"]) for cell in cells), dtype=np.int64, count=len(cells))
        vertices = np.array([v for cell in cells for v in cell["vertices"]], dtype=float).reshape(-1, 3)
        # the cells some vertex of which lies beyond the wall, found for all vertices at once
        owner = np.repeat(np.arange(len(cells)), counts)
        leaving = np.unique(owner[_beyond_wall(vertices, local_wall, local_centre)])
        starts = np.concatenate([[0], np.cumsum(counts)])
        for k in leaving:
            cell = cells[k]
            v = _clipped_volume(vertices[starts[k]:starts[k + 1]], np.asarray(cell["site"], dtype=float),
                                local_wall, local_centre)
            clipped += v != cell["volume"]
            volume[cell["id"]] = v
    volume *= scale ** 3
    solid = 4.0 / 3.0 * math.pi * radii ** 3
    return VoronoiPacking(volume, solid, solid / volume, area * height, lid_z, wall, int(clipped))


@dataclass(frozen=True)
class VoronoiSummary:
    """The Voronoi packing of a frame: per region the packing fraction (solid over cell volume
    of its particles) and the mean and spread of the local fractions; their distribution and
    height profile."""

    packing: VoronoiPacking
    regions: dict[str, dict[str, float | int | None]]
    region_of: dict[str, np.ndarray]       # region -> (N,) bool
    histogram_edges: np.ndarray
    histogram: dict[str, np.ndarray]       # region -> counts per bin of local fraction
    z_edges: np.ndarray
    profile: np.ndarray                    # (K,) solid / cell volume of particles centred in each slab

    def to_json(self) -> dict:
        p = self.packing
        wall = None if p.wall is None else {
            "facets": p.wall.facets, "apothem_m": p.wall.apothem,
            "max_radial_deviation_m": p.wall.max_radial_deviation,
            "definition": "cylinder wall taken as the regular polygon of the circle's area"}
        return {"definition": "local packing fraction (4/3)π r³ / V_cell; cells bounded by the container's "
                              "walls and floor and a lid at the bed's top; region fraction = Σ solid / Σ cell",
                "library": "pyvoro2 (voro++)", "container_volume": p.container_volume,
                "cell_volume_sum": float(p.cell_volume.sum()), "lid_z": p.lid_z, "cylinder_wall": wall,
                "clipped_cells": p.clipped,
                "regions": {name: {k: _finite(v) for k, v in row.items()} for name, row in self.regions.items()},
                "histogram": {"edges": self.histogram_edges.tolist(),
                              **{k: v.tolist() for k, v in self.histogram.items()}},
                "height_profile": {"z_edges": self.z_edges.tolist(), "fraction": [_finite(f) for f in self.profile]}}


def _finite(value):
    """A JSON value: NaN (an empty region or slab) is null."""
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


def region_fraction(solid: np.ndarray, cell: np.ndarray) -> float:
    """Σ solid / Σ cell volume: the packing fraction of a set of cells (NaN for none)."""
    total = float(np.sum(cell))
    return float(np.sum(solid) / total) if total > 0 else float("nan")


def voronoi_summary(positions: np.ndarray, radii: np.ndarray, container: Any, bed_top: float,
                    wall_layer: float) -> VoronoiSummary:
    """Voronoi cells and their statistics for the whole bed, its bulk (centres farther than
    `wall_layer` [m] from every wall, the floor and the top) and its wall layer."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    packing = voronoi_cells(positions, radii, container, bed_top)
    solid = packing.solid_volume
    regions = bed_regions(positions, container, bed_top, wall_layer)
    stats: dict[str, dict[str, float | int | None]] = {}
    histogram: dict[str, np.ndarray] = {}
    for name, region in regions.items():
        f = packing.local_fraction[region.inside]
        stats[name] = {"n_particles": int(region.inside.sum()),
                       "packing_fraction": region_fraction(solid[region.inside], packing.cell_volume[region.inside]),
                       "mean_local_fraction": float(f.mean()) if f.size else None,
                       "std_local_fraction": float(f.std(ddof=1)) if f.size > 1 else None}
        # a sphere overlapping its neighbours can exceed its cell by a hair: counted in the last bin
        histogram[name] = np.histogram(np.clip(f, 0.0, 1.0), bins=HISTOGRAM_EDGES)[0]
    d = 2.0 * float(np.mean(radii)) if len(radii) else 1.0
    step = PROFILE_SLAB_IN_DIAMETERS * d
    n_slabs = max(1, math.ceil((bed_top - container.floor_z) / step - 1e-9))
    edges = container.floor_z + step * np.arange(n_slabs + 1)
    slab = np.clip(np.searchsorted(edges, positions[:, 2], side="right") - 1, 0, n_slabs - 1)
    solid_per = np.bincount(slab, weights=solid, minlength=n_slabs)
    cell_per = np.bincount(slab, weights=packing.cell_volume, minlength=n_slabs)
    with np.errstate(invalid="ignore", divide="ignore"):
        profile = np.where(cell_per > 0, solid_per / np.where(cell_per > 0, cell_per, 1.0), np.nan)
    return VoronoiSummary(packing, stats, {k: r.inside for k, r in regions.items()}, HISTOGRAM_EDGES, histogram,
                          edges, profile)
