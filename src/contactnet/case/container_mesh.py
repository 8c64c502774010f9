"""Containers as triangle meshes: the cuboid and the cylinder generated, a hopper silo, reading
meshes through meshio, writing STL (ASCII: the lines meshio's writer gives, without importing
meshio, which costs a run ~0.1-0.5 s of start-up; binary: through meshio), and the geometry a
mesh implies (open edges, enclosed volume, cross-section radius).

Conventions: axis z, floor (the lowest point) at z = 0, centred on x = y = 0 (case.model's
Container). Triangles are oriented with their normals pointing out of the container, so that
the signed volume below the rim is positive; an open top is the one hole a container may have.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.atomic import atomic_path

# A cylinder's circle is a polygon of this many sides. Its inscribed radius is R cos(pi/n),
# 0.9981 R for n = 48: a particle at the wall is then at most 0.2 % of R closer to the axis
# than on the true cylinder, less than 1 % of a diameter in every case the paper runs (R <= 10 d).
CIRCLE_SEGMENTS = 48


@dataclass(frozen=True)
class TriangleMesh:
    """points (P, 3) [m], triangles (T, 3) point indices."""

    points: np.ndarray
    triangles: np.ndarray

    def scaled(self, factor: float) -> "TriangleMesh":
        return TriangleMesh(self.points * factor, self.triangles)

    def translated(self, shift: np.ndarray) -> "TriangleMesh":
        return TriangleMesh(self.points + np.asarray(shift, dtype=float), self.triangles)

    def area_vectors(self) -> np.ndarray:
        """(T, 3): each triangle's normal times its area (right-hand rule of its point order)."""
        a, b, c = (self.points[self.triangles[:, k]] for k in range(3))
        return 0.5 * np.cross(b - a, c - a)

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points.min(axis=0), self.points.max(axis=0)


# LIGGGHTS refuses triangles with an angle below its `curvature` (fix mesh/surface: "minimum
# angle ... lower than the specified curvature"), and a tall thin side triangle is such a one:
# walls are cut into rings no taller than this many widths of a segment (smallest angle
# atan(1/8) = 7°; a 120 mm wall of 0.5 mm segments uncut, 0.26°, was refused).
RING_ASPECT = 8.0


def _ring(radius: float, z: float, n: int, phase: float = 0.0) -> np.ndarray:
    angles = phase + np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(n, z)])


def _band(lower: int, upper: int, n: int) -> list[list[int]]:
    """Triangles joining two rings of n points starting at `lower` and `upper`, normals outward
    for rings counter-clockwise seen from above with the lower ring first."""
    out = []
    for i in range(n):
        j = (i + 1) % n
        out += [[lower + i, lower + j, upper + j], [lower + i, upper + j, upper + i]]
    return out


def _revolve(profile: list[tuple[float, float]], n: int, phase: float = 0.0) -> TriangleMesh:
    """A container of revolution: the (radius, z) profile from the floor's rim up to the top rim,
    swept as an n-gon, its first ring closed by a floor disc, its top open. Each profile segment
    is cut into rings of at most RING_ASPECT segment widths."""
    chord = 2.0 * max(r for r, _ in profile) * math.sin(math.pi / n)
    rings = [profile[0]]
    for (r0, z0), (r1, z1) in zip(profile[:-1], profile[1:]):
        pieces = max(1, math.ceil(math.hypot(r1 - r0, z1 - z0) / (RING_ASPECT * chord)))
        rings += [(r0 + (r1 - r0) * k / pieces, z0 + (z1 - z0) * k / pieces) for k in range(1, pieces + 1)]
    z_floor = profile[0][1]
    points = [np.array([[0.0, 0.0, z_floor]])] + [_ring(r, z, n, phase) for r, z in rings]
    tris = [[0, 1 + (i + 1) % n, 1 + i] for i in range(n)]         # the floor, normals down
    for k in range(len(rings) - 1):
        tris += _band(1 + k * n, 1 + (k + 1) * n, n)
    return TriangleMesh(np.vstack(points), np.array(tris, dtype=np.int64))


def cylinder_mesh(radius: float, height: float, segments: int = CIRCLE_SEGMENTS) -> TriangleMesh:
    """An open-topped cylinder: floor disc at z = 0 and side wall up to `height`."""
    return _revolve([(radius, 0.0), (radius, height)], segments)


def cuboid_mesh(half_width: float, height: float) -> TriangleMesh:
    """An open-topped box of square base 2 half_width: floor at z = 0 and four side walls, a
    'cylinder' of four segments turned by 45° so that its sides are parallel to x and y."""
    return _revolve([(half_width * math.sqrt(2.0), 0.0), (half_width * math.sqrt(2.0), height)], 4, math.pi / 4)


