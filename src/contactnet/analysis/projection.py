"""Contact normals projected on the (φ, θ) plane: angles, cells and maps (paper eqs 8-10).

Each contact contributes its normal n (from i to j) and -n (j's view), so a map is centrally
symmetric, P(φ, θ) = P(φ+π, π-θ). The symmetry is built in rather than hoped for: the cell of
n is found from its angles, and the cell of -n is the mirrored index of that cell (row
T-1-r, column c+P/2), never from -n's own floating-point angles.

Conventions
- φ = atan2(ny, nx) in [0, 2π), θ = arccos(nz) in [0, π] (nz clipped to [-1, 1]).
- Pole (eq 8): a normal with hypot(nx, ny) <= POLE_TOLERANCE is on the z axis; it goes to
  φ = 0 (column 0) for both n and -n. This is the one place where the mirror rule gives way to
  the paper's convention, so P(φ, θ) = P(φ+π, π-θ) holds exactly for every normal off the poles.
- Cells: θ-rows of width Δθ and φ-columns of width Δφ (both `bins_deg`, a divisor of 180),
  indexed [θ-row, φ-column] with θ = 0 in row 0. A cell holds [edge_k, edge_k+1): the lower
  edge is included, the upper one belongs to the next cell, except θ = π which is in the last
  row. An angle less than EDGE_SNAP cell widths below an edge counts as on the edge, so that
  an axis-aligned normal (θ = 90° computed as 89.99999999999999°) is binned by the convention,
  not by rounding noise. For n at θ = π/2 exactly that is row T/2, and -n is then in T/2 - 1.
- Counting: one np.bincount over the cells of n gives C; the -n half is mirror_map(C)
  (rows flipped, columns rolled by P/2), so the sum is symmetric by construction and costs
  one pass over the data (about 5x faster than numpy.histogram2d, benchmarks/bench_projection.py).
- Maps: counts; P = count / total (the paper's quantity, total = 2 × contacts); density per
  steradian P / ΔΩ with ΔΩ = Δφ (cos θ1 - cos θ2) (isotropic = 1/4π); force map = mean normal
  force per cell divided by the largest cell mean, empty cells 0 (never NaN; all zero when
  every force is zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# A normal whose horizontal part is below this is on the pole: 1e-12 rad is far below any
# physical resolution and far above the ~1e-17 noise of a normal computed along z.
POLE_TOLERANCE = 1e-12
# Snap to a cell edge when within this fraction of a cell width (float noise of degrees()).
EDGE_SNAP = 1e-9
ISOTROPIC_DENSITY = 1.0 / (4.0 * math.pi)


@dataclass(frozen=True)
class Binning:
    """The (φ, θ) grid: n_theta rows × n_phi columns of bins_deg degrees; edges in radians."""

    bins_deg: float
    n_theta: int
    n_phi: int
    theta_edges: np.ndarray    # (n_theta + 1,)
    phi_edges: np.ndarray      # (n_phi + 1,)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n_theta, self.n_phi)

    @property
    def cell_solid_angle(self) -> np.ndarray:
        """(n_theta,) solid angle of one cell of each row: Δφ (cos θ1 - cos θ2)."""
        dphi = 2.0 * math.pi / self.n_phi
        return dphi * (np.cos(self.theta_edges[:-1]) - np.cos(self.theta_edges[1:]))

    @property
    def theta_centres(self) -> np.ndarray:
        return 0.5 * (self.theta_edges[:-1] + self.theta_edges[1:])

    @property
    def phi_centres(self) -> np.ndarray:
        return 0.5 * (self.phi_edges[:-1] + self.phi_edges[1:])


def binning(bins_deg: float = 2.0) -> Binning:
    """The grid for cells of `bins_deg` degrees, which must divide 180 (the paper uses 2°)."""
    n_theta = 180.0 / bins_deg
    if bins_deg <= 0 or abs(n_theta - round(n_theta)) > 1e-9:
        raise ValueError(f"bin size {bins_deg}° must divide 180°")
    nt = int(round(n_theta))
    # Edges from integer multiples so that edge k is exactly k·bins_deg in degrees.
    return Binning(float(bins_deg), nt, 2 * nt,
                   np.radians(np.arange(nt + 1) * (180.0 / nt)),
                   np.radians(np.arange(2 * nt + 1) * (180.0 / nt)))


def _components(normals: np.ndarray) -> np.ndarray:
    """(3, M) contiguous copy of the normals: every later pass runs over contiguous memory."""
    return np.ascontiguousarray(np.asarray(normals, dtype=np.float64).reshape(-1, 3).T)


def _pole_mask(nx: np.ndarray, ny: np.ndarray, nz: np.ndarray) -> np.ndarray:
    """Normals on the z axis (hypot(nx, ny) <= POLE_TOLERANCE). hypot is slow, so it runs only
    on the few candidates with |nz| within 1e-15 of 1 (a unit normal on the pole has that)."""
    pole = np.zeros(nz.shape, dtype=bool)
    candidates = np.flatnonzero(np.abs(nz) >= 1.0 - 1e-15)
    if candidates.size:
        pole[candidates] = np.hypot(nx[candidates], ny[candidates]) <= POLE_TOLERANCE
    return pole


def _angles(c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nx, ny, nz = c
    phi = np.arctan2(ny, nx)
    np.add(phi, 2.0 * math.pi, out=phi, where=phi < 0.0)
    phi[phi >= 2.0 * math.pi] = 0.0          # -1e-20 + 2π rounds to 2π
    theta = np.arccos(np.clip(nz, -1.0, 1.0))
    pole = _pole_mask(nx, ny, nz)
    phi[pole] = 0.0                          # eq 8: φ is undefined on the pole; use 0 (also -0.0 inputs)
    return phi, theta, pole


def angles(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ in [0, 2π) and θ in [0, π] of unit normals (M, 3), with the pole convention φ = 0.

    No NaN escapes for finite normals: nz is clipped into [-1, 1], -0.0 and sub-POLE_TOLERANCE
    horizontal parts give φ = 0, and a φ that rounds up to 2π after adding 2π is folded to 0.
    """
    phi, theta, _ = _angles(_components(normals))
    return phi, theta


