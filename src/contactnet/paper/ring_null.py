"""The equator ring's azimuthal period decided per seed, with a null that respects the
correlation of the contacts of one particle.

Schuster's test (measures.ring_spectrum) assumes independent contacts: its null variance of the
ring's Fourier coefficient F_m = Σ_views e^{-imφ} is 4 n (n ring contacts, each seen twice, and
for even m both views add). The contacts of one particle are not independent: the six in-layer
contacts of a sphere in a hexagonal layer all add to m = 6, whatever the layer's orientation,
so a polycrystal of randomly turned grains would pass for a lattice. The variance that allows
any correlation between contacts sharing a particle (the variance of resampling whole
particles, in closed form) is

    V_m = 4 (Σ_p |S_p,m|² - n),   S_p,m = Σ over the ring contacts of particle p of e^{-imφ},

because Σ_p |S_p,m|² counts every contact twice (once per owner) and every pair of contacts
that share a particle once. For independent contacts E[V_m] = 4 n, Schuster's. V_m is never
taken below 4 n, so this test is never more confident than Schuster's. The statistic
z_m = |F_m|² / V_m is exponential with mean 1 when the particles' contact stars have no common
orientation (many particles: the central limit theorem). It still counts order shared by
neighbouring particles as order, which is what the paper's "spots at regular distances" are.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from contactnet.errors import ContactnetError
from contactnet.paper.measures import EQUATOR_DEG, PERIODOGRAM_ALPHA, _max_exponential_p

# The largest harmonic tested: the 2° columns of the map resolve m <= 90; 90 keeps the same
# family of even harmonics (2, 4, ..., 90) as the map's periodogram.
MAX_HARMONIC = 90


@dataclass(frozen=True)
class RobustRing:
    """One seed's ring test: dominant even harmonic, its z and the p-value of the largest z."""

    dominant: int
    z: float
    p_value: float
    n_contacts: int

    @property
    def significant(self) -> bool:
        return self.p_value < PERIODOGRAM_ALPHA


def robust_ring_test(normals: np.ndarray, owner_i: np.ndarray, owner_j: np.ndarray) -> RobustRing:
    """The ring test of one contact set: normals (M, 3), the two particles of each contact.

    The ring is the contacts with θ (of n or -n, the same here) within EQUATOR_DEG. The
    dominant harmonic maximises z_m over even m; the p-value is that of the maximum of the
    M independent exponentials, 1 - (1 - e^{-z})^M.
    """
    normals = np.asarray(normals, dtype=float)
    theta = np.degrees(np.arccos(np.clip(normals[:, 2], -1.0, 1.0)))
    ring = (theta >= EQUATOR_DEG[0]) & (theta <= EQUATOR_DEG[1])
    n = int(ring.sum())
    harmonics = np.arange(2, MAX_HARMONIC + 1, 2)
    if n < 2:
        return RobustRing(0, 0.0, 1.0, n)
    phi = np.arctan2(normals[ring, 1], normals[ring, 0])
    waves = np.exp(-1j * harmonics[None, :] * phi[:, None])          # (n, H)
    owners = np.concatenate([np.asarray(owner_i)[ring], np.asarray(owner_j)[ring]])
    _, index = np.unique(owners, return_inverse=True)
    per_particle = np.zeros((index.max() + 1, harmonics.size), dtype=complex)
    np.add.at(per_particle, index, np.concatenate([waves, waves]))
    coefficient = 2.0 * waves.sum(axis=0)
    variance = np.maximum(4.0 * ((np.abs(per_particle) ** 2).sum(axis=0) - n), 4.0 * n)
    z = np.abs(coefficient) ** 2 / variance
    best = int(np.argmax(z))
    return RobustRing(int(harmonics[best]), float(z[best]),
                      _max_exponential_p(float(z[best]), harmonics.size, 1), n)


def load_contacts(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """normals (M, 3) and the ids of both particles from an analysis's contacts.csv.gz."""
    try:
        with gzip.open(path, "rt", encoding="utf-8") as fh:
            table = pd.read_csv(fh, comment="#")
        return (table[["nx", "ny", "nz"]].to_numpy(float), table["id_i"].to_numpy(np.int64),
                table["id_j"].to_numpy(np.int64))
    except (OSError, KeyError, ValueError, EOFError) as exc:
        raise ContactnetError(f"cannot read the contacts of an analysis: {exc}", str(path),
                              "rerun the case with --rerun") from None
