"""Rotation-invariant local order: Steinhardt bond-order parameters per particle and the
rotational power spectrum of the contact-normal distribution.

For particle i with bonds b to its neighbours (unit vectors r̂_b):

    q_lm(i) = (1/N_b) Σ_b Y_lm(r̂_b)
    q_l(i)  = sqrt(4π/(2l+1) Σ_m |q_lm|²)
    w_l(i)  = Σ_{m1+m2+m3=0} (l l l; m1 m2 m3) q_lm1 q_lm2 q_lm3 / (Σ_m |q_lm|²)^(3/2)

(Steinhardt, Nelson & Ronchetti 1983). Perfect lattices with their nearest-neighbour shells give
q4, q6, w6 = 0.19094, 0.57452, -0.01316 (FCC, 12 neighbours), 0.09722, 0.48476, -0.01244 (HCP),
0.76376, 0.35355, 0.01316 (simple cubic, 6).

A particle is called FCC- or HCP-like when q6 ≥ CRYSTAL_Q6 (0.40, between HCP's 0.485 and the
0.2–0.35 of random close packings of spheres with their 12 nearest neighbours) and its (q4, q6)
lies within REFERENCE_RADIUS of that lattice's point (the nearer one); otherwise disorder-like
(which includes other orders, such as simple cubic). The references hold for the full shell of
nearest neighbours, so the classification wants geometric neighbours within a cutoff (the first
minimum of g(r), about 1.2–1.4 d, NEIGHBOUR_CUTOFF_IN_DIAMETERS by default), not contacts alone;
the result says which neighbours it used.

The spectrum S_l = sqrt(4π/(2l+1) Σ_m |<Y_lm(n)>|²) over the contact normals n and -n is 1 for
l = 0, vanishes for odd l by the central symmetry, and for isotropic normals is of order the
noise 1/sqrt(N_c) for even l > 0. A lattice's rings and spots show as peaks at high even l,
which the second-rank fabric (l = 2) averages away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from contactnet.analysis import touching

CRYSTAL_Q6 = 0.40
# half the distance between the FCC and HCP points in the (q4, q6) plane (0.13): a point nearer
# than this to one of them is nearer to it than to the other by construction
REFERENCE_RADIUS = 0.065
NEIGHBOUR_CUTOFF_IN_DIAMETERS = 1.2
LATTICE_Q4_Q6 = {"fcc": (0.19094, 0.57452), "hcp": (0.09722, 0.48476)}


def _angles(unit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    theta = np.arccos(np.clip(unit[:, 2], -1.0, 1.0))
    phi = np.arctan2(unit[:, 1], unit[:, 0])
    return theta, phi


def harmonics(l: int, unit: np.ndarray) -> np.ndarray:
    """Y_lm (M, 2l+1) of unit vectors, m = -l..l (complex, orthonormal on the sphere, with the
    Condon–Shortley phase: scipy.special.sph_harm_y's convention, which a test holds this to).

    The fully normalised associated Legendre functions come from the standard recurrences in l
    at fixed m (stable for every degree used here): P̄_mm = -sqrt((2m+1)/2m) sinθ P̄_(m-1)(m-1),
    P̄_(m+1)m = sqrt(2m+3) cosθ P̄_mm, P̄_lm = a (cosθ P̄_(l-1)m - b P̄_(l-2)m) with
    a = sqrt((4l²-1)/(l²-m²)), b = sqrt(((l-1)²-m²)/(4(l-1)²-1)); Y_l(-m) = (-1)^m conj(Y_lm).
    All orders come from one pass, instead of scipy's one call per m."""
    theta, phi = _angles(np.asarray(unit, dtype=float).reshape(-1, 3))
    x, sine = np.cos(theta), np.sin(theta)
    # rows m = -l..l, each contiguous (the callers read one order at a time); returned transposed
    out = np.empty((2 * l + 1, len(theta)), dtype=complex)
    turn = np.exp(1j * phi)                        # e^{imφ} by one product per order
    phase = np.ones(len(theta), dtype=complex)
    diagonal = np.full(len(theta), math.sqrt(1.0 / (4.0 * math.pi)))     # P̄_mm, m = 0 first
    for m in range(l + 1):
        if m > 0:
            diagonal = -math.sqrt((2 * m + 1) / (2 * m)) * sine * diagonal
            phase = phase * turn
        previous, current = None, diagonal
        for degree in range(m + 1, l + 1):
            if degree == m + 1:
                previous, current = current, math.sqrt(2 * m + 3) * x * current
                continue
            a = math.sqrt((4 * degree * degree - 1) / (degree * degree - m * m))
            b = math.sqrt(((degree - 1) ** 2 - m * m) / (4 * (degree - 1) ** 2 - 1))
            previous, current = current, a * (x * current - b * previous)
        np.multiply(current, phase, out=out[l + m])
        if m > 0:
            np.conjugate(out[l + m], out=out[l - m])
            if m % 2:
                np.negative(out[l - m], out=out[l - m])
    return out.T


# harmonics of this many vectors at a time: (chunk, 2l+1) complex arrays stay a few tens of MB
HARMONICS_CHUNK = 200_000


@lru_cache(maxsize=None)
def wigner_3j(j1: int, j2: int, j3: int, m1: int, m2: int, m3: int) -> float:
    """The Wigner 3j symbol of integer arguments, by the Racah formula."""
    if m1 + m2 + m3 != 0 or not abs(j1 - j2) <= j3 <= j1 + j2 or max(abs(m1) - j1, abs(m2) - j2, abs(m3) - j3) > 0:
        return 0.0
    f = math.factorial
    triangle = f(j1 + j2 - j3) * f(j1 - j2 + j3) * f(-j1 + j2 + j3) / f(j1 + j2 + j3 + 1)
    pre = math.sqrt(triangle * f(j1 + m1) * f(j1 - m1) * f(j2 + m2) * f(j2 - m2) * f(j3 + m3) * f(j3 - m3))
    total = 0.0
    for k in range(0, j1 + j2 + j3 + 1):
        denominators = (k, j1 + j2 - j3 - k, j1 - m1 - k, j2 + m2 - k, j3 - j2 + m1 + k, j3 - j1 - m2 + k)
        if min(denominators) < 0:
            continue
        total += (-1) ** k / math.prod(f(d) for d in denominators)
    return (-1) ** (j1 - j2 - m3) * pre * total


def _w_from_qlm(l: int, qlm: np.ndarray) -> np.ndarray:
    """w_l of each row of q_lm (N, 2l+1)."""
    total = np.zeros(qlm.shape[0], dtype=complex)
    rows = np.ascontiguousarray(qlm.T)      # one order per row: the products stream through memory
    for m1 in range(-l, l + 1):
        for m2 in range(-l, l + 1):
            m3 = -m1 - m2
            if abs(m3) > l:
                continue
            c = wigner_3j(l, l, l, m1, m2, m3)
            if c:
                total += c * rows[m1 + l] * rows[m2 + l] * rows[m3 + l]
    norm = np.sum(np.abs(qlm) ** 2, axis=1) ** 1.5
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0.0, total.real / np.where(norm > 0.0, norm, 1.0), np.nan)


