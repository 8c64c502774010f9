"""Contact and force anisotropies of a 3-D contact network and the stress–force–fabric relation.

The directional distributions are expanded to second order (Rothenburg & Bathurst 1989; 3-D
form of Ouadfel & Rothenburg 2001, as used by Guo & Zhao 2013):

    E(n)    = (1/4π) [1 + a^c_ij n_i n_j]                     density of contact normals
    f_n(n)  = f0 [1 + a^n_ij n_i n_j]                         mean normal force in direction n
    f_t(n)  = f0 [a^t_ik n_k - (a^t_kl n_k n_l) n_i]          mean tangential force (⊥ n)

with traceless symmetric a^c, a^n, a^t. Estimators from the contacts (each weighted by 1/(4π E)
in the force tensors, so that a dense direction does not pass for a strong one):

    φ_ij   = <n_i n_j>                                 a^c = 15/2 dev(φ)
    χ^n_ij = <f_n n_i n_j / (1 + a^c:nn)>,  f0 = tr χ^n,  a^n = 15/2 dev(χ^n) / f0
    χ^t_ij = <f_t,i n_j / (1 + a^c:nn)>,               a^t = 5 sym dev(χ^t) / f0

The last factor follows from (1/4π)∮ f_t,i n_j dΩ = f0 (a^t_ij/3 - 2 a^t_ij/15) = f0 a^t_ij / 5
(with (1/4π)∮ n_i n_j n_k n_l dΩ = (δ_ij δ_kl + δ_ik δ_jl + δ_il δ_jk)/15). The same integrals
give the stress of a packing of N_c contacts of mean branch length l̄ in a volume V, to first
order in the anisotropies (stress_force_fabric):

    σ_ij = N_c l̄ f0 / (3 V) [δ_ij + 2/5 (a^c_ij + a^n_ij) + 3/5 a^t_ij]

The exact integral of the second-order distributions has one more term, of second order in the
anisotropies (A = a^c, B = a^n, C = a^t; with the sixth moment (1/4π)∮ n_i n_j n_k n_l n_p n_q
dΩ = (the 15 pairings of δ)/105), which the first-order relation neglects (sff_second_order):

    N_c l̄ f0 / V { [2 (A:B) δ + 4 (AB + BA)]/105 + 2 CA/15 - [2 (A:C) δ + 4 (AC + CA)]/105 }

Beyond it, the relation neglects harmonics of degree 4 and more in the distributions, the
spread of branch lengths about l̄ (correlated with direction or force) and the antisymmetric
part of the directly summed σ (it predicts a symmetric tensor).

The scalar magnitude of each tensor is sqrt(2/3 a:a): for an axisymmetric
a = a·diag(-1/2, -1/2, 1) it is a, the convention of the papers above. Each contact enters
once; n and -n give the same tensors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def deviator(tensor: np.ndarray) -> np.ndarray:
    """The traceless part of a (3, 3) tensor."""
    return deviators(tensor)


def magnitude(tensor: np.ndarray) -> float:
    """sqrt(2/3 a:a) of a traceless tensor: a for a = a·diag(-1/2, -1/2, 1)."""
    return float(np.sqrt(2.0 / 3.0 * np.sum(tensor * tensor)))


@dataclass(frozen=True)
class Anisotropy:
    """One anisotropy tensor: (3, 3) traceless `tensor`, its scalar `magnitude`, eigenvalues in
    ascending order and the unit eigenvectors as columns (`directions[:, -1]` is the major one)."""

    tensor: np.ndarray
    magnitude: float
    eigenvalues: np.ndarray
    directions: np.ndarray

    @classmethod
    def of(cls, tensor: np.ndarray) -> "Anisotropy":
        sym = 0.5 * (tensor + tensor.T)
        values, vectors = np.linalg.eigh(sym)
        return cls(sym, magnitude(sym), values, vectors)

    def to_json(self) -> dict:
        return {"tensor": self.tensor.tolist(), "magnitude": self.magnitude,
                "eigenvalues": self.eigenvalues.tolist(), "major_direction": self.directions[:, -1].tolist()}


@dataclass(frozen=True)
class NetworkAnisotropy:
    """a^c, a^n, a^t of a set of contacts and the mean normal force f0 [N] of the expansion.
    An empty or force-less set gives NaN-free zeros with `n_contacts` telling why."""

    n_contacts: int
    f0: float
    contact: Anisotropy
    normal_force: Anisotropy
    tangential_force: Anisotropy

    def to_json(self) -> dict:
        return {"n_contacts": self.n_contacts, "f0": self.f0, "a_c": self.contact.to_json(),
                "a_n": self.normal_force.to_json(), "a_t": self.tangential_force.to_json()}


_ZERO = Anisotropy.of(np.zeros((3, 3)))


def deviators(tensors: np.ndarray) -> np.ndarray:
    """The traceless parts of a stack of (3, 3) tensors (..., 3, 3)."""
    return tensors - np.trace(tensors, axis1=-2, axis2=-1)[..., None, None] / 3.0 * np.eye(3)


def magnitudes(tensors: np.ndarray) -> np.ndarray:
    """sqrt(2/3 a:a) of a stack of traceless tensors (..., 3, 3)."""
    return np.sqrt(2.0 / 3.0 * np.sum(tensors * tensors, axis=(-2, -1)))


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a_ci b_cj of each contact, flattened: (M, 9)."""
    return (a[:, :, None] * b[:, None, :]).reshape(len(a), 9)


