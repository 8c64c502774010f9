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
  row. An angle within EDGE_SNAP cell widths of an edge counts as on the edge, so that an
  axis-aligned normal (θ = 90° computed as 89.99999999999999°) is binned by the convention,
  not by rounding noise. For n at θ = π/2 exactly that is row T/2, and -n is then in T/2 - 1.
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


def angles(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ in [0, 2π) and θ in [0, π] of unit normals (M, 3), with the pole convention φ = 0.

    No NaN escapes: nz is clipped into [-1, 1], -0.0 and sub-POLE_TOLERANCE horizontal parts
    give φ = 0, and a φ that rounds up to 2π after adding 2π is folded back to 0.
    """
    n = np.asarray(normals, dtype=np.float64)
    nx, ny, nz = n[:, 0], n[:, 1], n[:, 2]
    theta = np.arccos(np.clip(nz, -1.0, 1.0))
    phi = np.arctan2(ny, nx)
    phi = np.where(phi < 0.0, phi + 2.0 * math.pi, phi)
    pole = np.hypot(nx, ny) <= POLE_TOLERANCE
    phi = np.where(pole | (phi >= 2.0 * math.pi) | ~np.isfinite(phi), 0.0, phi)
    return phi, theta


def _edge_index(value_deg: np.ndarray, width_deg: float, n: int) -> np.ndarray:
    """floor(value / width) with values within EDGE_SNAP of an edge put on it, clipped to [0, n)."""
    q = value_deg / width_deg
    nearest = np.rint(q)
    q = np.where(np.abs(q - nearest) < EDGE_SNAP, nearest, q)
    return np.clip(np.floor(q).astype(np.int64), 0, n - 1)


@dataclass(frozen=True)
class Cells:
    """Cell indices of each contact's n (row, col) and of its -n (mirror_row, mirror_col)."""

    row: np.ndarray
    col: np.ndarray
    mirror_row: np.ndarray
    mirror_col: np.ndarray
    binning: Binning

    def flat(self) -> tuple[np.ndarray, np.ndarray]:
        """Flattened cell index (row * n_phi + col) of n and of -n."""
        p = self.binning.n_phi
        return self.row * p + self.col, self.mirror_row * p + self.mirror_col


def cells(normals: np.ndarray, grid: Binning, phi_theta: tuple[np.ndarray, np.ndarray] | None = None) -> Cells:
    """Cells of n and of -n for unit normals (M, 3); pass precomputed (φ, θ) to skip angles()."""
    phi, theta = angles(normals) if phi_theta is None else phi_theta
    row = _edge_index(np.degrees(theta), grid.bins_deg, grid.n_theta)
    col = _edge_index(np.degrees(phi), grid.bins_deg, grid.n_phi)
    mirror_row = grid.n_theta - 1 - row
    n = np.asarray(normals, dtype=np.float64)
    pole = np.hypot(n[:, 0], n[:, 1]) <= POLE_TOLERANCE
    # -n's φ is φ+π, except on the pole where eq 8's φ = 0 holds for both partners.
    mirror_col = np.where(pole, 0, (col + grid.n_phi // 2) % grid.n_phi)
    return Cells(row, col, mirror_row, mirror_col, grid)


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


def counts_map(flat_n: np.ndarray, flat_mirror: np.ndarray, grid: Binning,
               weights: np.ndarray | None = None) -> np.ndarray:
    """Sum over both partners of each contact, per cell, by np.bincount on flat indices."""
    size = grid.n_theta * grid.n_phi
    total = np.bincount(flat_n, weights=weights, minlength=size) + \
        np.bincount(flat_mirror, weights=weights, minlength=size)
    return total.reshape(grid.shape)


def density_from_probability(probability: np.ndarray, grid: Binning) -> np.ndarray:
    """P per steradian: divide each row by its cells' solid angle."""
    return probability / grid.cell_solid_angle[:, None]


def project(normals: np.ndarray, normal_force: np.ndarray | None = None, bins_deg: float = 2.0,
            grid_cells: Cells | None = None) -> ContactMap:
    """Project unit contact normals (M, 3) and their normal forces (M,) on the (φ, θ) grid.

    Every contact is counted twice (n and -n), so the maps satisfy P(φ, θ) = P(φ+π, π-θ)
    exactly off the poles. An empty contact set gives all-zero maps (total 0).
    """
    grid = binning(bins_deg) if grid_cells is None else grid_cells.binning
    c = cells(normals, grid) if grid_cells is None else grid_cells
    flat_n, flat_mirror = c.flat()
    counts = counts_map(flat_n, flat_mirror, grid).astype(np.int64)
    total = int(2 * flat_n.shape[0])
    probability = counts / total if total else np.zeros(grid.shape)
    force_map = np.zeros(grid.shape)
    if normal_force is not None and total:
        sums = counts_map(flat_n, flat_mirror, grid, weights=np.asarray(normal_force, dtype=np.float64))
        mean = np.divide(sums, counts, out=np.zeros(grid.shape), where=counts > 0)
        peak = mean.max()
        if peak > 0:
            force_map = mean / peak
    return ContactMap(grid, counts, probability, density_from_probability(probability, grid),
                      force_map, total)
