"""Statistics of a packing and its contact network, beside the (φ, θ) maps.

Definitions used (each said once, here):
- Coordination number Z = 2M/N over all particles, and the mechanical Z_m without rattlers.
  Rattlers are particles with fewer than K contacts (K = 2 unless asked), removed ITERATIVELY:
  removing one lowers its neighbours' counts, which may make them rattlers too. Walls count
  only where their contacts per particle are given (extra_contacts; Z = (2M + W)/N then).
- Core region: more than 2 d (d = mean diameter) from every wall and the floor; the top of the
  core is 2 d below the free surface (not a wall, but the bed thins out there). The surface is
  taken where the bed is, not at its highest particle: the core's cross-section is cut into
  columns 1 d wide, each column's top is its highest particle top, and the surface is the
  SURFACE_QUANTILE of those tops, so a heap (a cone of repose) does not put its loose flanks
  inside the core. A bed too shallow for any core 2 d below that surface (a smoke-size bed of a
  few diameters) falls back to 2 d below its highest particle top, and says so
  (PackingProfile.core_top_from). Packing fraction = solid volume inside / core volume, with exact
  sphere-slab volumes in z (spherical caps) and, laterally, a sphere counted when its centre
  lies inside the core cross-section (unbiased for a bed of uniform density; exact for a
  lattice whose cells align with the core edge).
- Fabric tensor (Satake) F = <n ⊗ n> over contacts; deviator D = F - I/3; the anisotropy
  tensor a_ij = (15/2) D_ij, so that the normal density is (1 + a_ij n_i n_j)/4π to second
  order; the scalar anisotropy is a = sqrt((3/2) a_ij a_ij).
- θ profile: the fraction of normals per θ-row (P summed over φ) and per steradian
  (divided by the row's solid angle 2π (cos θ1 - cos θ2)); isotropic = 1/4π.
- Equator fraction: normals (n and -n) with θ in [80°, 100°] (isotropic: cos 80° = 0.1736).
- Noise: bootstrap over contacts (resampled with replacement, seeded), per-cell std of P and
  of the density averaged over cells, and the per-row std of the θ profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from contactnet.analysis.contacts import ContactSet
from contactnet.case.model import CONTAINER_SHAPES
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame
from contactnet.analysis.projection import Binning, Cells
from contactnet.analysis.resample import contact_resamples, particle_resamples

RATTLER_MIN_CONTACTS = 2
CORE_MARGIN_IN_DIAMETERS = 2.0
# The median column top: the surface where the bed is over half its cross-section (a lower
# quantile would be safer against a heap, but the lowest column moves with one missing sphere).
SURFACE_QUANTILE = 0.5
SURFACE_COLUMN_IN_DIAMETERS = 1.0
EQUATOR_BAND_DEG = (80.0, 100.0)


# --------------------------------------------------------------------------- coordination

def contacts_per_particle(contacts: ContactSet, n_particles: int) -> np.ndarray:
    """(N,) number of particle-particle contacts of each atom (indices into the atom frame)."""
    if contacts.n and (contacts.index_i.min() < 0 or contacts.index_j.min() < 0):
        raise ValueError("contacts are not indexed into an atom frame")
    return np.bincount(contacts.index_i, minlength=n_particles) + \
        np.bincount(contacts.index_j, minlength=n_particles)


@dataclass(frozen=True)
class TypeCoordination:
    """Partial coordination by particle type: `partial[a, b]` is the mean number of contacts a
    particle of type types[a] has with particles of type types[b] (Σ_b partial[a, b] is the mean
    particle-particle coordination of type a); `with_walls[a]` the mean wall contacts added."""

    types: np.ndarray            # (T,) the type labels, ascending
    n_particles: np.ndarray      # (T,)
    partial: np.ndarray          # (T, T)
    with_walls: np.ndarray       # (T,)

    def to_json(self) -> dict:
        return {"types": self.types.tolist(), "n_particles": self.n_particles.tolist(),
                "partial": self.partial.tolist(), "mean": (self.partial.sum(axis=1) + self.with_walls).tolist(),
                "wall_contacts": self.with_walls.tolist()}


@dataclass(frozen=True)
class Coordination:
    mean: float                    # Z = (2M + W)/N over all particles (W: wall contacts, when given)
    mean_without_rattlers: float   # mechanical Z_m = (2M' + W')/N' after iterative rattler removal
    n_rattlers: int
    per_particle: np.ndarray = field(repr=False)   # (N,) particle contacts plus wall contacts
    rattler_threshold: int = RATTLER_MIN_CONTACTS
    rattler: np.ndarray | None = field(default=None, repr=False)   # (N,) bool
    by_type: TypeCoordination | None = None
    wall_contacts_counted: bool = False
    wall_contacts: int = 0         # particle-wall contacts counted in the above (mesh walls only)

    @property
    def rattler_fraction(self) -> float:
        n = len(self.per_particle)
        return self.n_rattlers / n if n else float("nan")


def _by_type(contacts: ContactSet, types: np.ndarray, extra: np.ndarray) -> TypeCoordination:
    labels, code = np.unique(np.asarray(types), return_inverse=True)
    t = len(labels)
    counts = np.bincount(code, minlength=t)
    pair = np.zeros((t, t))
    # each contact is one contact of i with j's type and one of j with i's type
    np.add.at(pair, (code[contacts.index_i], code[contacts.index_j]), 1.0)
    np.add.at(pair, (code[contacts.index_j], code[contacts.index_i]), 1.0)
    walls = np.bincount(code, weights=extra, minlength=t)
    return TypeCoordination(labels, counts, pair / counts[:, None], walls / counts)


def coordination(contacts: ContactSet, n_particles: int, *, rattler_threshold: int = RATTLER_MIN_CONTACTS,
                 extra_contacts: np.ndarray | None = None, types: np.ndarray | None = None) -> Coordination:
    """Mean coordination Z and mechanical Z_m without rattlers: particles with fewer than
    `rattler_threshold` contacts, removed iteratively (a removed rattler no longer holds its
    neighbours). `extra_contacts` (N,) are contacts per particle that are not in `contacts`,
    such as particle-wall contacts: they count toward Z and toward a particle's contacts in the
    rattler test (a wall never becomes a rattler). `types` (N,) gives the partial coordination
    by particle type."""
    extra = np.zeros(n_particles) if extra_contacts is None else np.asarray(extra_contacts, dtype=float)
    if extra.shape != (n_particles,):
        raise ValueError(f"extra_contacts must have one count per particle ({n_particles}), not {extra.shape}")
    per_particle = contacts_per_particle(contacts, n_particles) + extra.astype(np.int64)
    mean = (2.0 * contacts.n + float(extra.sum())) / n_particles if n_particles else 0.0
    alive = np.ones(n_particles, dtype=bool)
    keep = np.ones(contacts.n, dtype=bool)
    while True:
        z = np.bincount(contacts.index_i[keep], minlength=n_particles) + \
            np.bincount(contacts.index_j[keep], minlength=n_particles) + extra
        rattler = alive & (z < rattler_threshold)
        if not rattler.any():
            break
        alive &= ~rattler
        keep &= alive[contacts.index_i] & alive[contacts.index_j]
    n_alive = int(alive.sum())
    mean_nr = (2.0 * int(keep.sum()) + float(extra[alive].sum())) / n_alive if n_alive else 0.0
    by_type = _by_type(contacts, types, extra) if types is not None and n_particles else None
    return Coordination(mean, mean_nr, n_particles - n_alive, per_particle, rattler_threshold, ~alive, by_type,
                        extra_contacts is not None, int(extra.sum()))


# --------------------------------------------------------------------------- packing fraction

@dataclass(frozen=True)
class ContainerGeometry:
    """The container geometry that bounds the core region: cuboid (half_widths x, y) or cylinder (radius), axis
    through centre_xy, floor at floor_z. `assumed` says how it was obtained."""

    shape: str
    centre_xy: tuple[float, float]
    half_widths: tuple[float, float]     # cuboid: (hx, hy); cylinder: (R, R)
    floor_z: float
    assumed: str = "given"
    height: float | None = None          # wall height [m] when known (a run's case); else the bed's top is used

    @classmethod
    def from_geometry(cls, shape: str, half_width: float, assumed: str = "run parameters",
                      height: float | None = None, floor: float = 0.0) -> "ContainerGeometry":
        """The project's geometry: floor at z = 0 (at `floor` once a settlement step has lowered
        it), axis x = y = 0 (parameters.Geometry). A user's mesh is taken as its enclosing
        cylinder (half_width its radius), and `assumed` says so."""
        if shape == "mesh":
            return cls("cylinder", (0.0, 0.0), (half_width, half_width), floor,
                       f"{assumed}: the enclosing cylinder of the container mesh (a hopper's cone counted as cylinder)",
                       height)
        if shape not in CONTAINER_SHAPES:
            raise ContactnetError(f"unknown container shape {shape!r}", "container",
                                  f"choose one of {', '.join(CONTAINER_SHAPES)}")
        return cls(shape, (0.0, 0.0), (half_width, half_width), floor, assumed, height)

    @classmethod
    def from_bounding_box(cls, atoms: AtomFrame) -> "ContainerGeometry":
        """Assumption when nothing is known: a cuboid whose walls touch the outermost spheres
        and whose floor touches the lowest one. A frame without particles has no box."""
        if atoms.n == 0:
            raise ContactnetError("the frame has no particles, so no container can be assumed around them",
                                  f"timestep {atoms.timestep}", "analyse a frame with particles")
        lo = atoms.positions - atoms.radii[:, None]
        hi = atoms.positions + atoms.radii[:, None]
        lo, hi = lo.min(axis=0), hi.max(axis=0)
        return cls("cuboid", (float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2),
                   (float(hi[0] - lo[0]) / 2, float(hi[1] - lo[1]) / 2), float(lo[2]),
                   "bounding box of the particles (cuboid, walls and floor touching the outermost spheres)")


@dataclass(frozen=True)
class PackingProfile:
    core_fraction: float
    z_edges: np.ndarray          # (K+1,) slab edges [m]
    fraction: np.ndarray         # (K,) solid fraction per slab
    core_z: tuple[float, float]
    core_half_widths: tuple[float, float]
    container: ContainerGeometry
    core_top_from: str = "surface"       # or "highest particle" (bed too shallow: see module doc)


def _volume_below(u: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Volume of a sphere below a plane at height u above its centre (cap of height R + u)."""
    u = np.clip(u, -radius, radius)
    return math.pi * (radius + u) ** 2 * (2.0 * radius - u) / 3.0