def anisotropy_tensors(normals: np.ndarray, normal_force: np.ndarray | None, tangential_force: np.ndarray | None,
                       weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """a^c, a^n, a^t (B, 3, 3) and f0 (B,) of M contacts (module docstring) for each row of
    contact weights (B, M): one row per bootstrap resample, or a row of ones. A row whose
    weights sum to nothing, or without positive force, gives zeros where it has no value."""
    weights = np.atleast_2d(np.asarray(weights, dtype=float))
    total = weights.sum(axis=1)
    zero = np.zeros((len(weights), 3, 3))
    nn = _outer(normals, normals)
    a_c = contact_anisotropy(total, weights @ nn)
    if normal_force is None or not np.all(np.isfinite(normal_force)):
        return a_c, zero, zero.copy(), np.zeros(len(weights))
    # 1 + a^c:nn is the contact density relative to isotropy; it stays positive for a^c of a
    # real distribution but a second-order fit can dip below zero for extreme fabrics
    quadratic = a_c.reshape(-1, 9) @ nn.T
    density = weights / np.maximum(1.0 + quadratic, DENSITY_FLOOR)
    fn = np.asarray(normal_force, dtype=float)
    chi_t_sum = None
    if tangential_force is not None:
        ft = np.asarray(tangential_force, dtype=float).reshape(-1, 3)
        chi_t_sum = density @ _outer(ft, normals)
    a_n, a_t, f0 = force_anisotropies(total, (density * fn) @ nn, chi_t_sum)
    return a_c, a_n, a_t, f0


# the floor of the relative contact density 1 + a^c:nn by which the force tensors divide
DENSITY_FLOOR = 1e-3


def contact_anisotropy(total: np.ndarray, nn_sum: np.ndarray) -> np.ndarray:
    """a^c (B, 3, 3) from each row's weight sum Σw (B,) and Σ w n⊗n (B, 9); zero without weight."""
    safe = np.where(total > 0.0, total, 1.0)[:, None, None]
    return np.where((total > 0.0)[:, None, None], 7.5 * deviators(nn_sum.reshape(-1, 3, 3) / safe), 0.0)


def force_anisotropies(total: np.ndarray, chi_n_sum: np.ndarray,
                       chi_t_sum: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """a^n, a^t (B, 3, 3) and f0 (B,) from each row's Σw (B,), Σ w f_n n⊗n / (1 + a^c:nn) and
    Σ w f_t⊗n / (1 + a^c:nn) (B, 9; None: no tangential force, a^t is zero)."""
    safe = np.where(total > 0.0, total, 1.0)[:, None, None]
    chi_n = chi_n_sum.reshape(-1, 3, 3) / safe
    f0 = np.trace(chi_n, axis1=1, axis2=2)
    loaded = (f0 > 0.0) & (total > 0.0)
    f0 = np.where(loaded, f0, 0.0)
    scale = np.where(loaded, f0, 1.0)[:, None, None]
    a_n = np.where(loaded[:, None, None], 7.5 * deviators(chi_n) / scale, 0.0)
    a_t = np.zeros((len(total), 3, 3))
    if chi_t_sum is not None:
        chi_t = chi_t_sum.reshape(-1, 3, 3) / safe
        a_t = np.where(loaded[:, None, None], 5.0 * deviators(0.5 * (chi_t + chi_t.transpose(0, 2, 1))) / scale, 0.0)
    return a_n, a_t, f0


def network_anisotropy(normals: np.ndarray, normal_force: np.ndarray | None = None,
                       tangential_force: np.ndarray | None = None) -> NetworkAnisotropy:
    """a^c, a^n, a^t of contacts with unit `normals` (M, 3), normal force magnitudes (M,) and
    tangential force vectors (M, 3) (perpendicular to n; None for frictionless or unknown)."""
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    m = normals.shape[0]
    if m == 0:
        return NetworkAnisotropy(0, 0.0, _ZERO, _ZERO, _ZERO)
    a_c, a_n, a_t, f0 = anisotropy_tensors(normals, normal_force, tangential_force, np.ones((1, m)))
    return NetworkAnisotropy(m, float(f0[0]), Anisotropy.of(a_c[0]), Anisotropy.of(a_n[0]), Anisotropy.of(a_t[0]))


def sff_second_order(anisotropy: NetworkAnisotropy, mean_branch_length: float, volume: float) -> np.ndarray:
    """The second-order term (3, 3) [Pa] that stress_force_fabric neglects (module docstring)."""
    a = anisotropy
    c, n, t = a.contact.tensor, a.normal_force.tensor, a.tangential_force.tensor
    eye = np.eye(3)
    term = ((2.0 * np.sum(c * n) * eye + 4.0 * (c @ n + n @ c)) / 105.0 + 2.0 * (t @ c) / 15.0
            - (2.0 * np.sum(c * t) * eye + 4.0 * (c @ t + t @ c)) / 105.0)
    return a.n_contacts * mean_branch_length * a.f0 / volume * term


def stress_force_fabric(anisotropy: NetworkAnisotropy, mean_branch_length: float, volume: float) -> np.ndarray:
    """σ (3, 3) [Pa] predicted from the anisotropies: N_c l̄ f0/(3V) [δ + 2/5(a^c + a^n) + 3/5 a^t]."""
    a = anisotropy
    scale = a.n_contacts * mean_branch_length * a.f0 / (3.0 * volume)
    return scale * (np.eye(3) + 0.4 * (a.contact.tensor + a.normal_force.tensor) + 0.6 * a.tangential_force.tensor)
