"""The contacts' columns that the network measures sum, and the measures computed from the
sums: one place for both estimators of their noise (measure_noise's bootstraps and
measure_noise_delta's influence functions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactnet.analysis.anisotropy import contact_anisotropy, force_anisotropies, magnitudes
from contactnet.analysis.networks import stress_shares


def safe_ratio(numerator: np.ndarray, denominator: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denominator > 0, numerator / np.where(denominator > 0, denominator, 1.0), np.nan)


CONTACT_MEASURES = ("a_c", "a_n", "a_t", "strong_pressure_share", "strong_deviator_share")


@dataclass(frozen=True)
class ContactColumns:
    """The contacts' numbers that the contact measures sum, as contiguous arrays (built once per
    frame for the bootstrap's statistic and the delta method alike): region membership
    (M, R) uint8, n⊗n, f_t⊗n and f⊗l flattened (M, 9), f_n (M,), stress layer (M,) (-1: none)."""

    member: np.ndarray
    nn: np.ndarray
    ftn: np.ndarray
    terms: np.ndarray
    fn: np.ndarray
    layer: np.ndarray
    n_layers: int


def contact_columns(regions: dict[str, np.ndarray], normals, normal_force, tangential, terms,
                    layer: np.ndarray, n_layers: int) -> ContactColumns:
    """The ContactColumns of contacts with unit normals (M, 3), normal forces (M,), tangential
    forces (M, 3), f⊗l (M, 3, 3), regions (name -> (M,) bool) and stress layers (M,)."""
    member = np.ascontiguousarray(np.column_stack([np.asarray(inside, bool) for inside in regions.values()])
                                  .reshape(len(normal_force), len(regions)).astype(np.uint8))
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    nn = np.ascontiguousarray((normals[:, :, None] * normals[:, None, :]).reshape(-1, 9))
    ftn = np.ascontiguousarray((np.asarray(tangential, float).reshape(-1, 3)[:, :, None]
                                * normals[:, None, :]).reshape(-1, 9))
    flat = np.ascontiguousarray(np.asarray(terms, dtype=float).reshape(-1, 9))
    fn = np.ascontiguousarray(normal_force, dtype=float)
    return ContactColumns(member, nn, ftn, flat, fn, np.ascontiguousarray(layer, dtype=np.int64), n_layers)


def region_measures(total: np.ndarray, s_nn: np.ndarray, s_terms: np.ndarray, s_chi_n: np.ndarray,
                    s_chi_t: np.ndarray, s_strong: np.ndarray) -> np.ndarray:
    """The CONTACT_MEASURES (B, 5) of one region from its sums (B,) and (B, 9): Σu, Σu n⊗n,
    Σu f⊗l, Σu f_n n⊗n/(1 + a^c:nn), Σu f_t⊗n/(1 + a^c:nn) and the strong contacts' Σu f⊗l,
    by the formulas of anisotropy and networks; NaN where Σu <= 0."""
    b = len(total)
    a_c = contact_anisotropy(total, s_nn)
    a_n, a_t, _ = force_anisotropies(total, s_chi_n, s_chi_t)
    pressure, deviator_share = stress_shares(s_terms, s_strong)
    columns = np.column_stack([magnitudes(a_c.reshape(b, 3, 3)), magnitudes(a_n), magnitudes(a_t),
                               pressure, deviator_share])
    columns[total <= 0] = np.nan
    return columns


def janssen_of_sums(diagonal_sums: np.ndarray) -> np.ndarray:
    """Janssen's K = (Σ σ_xx + Σ σ_yy) / (2 Σ σ_zz) from a layer's diagonal sums (3, ...) of
    Σu f⊗l (the volume cancels); NaN without σ_zz."""
    return safe_ratio(diagonal_sums[0] + diagonal_sums[1], 2.0 * diagonal_sums[2])