def _edge_index(value: np.ndarray, cells_per_radian: float, n: int) -> np.ndarray:
    """floor(value · cells_per_radian) with values within EDGE_SNAP below an edge put on it
    (adding EDGE_SNAP before truncation does exactly that), clipped to [0, n)."""
    index = (value * cells_per_radian + EDGE_SNAP).astype(np.intp)   # value >= 0: truncation = floor
    np.minimum(index, n - 1, out=index)
    return index


@dataclass(frozen=True)
class Cells:
    """The cell (row, col) of each contact's n, and whether n is on the pole.

    -n's cell is the mirror (n_theta-1-row, col+n_phi/2), or column 0 on the pole; it is never
    binned from -n's own angles. `index` is the flat cell of n, with pole normals sent to two
    extra slots (n_theta·n_phi for n up, +1 for n down) so that counting can treat them apart.
    """

    row: np.ndarray
    col: np.ndarray
    pole: np.ndarray
    binning: Binning

    @property
    def index(self) -> np.ndarray:
        size = self.binning.n_theta * self.binning.n_phi
        flat = self.row * self.binning.n_phi + self.col
        if self.pole.any():
            flat[self.pole] = size + (self.row[self.pole] != 0)
        return flat


def cells(normals: np.ndarray, grid: Binning, phi_theta: tuple[np.ndarray, np.ndarray] | None = None) -> Cells:
    """Cells of the unit normals (M, 3); pass precomputed (φ, θ) to skip computing the angles."""
    c = _components(normals)
    if phi_theta is None:
        phi, theta, pole = _angles(c)
    else:
        (phi, theta), pole = phi_theta, _pole_mask(*c)
    per_radian = 180.0 / (math.pi * grid.bins_deg)
    row = _edge_index(theta, per_radian, grid.n_theta)
    col = _edge_index(phi, per_radian, grid.n_phi + 1)
    col[col == grid.n_phi] = 0               # a φ snapped onto 2π is φ = 0
    return Cells(row, col, pole, grid)


def mirror_map(values: np.ndarray) -> np.ndarray:
    """A (θ, φ) map seen from the other particle: value at (π - θ, φ + π). Maps may be stacked
    (..., n_theta, n_phi): each is mirrored."""
    return np.roll(values[..., ::-1, :], values.shape[-1] // 2, axis=-1)


def counts_map(index: np.ndarray, grid: Binning, weights: np.ndarray | None = None) -> np.ndarray:
    """Per-cell sum over both partners of each contact, from the flat cells of n (Cells.index).

    One np.bincount over n's cells gives C; -n contributes mirror_map(C), so the result is
    centrally symmetric by construction. Pole normals (the two extra slots) count at φ = 0 in
    both polar rows, for n and for -n.
    """
    size = grid.n_theta * grid.n_phi
    raw = np.bincount(index, weights=weights, minlength=size + 2)
    half = raw[:size].reshape(grid.shape)
    full = half + mirror_map(half)
    on_pole = raw[size] + raw[size + 1]
    full[0, 0] += on_pole
    full[-1, 0] += on_pole
    return full


def density_from_probability(probability: np.ndarray, grid: Binning) -> np.ndarray:
    """P per steradian: divide each row by its cells' solid angle."""
    return probability / grid.cell_solid_angle[:, None]


@dataclass(frozen=True)
class ContactMap:
    """The maps of one contact set, each (n_theta, n_phi) indexed [θ-row, φ-column].

    counts: int64 number of normals (n and -n) per cell; probability: P = counts / total;
    density: P per steradian; force_map: mean normal force per cell / largest cell mean
    (empty cells 0); total = 2 × number of contacts.
    """

    binning: Binning
    counts: np.ndarray
    probability: np.ndarray
    density: np.ndarray
    force_map: np.ndarray
    total: int


def project(normals: np.ndarray, normal_force: np.ndarray | None = None, bins_deg: float = 2.0,
            grid_cells: Cells | None = None) -> ContactMap:
    """Project unit contact normals (M, 3) and their normal forces (M,) on the (φ, θ) grid.

    Every contact is counted twice (n and -n), so the maps satisfy P(φ, θ) = P(φ+π, π-θ)
    exactly off the poles. An empty contact set gives all-zero maps (total 0).
    """
    grid = binning(bins_deg) if grid_cells is None else grid_cells.binning
    c = cells(normals, grid) if grid_cells is None else grid_cells
    index = c.index
    counts = counts_map(index, grid).astype(np.int64)
    total = int(2 * index.shape[0])
    probability = counts / total if total else np.zeros(grid.shape)
    force_map = np.zeros(grid.shape)
    if normal_force is not None and total:
        sums = counts_map(index, grid, weights=np.asarray(normal_force, dtype=np.float64))
        mean = np.divide(sums, counts, out=np.zeros(grid.shape), where=counts > 0)
        peak = mean.max()
        if peak > 0:
            force_map = mean / peak
    return ContactMap(grid, counts, probability, density_from_probability(probability, grid),
                      force_map, total)