def slab_volumes(zc: np.ndarray, radius: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(K,) exact solid volume of spheres (centre heights zc, radii) in each slab between
    increasing edges (K+1,). O(N) in time and memory: each sphere adds its part to the few
    slabs it spans (one np.bincount per slab offset), never an N x K table."""
    n_slabs = edges.shape[0] - 1
    total = np.zeros(n_slabs)
    if zc.size == 0:
        return total
    # slabs holding the sphere's bottom and top; spheres outside the edges are clipped onto the
    # end slabs, where their exact part is zero
    first = np.clip(np.searchsorted(edges, zc - radius, side="right") - 1, 0, n_slabs - 1)
    last = np.clip(np.searchsorted(edges, zc + radius, side="left") - 1, 0, n_slabs - 1)
    span = last - first
    for offset in range(int(span.max()) + 1):
        spans = np.flatnonzero(span >= offset) if offset else slice(None)
        slab, z, r = first[spans] + offset, zc[spans], radius[spans]
        part = _volume_below(edges[slab + 1] - z, r) - _volume_below(edges[slab] - z, r)
        total += np.bincount(slab, weights=part, minlength=n_slabs)
    return total


def surface_height(atoms: AtomFrame, inside: np.ndarray, dx: np.ndarray, dy: np.ndarray, d: float) -> float:
    """Height of the free surface over the particles `inside` a cross-section: the
    SURFACE_QUANTILE of the highest particle tops of its columns 1 d wide (see module doc).
    dx, dy are the particles' offsets from the container axis."""
    width = SURFACE_COLUMN_IN_DIAMETERS * d
    tops = atoms.positions[inside, 2] + atoms.radii[inside]
    if tops.size == 0:
        return float(np.max(atoms.positions[:, 2] + atoms.radii))
    column = (np.floor(dx[inside] / width).astype(np.int64), np.floor(dy[inside] / width).astype(np.int64))
    _, index = np.unique(np.column_stack(column), axis=0, return_inverse=True)
    highest = np.full(int(index.max()) + 1, -np.inf)
    np.maximum.at(highest, index.ravel(), tops)
    return float(np.quantile(highest, SURFACE_QUANTILE))


def packing_profile(atoms: AtomFrame, container: ContainerGeometry, slab_in_diameters: float = 1.0) -> PackingProfile:
    """Solid fraction of the core region and its profile in horizontal slabs (see module doc)."""
    if atoms.n == 0:
        raise ContactnetError("the frame has no particles, so it has no packing fraction",
                              f"timestep {atoms.timestep}", "analyse a frame with particles")
    d = 2.0 * float(np.mean(atoms.radii))
    margin = CORE_MARGIN_IN_DIAMETERS * d
    hx, hy = (w - margin for w in container.half_widths)
    z_lo = container.floor_z + margin
    dx = atoms.positions[:, 0] - container.centre_xy[0]
    dy = atoms.positions[:, 1] - container.centre_xy[1]
    if container.shape == "cylinder":
        inside = dx ** 2 + dy ** 2 < hx ** 2
        area = math.pi * hx ** 2
    else:
        inside = (np.abs(dx) < hx) & (np.abs(dy) < hy)
        area = 4.0 * hx * hy
    z_hi = surface_height(atoms, inside, dx, dy, d) - margin
    top_from = "surface"
    if z_hi <= z_lo:
        z_hi = float(np.max(atoms.positions[:, 2] + atoms.radii)) - margin
        top_from = "highest particle"
    if hx <= 0 or hy <= 0 or z_hi <= z_lo:
        raise ContactnetError(
            "the packing has no core region more than 2 diameters from every wall, floor and the top",
            f"container {container.shape} half width {container.half_widths}, bed surface {z_hi + margin:.4g} m",
            "analyse a larger packing, or give the right container geometry")
    # whole slabs of about the asked thickness, stretched to end at the core top (the 1e-9
    # keeps a core of exactly k slabs from losing one to rounding)
    n_slabs = max(1, int(math.floor((z_hi - z_lo) / (slab_in_diameters * d) + 1e-9)))
    edges = np.linspace(z_lo, z_hi, n_slabs + 1)
    zc, r = atoms.positions[inside, 2], atoms.radii[inside]
    fraction = slab_volumes(zc, r, edges) / (area * np.diff(edges))
    inside_core = _volume_below(z_hi - zc, r) - _volume_below(z_lo - zc, r)
    core = float(inside_core.sum() / (area * (z_hi - z_lo)))
    return PackingProfile(core, edges, fraction, (z_lo, z_hi), (hx, hy), container, top_from)


# --------------------------------------------------------------------------- fabric

@dataclass(frozen=True)
class Fabric:
    tensor: np.ndarray           # (3, 3) <n n>
    eigenvalues: np.ndarray      # (3,) descending
    eigenvectors: np.ndarray     # (3, 3) columns
    deviator_norm: float         # sqrt(D_ij D_ij)
    anisotropy: float            # sqrt(3/2 a_ij a_ij), a = 15/2 D


def fabric(normals: np.ndarray) -> Fabric:
    """Satake fabric tensor of unit normals (M, 3) and its anisotropy (definitions in module doc)."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if n.shape[0] == 0:
        # no contact, no fabric: every value is undefined (NaN here, null in summary.json)
        undefined = np.full((3, 3), np.nan)
        return Fabric(undefined, np.full(3, np.nan), undefined.copy(), math.nan, math.nan)
    tensor = n.T @ n / n.shape[0]
    values, vectors = np.linalg.eigh(tensor)
    order = np.argsort(values)[::-1]
    dev = tensor - np.eye(3) * np.trace(tensor) / 3.0
    a = 7.5 * dev
    return Fabric(tensor, values[order], vectors[:, order], float(np.sqrt(np.sum(dev * dev))),
                  float(np.sqrt(1.5 * np.sum(a * a))))


# --------------------------------------------------------------------------- θ profile, equator

@dataclass(frozen=True)
class ThetaProfile:
    theta_edges: np.ndarray      # (T+1,)
    probability: np.ndarray      # (T,) fraction of normals per row
    density: np.ndarray          # (T,) per steradian


def row_solid_angle(grid: Binning) -> np.ndarray:
    """(T,) solid angle of a whole θ-row: 2π (cos θ1 - cos θ2)."""
    return grid.cell_solid_angle * grid.n_phi


def theta_profile(probability: np.ndarray, grid: Binning) -> ThetaProfile:
    """θ profile of a P map (T, P): row sums, and row sums per steradian."""
    rows = probability.sum(axis=1)
    return ThetaProfile(grid.theta_edges, rows, rows / row_solid_angle(grid))


def equator_fraction(theta: np.ndarray, band_deg: tuple[float, float] = EQUATOR_BAND_DEG) -> float:
    """Fraction of normals with θ in [band] (θ of n; -n has π - θ, in the band iff n is)."""
    if theta.size == 0:
        return float("nan")
    deg = np.degrees(theta)
    return float(np.mean((deg >= band_deg[0]) & (deg <= band_deg[1])))


# --------------------------------------------------------------------------- bootstrap noise

@dataclass(frozen=True)
class MapNoise:
    resamples: int
    seed: int
    probability_std: float       # mean over cells of the per-cell std of P
    density_std: float           # mean over cells of the per-cell std of the density [1/sr]
    theta_profile_std: np.ndarray = field(repr=False)   # (T,) std of the per-steradian θ profile
    probability_std_map: np.ndarray = field(repr=False)  # (T, P)
    method: str = "bootstrap over contacts"


@dataclass(frozen=True)
class ContactOwners:
    """Which particles a contact's two views belong to: n (from i to j) is particle i's view of
    the contact, -n is particle j's. index_i, index_j: (M,) indices among n_particles."""

    index_i: np.ndarray
    index_j: np.ndarray
    n_particles: int


def bootstrap_noise(grid_cells: Cells, resamples: int = 200, seed: int = 1,
                    owners: ContactOwners | None = None) -> MapNoise:
    """Noise of the P map by resampling with replacement `resamples` times.

    With `owners`, whole particles are resampled: the contacts of one particle are correlated
    (they share its position in the packing), so drawing N particles from the N, each drawn
    particle bringing its views of its contacts, respects that correlation. Without owners the
    M contacts are resampled (both partners of a drawn contact count). The per-cell std over the
    resamples measures the map's noise. The resamples are drawn on aggregates of the contacts
    (analysis.resample): over contacts independent of M, over particles one compiled pass of N
    draws each, with the distributions of drawing contacts or particles one by one.
    """
    grid = grid_cells.binning
    index = grid_cells.index
    m = index.shape[0]
    if m == 0 or resamples < 2:
        zeros = np.zeros(grid.shape)
        return MapNoise(resamples, seed, 0.0, 0.0, np.zeros(grid.n_theta), zeros)
    rng = np.random.default_rng(seed)
    if owners is not None:
        maps = particle_resamples(index, owners.index_i, owners.index_j, owners.n_particles, grid,
                                  resamples, rng)
    else:
        maps = contact_resamples(index, grid, resamples, rng)
    std = maps.std(axis=0, ddof=1)
    rows = maps.sum(axis=2)
    density_std = std / grid.cell_solid_angle[:, None]
    profile_std = rows.std(axis=0, ddof=1) / row_solid_angle(grid)
    method = ("bootstrap over particles (each contact's n and -n belong to its two particles)"
              if owners is not None else "bootstrap over contacts")
    return MapNoise(resamples, seed, float(std.mean()), float(density_std.mean()), profile_std, std, method)