def hopper_silo_mesh(radius: float, height: float, hopper_height: float, outlet_radius: float,
                     segments: int = CIRCLE_SEGMENTS) -> TriangleMesh:
    """A cylindrical silo of `radius` whose conical hopper (from the outlet at z = 0 up to
    `hopper_height`) narrows to a closed outlet disc of `outlet_radius`; open top at `height`."""
    if not 0.0 < outlet_radius < radius or not 0.0 < hopper_height < height:
        raise ValueError("a hopper silo needs 0 < outlet_radius < radius and 0 < hopper_height < height")
    return _revolve([(outlet_radius, 0.0), (radius, hopper_height), (radius, height)], segments)


def joined(*meshes: TriangleMesh) -> TriangleMesh:
    """One mesh of several, their triangles in the order given (point indices shifted)."""
    offsets = np.cumsum([0] + [m.points.shape[0] for m in meshes[:-1]])
    return TriangleMesh(np.vstack([m.points for m in meshes]),
                        np.vstack([m.triangles + o for m, o in zip(meshes, offsets)]).astype(np.int64))


def split_floor(mesh: TriangleMesh) -> tuple[TriangleMesh, TriangleMesh]:
    """(the walls, the floor) of a container: the floor is the triangles lying in the plane of
    its lowest point (to 1e-9 of its height), the walls everything else."""
    z = mesh.points[mesh.triangles, 2]
    low = float(mesh.points[:, 2].min())
    tol = 1e-9 * max(float(np.ptp(mesh.points[:, 2])), 1e-300)
    floor = np.all(np.abs(z - low) <= tol, axis=1)
    return TriangleMesh(mesh.points, mesh.triangles[~floor]), TriangleMesh(mesh.points, mesh.triangles[floor])