@dataclass(frozen=True)
class BondOrder:
    """Per-particle q4, q6, w4, w6 (NaN for a particle without neighbours), neighbour counts, the
    classification and the fractions of FCC-, HCP- and disorder-like particles among those with
    neighbours."""

    q4: np.ndarray
    q6: np.ndarray
    w4: np.ndarray
    w6: np.ndarray
    neighbours: np.ndarray
    kind: np.ndarray              # "fcc", "hcp", "disordered" or "none" per particle
    fractions: dict[str, float]
    neighbour_rule: str

    def to_json(self) -> dict:
        def mean(a: np.ndarray) -> float | None:
            good = a[np.isfinite(a)]
            return float(good.mean()) if good.size else None
        return {"neighbour_rule": self.neighbour_rule, "mean_q4": mean(self.q4), "mean_q6": mean(self.q6),
                "mean_w4": mean(self.w4), "mean_w6": mean(self.w6), "fractions": self.fractions}


def bond_order(n_particles: int, index_i: np.ndarray, index_j: np.ndarray, bond: np.ndarray,
               neighbour_rule: str = "contacts") -> BondOrder:
    """Steinhardt parameters of `n_particles` from bonds (i, j) with vectors `bond` (M, 3) from
    i to j; each bond counts for both of its particles (j sees -bond)."""
    index_i = np.asarray(index_i, dtype=np.int64)
    index_j = np.asarray(index_j, dtype=np.int64)
    bond = np.asarray(bond, dtype=float).reshape(-1, 3)
    length = np.linalg.norm(bond, axis=1)
    unit = bond / np.where(length > 0.0, length, 1.0)[:, None]
    owners = np.concatenate([index_i, index_j])
    vectors = np.concatenate([unit, -unit])
    counts = np.bincount(owners, minlength=n_particles).astype(float)
    # each chunk's sums are taken over the particles it holds (its owners renumbered 0..U-1):
    # the same additions in the same order as a bincount over all N particles, which costs
    # O(N) a chunk and made the bond order O(N²) (1 M particles: 30 chunks, 6 GB of zeroed
    # counts for l = 6); a particle absent from a chunk would only have had +0 added
    chunks = []
    for start in range(0, len(vectors), HARMONICS_CHUNK):
        held, renumbered = np.unique(owners[start:start + HARMONICS_CHUNK], return_inverse=True)
        chunks.append((start, held, renumbered))
    values: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for l in (4, 6):
        rows = np.zeros((2 * l + 1, n_particles), dtype=complex)     # one order per row, as summed
        for start, held, renumbered in chunks:
            y = harmonics(l, vectors[start:start + HARMONICS_CHUNK])
            for k in range(2 * l + 1):
                rows[k, held] += (np.bincount(renumbered, y[:, k].real, len(held))
                                  + 1j * np.bincount(renumbered, y[:, k].imag, len(held)))
        qlm = np.ascontiguousarray(rows.T)
        with np.errstate(invalid="ignore", divide="ignore"):
            qlm = qlm / counts[:, None]
        ql = np.sqrt(4.0 * np.pi / (2 * l + 1) * np.sum(np.abs(qlm) ** 2, axis=1))
        ql[counts == 0] = np.nan
        values[l] = (ql, _w_from_qlm(l, np.nan_to_num(qlm)))
        values[l][1][counts == 0] = np.nan
    q4, w4 = values[4]
    q6, w6 = values[6]
    kind = np.full(n_particles, "none", dtype=object)
    has = counts > 0
    kind[has] = "disordered"
    crystal = has & (q6 >= CRYSTAL_Q6)
    d_fcc = np.hypot(q4 - LATTICE_Q4_Q6["fcc"][0], q6 - LATTICE_Q4_Q6["fcc"][1])
    d_hcp = np.hypot(q4 - LATTICE_Q4_Q6["hcp"][0], q6 - LATTICE_Q4_Q6["hcp"][1])
    kind[crystal & (d_fcc <= REFERENCE_RADIUS)] = "fcc"
    kind[crystal & (d_hcp <= REFERENCE_RADIUS)] = "hcp"
    n_has = int(has.sum())
    fractions = {k: (float(np.sum(kind == k)) / n_has if n_has else 0.0) for k in ("fcc", "hcp", "disordered")}
    return BondOrder(q4, q6, w4, w6, counts.astype(np.int64), kind, fractions, neighbour_rule)


