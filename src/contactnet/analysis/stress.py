"""The Love–Weber stress of a granular region and its profile over the height.

    σ_ij = (1/V) Σ_c f_i^c l_j^c

over the contacts c of a region of volume V, with l = x_j - x_i the branch vector from
particle i to particle j and f the force that i exerts on j. With this sign convention a
compressive contact (j pushed away from i, f along l) contributes a positive σ: compression is
positive, as usual in soil mechanics. LIGGGHTS's pair/gran/local `force` is the force on i, so
the force on j from i is its negative (callers pass `force_on_j`).

A contact belongs to the region that holds its midpoint, so adjacent horizontal layers split
the contacts without double counting and the layer stresses add up to the whole. Contacts with
the walls carry no branch vector between two particle centres and are not part of this sum:
the stress is that carried by the particle network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def love_weber(force_on_j: np.ndarray, branch: np.ndarray, volume: float) -> np.ndarray:
    """σ (3, 3) [Pa] of contacts with forces (M, 3) [N] on j from i and branch vectors (M, 3) [m]."""
    force_on_j = np.asarray(force_on_j, dtype=float).reshape(-1, 3)
    branch = np.asarray(branch, dtype=float).reshape(-1, 3)
    if volume <= 0.0:
        raise ValueError(f"the region's volume must be positive, not {volume}")
    return np.einsum("ci,cj->ij", force_on_j, branch) / volume


def principal(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal stresses (ascending) and their directions (columns) of the symmetric part."""
    return np.linalg.eigh(0.5 * (stress + stress.T))


def janssen_ratio(stress: np.ndarray) -> float:
    """K = mean horizontal over vertical normal stress, (σ_xx + σ_yy) / (2 σ_zz); NaN without σ_zz."""
    szz = float(stress[2, 2])
    return float((stress[0, 0] + stress[1, 1]) / (2.0 * szz)) if szz != 0.0 else float("nan")


@dataclass(frozen=True)
class StressLayer:
    """One horizontal layer [z_lo, z_hi) of a container: its stress and Janssen's K."""

    z_lo: float
    z_hi: float
    n_contacts: int
    stress: np.ndarray
    janssen_ratio: float

    def to_json(self) -> dict:
        k = self.janssen_ratio
        return {"z_lo": self.z_lo, "z_hi": self.z_hi, "n_contacts": self.n_contacts,
                "stress": self.stress.tolist(), "janssen_ratio": k if np.isfinite(k) else None}


def layer_profile(force_on_j: np.ndarray, branch: np.ndarray, midpoints: np.ndarray,
                  base_area: float, z_edges: np.ndarray) -> list[StressLayer]:
    """Love–Weber stress of each horizontal layer between consecutive `z_edges` [m] of a
    container with cross-section `base_area` [m²]; contacts are assigned by their midpoint's z."""
    z = np.asarray(midpoints, dtype=float).reshape(-1, 3)[:, 2]
    force_on_j = np.asarray(force_on_j, dtype=float).reshape(-1, 3)
    branch = np.asarray(branch, dtype=float).reshape(-1, 3)
    layers = []
    for lo, hi in zip(z_edges[:-1], z_edges[1:]):
        inside = (z >= lo) & (z < hi)
        sigma = love_weber(force_on_j[inside], branch[inside], base_area * (hi - lo))
        layers.append(StressLayer(float(lo), float(hi), int(inside.sum()), sigma, janssen_ratio(sigma)))
    return layers
