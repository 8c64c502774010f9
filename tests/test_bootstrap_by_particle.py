"""The map's bootstrap resamples whole particles (issue 13, item 7): contacts of one particle
are correlated, and resampling contacts underestimates the noise.

Known answer: H hub particles, each with k contacts to k leaf particles of its own; a hub's k
normals all point one way, A for half the hubs and B for the other half (B is not A's mirror).
The cell of A holds exactly the hubs' views k·X (X: A-hubs drawn). With Poisson(1) draws of
the H + kH particles the delta method gives, for P_A = kX / (k(X + Y) + Z) (Y: B-hubs, Z: leaves),

    Var_particles(P_A) = 0.078125/H + 0.015625/(kH)

while resampling the M = kH contacts gives Var_contacts(P_A) = 1/(16 M) = 0.0625/(kH): for
k = 6 the particle bootstrap sees 7.75 times the variance. A variance estimated from B
resamples has a relative standard error sqrt(2/(B-1)) (3.2 % for B = 2000); four of those plus
the delta method's O(1/H) error (0.3 %) make the 15 % bound (false alarm below 1e-4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.projection import binning, cells
from contactnet.analysis.stats import ContactOwners, bootstrap_noise

H, K, B = 400, 6, 2000


def _unit(theta_deg: float, phi_deg: float) -> np.ndarray:
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def _hubs():
    a, b = _unit(61.0, 31.0), _unit(101.0, 101.0)
    hub_of_contact = np.repeat(np.arange(H), K)
    normals = np.where((hub_of_contact < H // 2)[:, None], a, b)
    leaves = H + np.arange(H * K)
    return normals, ContactOwners(hub_of_contact, leaves, H + H * K), a


def test_particle_bootstrap_variance_of_correlated_contacts():
    normals, owners, a = _hubs()
    grid = binning(2.0)
    c = cells(normals, grid)
    row, col = c.row[0], c.col[0]          # the cell of A (contact 0 belongs to an A hub)
    by_particle = bootstrap_noise(c, resamples=B, seed=11, owners=owners)
    by_contact = bootstrap_noise(c, resamples=B, seed=11)
    var_p = by_particle.probability_std_map[row, col] ** 2
    var_c = by_contact.probability_std_map[row, col] ** 2
    assert var_p == pytest.approx(0.078125 / H + 0.015625 / (K * H), rel=0.15)
    assert var_c == pytest.approx(0.0625 / (K * H), rel=0.15)
    assert by_particle.method.startswith("bootstrap over particles")


def test_independent_contacts_give_the_same_noise_either_way():
    """Each contact between its own two particles: a particle bootstrap is then a contact
    bootstrap (up to the Poisson weights of two owners per contact), same variance within 15 %."""
    rng = np.random.default_rng(2)
    m = 3000
    v = rng.normal(size=(m, 3))
    normals = v / np.linalg.norm(v, axis=1)[:, None]
    owners = ContactOwners(np.arange(m), m + np.arange(m), 2 * m)
    c = cells(normals, binning(10.0))
    p = bootstrap_noise(c, resamples=B, seed=5, owners=owners).probability_std_map
    q = bootstrap_noise(c, resamples=B, seed=5).probability_std_map
    # compare the mean variance over cells (many cells: its estimate is far tighter than 15 %)
    assert np.mean(p ** 2) == pytest.approx(np.mean(q ** 2), rel=0.15)