def neighbours_within(positions: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All pairs closer than `cutoff` [m]: (index_i, index_j, bond vectors from i to j), i < j,
    ordered by (i, j), so the bond order's sums run in one order whichever search found them.

    The pairs are those of contact detection's cell search (analysis.touching) for spheres of
    radius cutoff / 2, which reach exactly the cutoff: in numpy up to touching.SMALL_SPHERES
    points, compiled on both cores above, the same pairs either way. scipy's k-d tree
    (query_pairs) finds the same pairs but for a distance within an ulp of the cutoff (d <= r
    against sqrt(d²) <= r) and took longer: jittered lattices, cutoff 1.2 d, idle machine,
    300 763 points 0.41 s with its lexsort against 0.13 s, 1 M points 1.51 s against 0.41 s
    (the same 2 970 000 pairs)."""
    positions = np.ascontiguousarray(np.asarray(positions, dtype=float).reshape(-1, 3))
    n = len(positions)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    i, j, _, _ = touching.touching_pairs(positions, np.full(n, 0.5 * cutoff), np.arange(n), 0.0)
    return i, j, positions[j] - positions[i]


@dataclass(frozen=True)
class PowerSpectrum:
    """S_l of the contact normals for l = 0..l_max and the isotropic noise level 1/sqrt(N_c)."""

    degrees: np.ndarray
    power: np.ndarray
    noise: float

    def to_json(self) -> dict:
        return {"degrees": self.degrees.tolist(), "power": self.power.tolist(),
                "isotropic_noise": self.noise if np.isfinite(self.noise) else None}


def normal_power_spectrum(normals: np.ndarray, l_max: int = 12) -> PowerSpectrum:
    """Rotational power spectrum of the centrally symmetric normal distribution (n and -n).

    Y_lm(-n) = (-1)^l Y_lm(n), so over n and -n the odd degrees cancel exactly and an even
    degree's mean equals its mean over n alone: only the even degrees are evaluated, on n."""
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    degrees = np.arange(l_max + 1)
    power = np.zeros(l_max + 1)
    if len(normals) == 0:
        return PowerSpectrum(degrees, power, float("nan"))
    for l in degrees[::2]:
        total = sum(harmonics(int(l), normals[start:start + HARMONICS_CHUNK]).sum(axis=0)
                    for start in range(0, len(normals), HARMONICS_CHUNK))
        mean = total / len(normals)
        power[l] = math.sqrt(4.0 * math.pi / (2 * l + 1) * float(np.sum(np.abs(mean) ** 2)))
    return PowerSpectrum(degrees, power, 1.0 / math.sqrt(len(normals)))
