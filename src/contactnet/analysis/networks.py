"""Strong and weak force networks (Radjai, Wolf, Jean & Moreau 1998) and the distribution of
normal forces.

Contacts carrying more than the mean normal force <f> form the strong network, the others the
weak one. Radjai et al. found that the strong network carries nearly all the deviatoric stress
and is anisotropic along the major principal direction, while the weak one is nearly isotropic
(or oriented across it). Each network's share of the stress is the share of its Love–Weber sum
in the total (mean stress and deviator separately), and each gets its own fabric anisotropy.

The distribution of x = f/<f> above the mean decays roughly exponentially, P(x) ∝ exp(-β x).
The maximum-likelihood rate of an exponential tail above x = 1 is β = 1/mean(x - 1) (the tail
is shifted to start at 0), with standard error β/sqrt(n) for n tail contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactnet.analysis.anisotropy import deviator, deviators, magnitude, magnitudes


@dataclass(frozen=True)
class ForceNetworks:
    """The split of a contact set at the mean normal force."""

    mean_force: float
    strong: np.ndarray            # (M,) bool: normal force above the mean
    strong_fraction: float        # share of the contacts in the strong network
    strong_pressure_share: float  # share of the mean stress p = tr σ / 3 carried by the strong network
    strong_deviator_share: float  # share of the deviator magnitude carried by the strong network
    strong_fabric: float          # a^c magnitude of the strong network's normals
    weak_fabric: float
    tail_rate: float              # β of P(f/<f>) ∝ exp(-β f/<f>) above the mean
    tail_rate_error: float
    tail_count: int

    def to_json(self) -> dict:
        def clean(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None
        return {"mean_force": clean(self.mean_force), "strong_fraction": clean(self.strong_fraction),
                "strong_pressure_share": clean(self.strong_pressure_share),
                "strong_deviator_share": clean(self.strong_deviator_share),
                "strong_fabric_anisotropy": clean(self.strong_fabric), "weak_fabric_anisotropy": clean(self.weak_fabric),
                "tail_rate": clean(self.tail_rate), "tail_rate_error": clean(self.tail_rate_error),
                "tail_count": self.tail_count}


def _fabric_anisotropy(normals: np.ndarray) -> float:
    if len(normals) == 0:
        return float("nan")
    return magnitude(7.5 * deviator(normals.T @ normals / len(normals)))


def exponential_tail(x: np.ndarray, start: float = 1.0) -> tuple[float, float, int]:
    """Maximum-likelihood rate β (and its standard error) of P(x) ∝ exp(-β x) for x > start."""
    tail = np.asarray(x, dtype=float)
    tail = tail[tail > start] - start
    n = int(tail.size)
    if n < 2 or tail.mean() == 0.0:
        return float("nan"), float("nan"), n
    beta = 1.0 / float(tail.mean())
    return beta, beta / np.sqrt(n), n


def strong_shares(normal_force: np.ndarray, stress_terms: np.ndarray,
                  weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each row of contact weights (B, M) (a bootstrap's resamples, or a row of ones): the
    weighted mean normal force (B,), the strong contacts above it (B, M), and the strong
    network's shares of the mean stress and of the deviator magnitude (B,); NaN where the total
    has none. stress_terms: the contacts' f ⊗ l (M, 3, 3)."""
    fn = np.asarray(normal_force, dtype=float)
    w = np.atleast_2d(np.asarray(weights, dtype=float))
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (w @ fn) / w.sum(axis=1)
    strong = fn[None, :] > mean[:, None]
    flat = stress_terms.reshape(len(fn), 9)
    pressure, dev = stress_shares(w @ flat, (w * strong) @ flat)
    return mean, strong, pressure, dev


def stress_shares(total_sum: np.ndarray, part_sum: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A part's shares of the mean stress and of the deviator magnitude (B,), from each row's
    Σ w f⊗l over all contacts and over the part's (B, 9); NaN where the total has none."""
    total = total_sum.reshape(-1, 3, 3)
    part = part_sum.reshape(-1, 3, 3)
    p_total = np.trace(total, axis1=1, axis2=2)
    dev_total = magnitudes(deviators(0.5 * (total + total.transpose(0, 2, 1))))
    dev_part = magnitudes(deviators(0.5 * (part + part.transpose(0, 2, 1))))
    with np.errstate(invalid="ignore", divide="ignore"):
        pressure = np.where(p_total != 0.0, np.trace(part, axis1=1, axis2=2) / p_total, np.nan)
        dev = np.where(dev_total > 0.0, dev_part / dev_total, np.nan)
    return pressure, dev


def force_networks(normals: np.ndarray, normal_force: np.ndarray, stress_terms: np.ndarray) -> ForceNetworks:
    """Split contacts at the mean normal force. `stress_terms` (M, 3, 3) are the contacts' f ⊗ l
    (their Love–Weber terms before the division by the volume, which cancels in the shares)."""
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    fn = np.asarray(normal_force, dtype=float)
    m = len(fn)
    if m == 0 or not np.all(np.isfinite(fn)):
        nan = float("nan")
        return ForceNetworks(nan, np.zeros(m, bool), nan, nan, nan, nan, nan, nan, nan, 0)
    means, strongs, pressures, deviators = strong_shares(fn, stress_terms, np.ones((1, m)))
    mean, strong, pressure_share, deviator_share = float(means[0]), strongs[0], float(pressures[0]), float(deviators[0])
    beta, beta_err, n_tail = exponential_tail(fn / mean) if mean > 0.0 else (float("nan"), float("nan"), 0)
    return ForceNetworks(mean, strong, float(strong.mean()), pressure_share, deviator_share,
                         _fabric_anisotropy(normals[strong]), _fabric_anisotropy(normals[~strong]),
                         beta, beta_err, n_tail)