def write_stl(path: str | Path, mesh: TriangleMesh, *, binary: bool = False) -> Path:
    """Write a mesh as STL through a temporary name (LIGGGHTS reads ASCII STL)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if binary:
            import meshio  # here: only a binary STL needs it, and it is slow to import

            meshio.write_points_cells(str(tmp), mesh.points, [("triangle", mesh.triangles)],
                                      file_format="stl", binary=True)
        else:
            _write_ascii_stl(tmp, mesh)
    return path


def _write_ascii_stl(path: Path, mesh: TriangleMesh) -> None:
    """ASCII STL as meshio 5.3 writes it (its stl._write_ascii, which test_container_mesh compares
    byte for byte): unit normals from the cross product, numbers formatted as numpy floats."""
    pts = np.asarray(mesh.points)[np.asarray(mesh.triangles)]
    normals = np.cross(pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0])
    nrm = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    normals = (normals.T / nrm).T
    with open(path, "w") as fh:
        fh.write("solid\n")
        for local_pts, normal in zip(pts, normals):
            fh.write("\n".join(["facet normal {} {} {}".format(*normal), " outer loop",
                                "  vertex {} {} {}".format(*local_pts[0]),
                                "  vertex {} {} {}".format(*local_pts[1]),
                                "  vertex {} {} {}".format(*local_pts[2]),
                                " endloop", "endfacet"]) + "\n")
        fh.write("endsolid\n")


def read_mesh(path: str | Path) -> TriangleMesh:
    """The triangles of a mesh file meshio reads (STL ASCII or binary, and the others it knows),
    with coincident points merged (STL repeats every point per facet). Raises OSError or
    meshio's errors on a file it cannot read; case.reader turns them into located errors."""
    import meshio  # here: only reading a mesh file needs it, and it is slow to import

    with warnings.catch_warnings():
        # meshio's STL reader tests for the binary layout with a product that overflows on ASCII files
        warnings.simplefilter("ignore", RuntimeWarning)
        m = meshio.read(str(path))
    tris = [c.data for c in m.cells if c.type == "triangle"]
    if not tris:
        raise ValueError("the file holds no triangles")
    points = np.asarray(m.points, dtype=float)
    # merge points equal to 1e-9 of the mesh size (STL's float32 coordinates repeat exactly)
    scale = float(np.ptp(points, axis=0).max()) or 1.0
    keys = np.round(points / (scale * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return TriangleMesh(points[first], inverse.reshape(-1)[np.concatenate(tris)].astype(np.int64))


def open_edges(mesh: TriangleMesh) -> np.ndarray:
    """(E, 2) point pairs of the edges that only one triangle has (the rims of holes)."""
    edges = np.sort(np.concatenate([mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]],
                                    mesh.triangles[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return unique[counts == 1]


def misoriented_edges(mesh: TriangleMesh) -> int:
    """How many edges two triangles traverse in the same direction (their normals disagree)."""
    directed = np.concatenate([mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]], mesh.triangles[:, [2, 0]]])
    _, counts = np.unique(directed, axis=0, return_counts=True)
    return int(np.sum(counts > 1))


def rim_height(mesh: TriangleMesh) -> float:
    return float(mesh.points[:, 2].max())


def enclosed_volume(mesh: TriangleMesh) -> float:
    """Volume [m³] a container mesh holds below its rim (the highest z), open top allowed.

    With the top closed by a lid at the rim, V = ∮ (z_rim − z)(−n_z) dA: the lid adds nothing
    (z = z_rim there), and z is linear on a triangle, so its centroid's z integrates it exactly.
    The sign is taken off, so either consistent orientation gives the volume."""
    return _volume_under_lid(mesh, rim_height(mesh))


def _volume_under_lid(mesh: TriangleMesh, top: float) -> float:
    centroid_z = mesh.points[mesh.triangles, 2].mean(axis=1)
    return abs(float(np.sum((top - centroid_z) * -mesh.area_vectors()[:, 2])))


def radius_profile(mesh: TriangleMesh, heights: np.ndarray) -> np.ndarray:
    """The radius of the largest disc on the axis that fits inside the walls at each height:
    the smallest distance from the axis to where the mesh's edges and triangles cross the
    plane z = h (nan where nothing crosses it)."""
    heights = np.asarray(heights, dtype=float)
    p = mesh.points[mesh.triangles]                       # (T, 3, 3)
    out = np.full(heights.shape, np.nan)
    for k, h in enumerate(heights):
        best = math.inf
        for a, b in ((0, 1), (1, 2), (2, 0)):
            za, zb = p[:, a, 2], p[:, b, 2]
            crossing = (np.minimum(za, zb) <= h) & (np.maximum(za, zb) >= h) & (za != zb)
            if np.any(crossing):
                t = (h - za[crossing]) / (zb[crossing] - za[crossing])
                xy = p[crossing, a, :2] + t[:, None] * (p[crossing, b, :2] - p[crossing, a, :2])
                best = min(best, float(np.hypot(xy[:, 0], xy[:, 1]).min()))
        if math.isfinite(best):
            out[k] = best
    return out


def clip_polygon(polygon: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The part of a convex polygon (K, 3) where normal·x >= offset (Sutherland-Hodgman)."""
    if polygon.shape[0] == 0:
        return polygon
    side = polygon @ normal - offset
    out = []
    for k in range(polygon.shape[0]):
        p, q, sp, sq = polygon[k], polygon[(k + 1) % polygon.shape[0]], side[k], side[(k + 1) % polygon.shape[0]]
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            out.append(p + (q - p) * (sp / (sp - sq)))
    return np.array(out).reshape(-1, 3)


def polygon_area(polygon: np.ndarray) -> float:
    """Area [m²] of a planar convex polygon (K, 3)."""
    if polygon.shape[0] < 3:
        return 0.0
    total = np.zeros(3)
    for k in range(1, polygon.shape[0] - 1):
        total += np.cross(polygon[k] - polygon[0], polygon[k + 1] - polygon[0])
    return 0.5 * float(np.linalg.norm(total))


def volume_below(mesh: TriangleMesh, height: float) -> float:
    """Volume [m³] of the container below `height`: its triangles clipped there, the cut closed by
    the lid that enclosed_volume's formula does not need."""
    down = np.array([0.0, 0.0, -1.0])
    pieces = []
    for tri in mesh.points[mesh.triangles]:
        piece = clip_polygon(tri, down, -height)
        pieces += [[piece[0], piece[k], piece[k + 1]] for k in range(1, piece.shape[0] - 1)]
    if not pieces:
        return 0.0
    points = np.array(pieces).reshape(-1, 3)
    # the lid of the cut is at `height`, where the formula's integrand vanishes
    return _volume_under_lid(TriangleMesh(points, np.arange(points.shape[0], dtype=np.int64).reshape(-1, 3)), height)


def height_holding(mesh: TriangleMesh, volume: float) -> float:
    """The height [m] below which the container holds `volume` [m³] (bisection on volume_below,
    to 1e-6 of the container's height); its rim height if it holds less."""
    lo, hi = 0.0, rim_height(mesh)
    if volume_below(mesh, hi) <= volume:
        return hi
    while hi - lo > 1e-6 * rim_height(mesh):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if volume_below(mesh, mid) < volume else (lo, mid)
    return 0.5 * (lo + hi)
