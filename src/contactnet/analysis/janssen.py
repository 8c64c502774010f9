"""Janssen's law of the wall stress in a silo, and its fit to a measured profile.

In a column of hydraulic radius R_h = A/P (D/4 for a cylinder) filled with a bed of bulk
density ρ_b, the horizontal (wall-normal) stress at depth z below the surface is
    σ_h(z) = σ_∞ (1 − exp(−z/z₀)),   σ_∞ = ρ_b g R_h / μ_w,   z₀ = R_h / (K μ_w)
(Janssen 1895; Sperl 2006), with K the ratio of horizontal to vertical stress and μ_w the wall
friction mobilised. The fit of σ_∞ and z₀ gives μ_w and K; the stress is within 5 % of its
saturation σ_∞ below the saturation depth z₀ ln 20 ≈ 3 z₀.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from contactnet.errors import ContactnetError

# The share of σ_∞ the stress has reached at the saturation depth reported.
SATURATED_SHARE = 0.95


def janssen_stress(depth: np.ndarray, K: float, mu_w: float, bulk_density: float, gravity: float,
                   hydraulic_radius: float) -> np.ndarray:
    """σ_h [Pa] at each depth [m] below the bed surface (module doc)."""
    depth = np.asarray(depth, dtype=float)
    saturation = bulk_density * gravity * hydraulic_radius / mu_w
    return saturation * (1.0 - np.exp(-depth * K * mu_w / hydraulic_radius))


@dataclass(frozen=True)
class JanssenFit:
    """K and μ_w of the fit, with their standard errors (from the fit's covariance), σ_∞ [Pa],
    z₀ [m], the saturation depth [m] and the fit's rms relative residual."""

    K: float
    mu_w: float
    K_error: float
    mu_w_error: float
    saturation_stress: float
    decay_length: float
    saturation_depth: float
    rms_relative_residual: float
    points: int

    def to_dict(self) -> dict:
        return asdict(self)


def fit_janssen(depth: np.ndarray, stress: np.ndarray, bulk_density: float, gravity: float,
                hydraulic_radius: float) -> JanssenFit:
    """Least-squares fit of σ_∞ (1 − exp(−z/z₀)) to wall-normal stresses [Pa] at depths [m];
    K and μ_w follow from σ_∞ = ρ_b g R_h/μ_w and z₀ = R_h/(K μ_w). Needs 3 points or more
    with positive stress; a profile that does not bend (no saturation within it) gives large errors."""
    depth, stress = np.asarray(depth, float), np.asarray(stress, float)
    keep = np.isfinite(depth) & np.isfinite(stress) & (depth > 0)
    depth, stress = depth[keep], stress[keep]
    if depth.size < 3 or not np.any(stress > 0):
        raise ContactnetError(f"a Janssen fit needs at least 3 depths with a wall stress, got {depth.size}",
                              "wall loads", "analyse a taller bed, or use thinner height bands")
    deepest = float(depth.max())
    guess = (float(stress.max()) * 1.2, deepest / 2.0)
    from scipy.optimize import curve_fit  # here: ~0.3-1.5 s to import, and only a run with walls fits

    try:
        (sat, z0), cov = curve_fit(lambda z, s, l: s * (1.0 - np.exp(-z / l)), depth, stress, p0=guess,
                                   bounds=([0.0, 1e-12], [np.inf, np.inf]), maxfev=20000)
    except RuntimeError as exc:
        raise ContactnetError(f"the Janssen fit did not converge: {exc}", "wall loads",
                              "check the wall-stress profile (figure wall_loads_*.png)") from None
    err = np.sqrt(np.clip(np.diag(cov), 0.0, np.inf))
    mu_w = bulk_density * gravity * hydraulic_radius / sat
    K = hydraulic_radius / (mu_w * z0)          # = sat / (ρ_b g z0)
    # relative errors: μ_w ∝ 1/σ_∞, K ∝ σ_∞/z₀ (first-order propagation, covariance kept)
    rel_sat, rel_z0 = err[0] / sat, err[1] / z0
    corr = cov[0, 1] / (sat * z0)
    K_rel = math.sqrt(max(rel_sat ** 2 + rel_z0 ** 2 - 2.0 * corr, 0.0))
    model = sat * (1.0 - np.exp(-depth / z0))
    rms = float(np.sqrt(np.mean(((stress - model) / np.maximum(model, 1e-300)) ** 2)))
    return JanssenFit(K=float(K), mu_w=float(mu_w), K_error=float(K * K_rel), mu_w_error=float(mu_w * rel_sat),
                      saturation_stress=float(sat), decay_length=float(z0),
                      saturation_depth=float(-z0 * math.log(1.0 - SATURATED_SHARE)),
                      rms_relative_residual=rms, points=int(depth.size))
