"""Contact-network measures on configurations with a known answer: lattices (bond order),
sampled anisotropic distributions (anisotropy tensors, stress–force–fabric), a uniaxially
loaded lattice and a column under gravity (Love–Weber stress), and forces with a known
exponential tail (strong and weak networks).

Statistical bounds: a Gaussian estimate stays within 4 standard errors with probability
1 - 6.3e-5; a test asserting k such components fails by chance with probability below
k·6.3e-5, under 1e-3 for k ≤ 15. The seeds are fixed for repeatability, not for luck.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from contactnet.analysis.anisotropy import network_anisotropy, sff_second_order, stress_force_fabric
from contactnet.analysis.networks import exponential_tail, force_networks
from contactnet.analysis.order import bond_order, neighbours_within, normal_power_spectrum, wigner_3j
from contactnet.analysis.stress import janssen_ratio, layer_profile, love_weber

AXIAL = np.diag([-0.5, -0.5, 1.0])      # an axisymmetric traceless tensor of magnitude 1


# --------------------------------------------------------------------------- lattices

def fcc(cells: int, a: float = 1.0) -> np.ndarray:
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)])
    return ((grid[:, None, :] + basis[None, :, :]).reshape(-1, 3)) * a


def hcp(cells: int, d: float = 1.0) -> np.ndarray:
    """ABAB stacking of triangular layers with nearest-neighbour distance d."""
    points = []
    layer_height = d * math.sqrt(2.0 / 3.0)
    for k in range(cells):
        shift = np.array([0.5, math.sqrt(3) / 6.0]) * d if k % 2 else np.zeros(2)
        for i in range(cells):
            for j in range(cells):
                xy = np.array([i + 0.5 * j, j * math.sqrt(3) / 2.0]) * d + shift
                points.append([xy[0], xy[1], k * layer_height])
    return np.array(points)


def simple_cubic(cells: int, d: float = 1.0) -> np.ndarray:
    return np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)], float) * d


def central(positions: np.ndarray) -> int:
    return int(np.argmin(np.linalg.norm(positions - positions.mean(axis=0), axis=1)))


# literature values (Steinhardt et al. 1983; Mickel et al., J. Chem. Phys. 138, 044501, 2013),
# given there to 5 digits: the tolerance is half a unit of the last digit plus rounding
@pytest.mark.parametrize("lattice, nn, expected", [
    ("fcc", 12, (0.19094, 0.57452, -0.01316)),
    ("hcp", 12, (0.09722, 0.48476, -0.01244)),
    ("sc", 6, (0.76376, 0.35355, 0.01316)),
])
def test_steinhardt_parameters_of_perfect_lattices(lattice, nn, expected):
    if lattice == "fcc":
        positions, d = fcc(5), 1.0 / math.sqrt(2.0)
    elif lattice == "hcp":
        positions, d = hcp(7), 1.0
    else:
        positions, d = simple_cubic(5), 1.0
    i, j, bond = neighbours_within(positions, 1.1 * d)
    order = bond_order(len(positions), i, j, bond, "within 1.1 d")
    c = central(positions)
    assert order.neighbours[c] == nn
    q4, q6, w6 = expected
    assert order.q4[c] == pytest.approx(q4, abs=1e-5)
    assert order.q6[c] == pytest.approx(q6, abs=1e-5)
    assert order.w6[c] == pytest.approx(w6, abs=1e-5)


def test_lattices_are_classified_as_what_they_are():
    for positions, d, kind in ((fcc(5), 1 / math.sqrt(2), "fcc"), (hcp(7), 1.0, "hcp")):
        i, j, bond = neighbours_within(positions, 1.1 * d)
        order = bond_order(len(positions), i, j, bond)
        assert order.kind[central(positions)] == kind


def test_wigner_3j_known_values_and_orthogonality():
    # (1 1 0; 0 0 0) = -1/sqrt(3); (2 2 2; 0 0 0) = -sqrt(2/35) (tables of Edmonds 1957)
    assert wigner_3j(1, 1, 0, 0, 0, 0) == pytest.approx(-1 / math.sqrt(3), rel=1e-12)
    assert wigner_3j(2, 2, 2, 0, 0, 0) == pytest.approx(-math.sqrt(2 / 35), rel=1e-12)
    # sum over m1, m2 of (j1 j2 j3; m1 m2 m3)^2 = 1/(2 j3 + 1) for each m3
    l = 6
    total = sum(wigner_3j(l, l, l, m1, -m1, 0) ** 2 for m1 in range(-l, l + 1))
    assert total == pytest.approx(1 / (2 * l + 1), rel=1e-12)


def test_a_particle_without_neighbours_has_nan_order_and_counts_as_none():
    order = bond_order(3, np.array([0]), np.array([1]), np.array([[1.0, 0, 0]]))
    assert np.isnan(order.q6[2]) and order.kind[2] == "none"
    assert sum(order.fractions.values()) == pytest.approx(1.0)


# --------------------------------------------------------------------------- anisotropy

def isotropic_normals(rng, m: int) -> np.ndarray:
    v = rng.normal(size=(m, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def sample_from(rng, a_c: np.ndarray, m: int) -> np.ndarray:
    """Normals with density (1/4π)(1 + a_c:nn), by rejection from the isotropic distribution."""
    bound = 1.0 + np.max(np.linalg.eigvalsh(a_c))
    out = []
    while sum(len(o) for o in out) < m:
        n = isotropic_normals(rng, 4 * m)
        keep = rng.uniform(0, bound, len(n)) < 1.0 + np.einsum("ci,ij,cj->c", n, a_c, n)
        out.append(n[keep])
    return np.concatenate(out)[:m]


def test_isotropic_normals_and_equal_forces_have_no_anisotropy():
    rng = np.random.default_rng(1)
    m = 20000
    n = isotropic_normals(rng, m)
    result = network_anisotropy(n, np.full(m, 2.0), np.zeros((m, 3)))
    # a_c_zz = 7.5 (<n_z^2> - 1/3); var(n_z^2) = 1/5 - 1/9 = 4/45 for isotropic normals, so its
    # standard error is 7.5 sqrt(4/45/m); off-diagonal n_x n_y has variance 1/15: smaller
    se = 7.5 * math.sqrt(4 / 45 / m)
    assert np.all(np.abs(result.contact.tensor) < 4 * se)
    # equal forces: the force tensor is the weighted fabric over its trace; it is isotropic up to
    # the estimation error of a_c in the weights, of the same order
    assert np.all(np.abs(result.normal_force.tensor) < 4 * se)
    assert result.f0 == pytest.approx(2.0, rel=8 * se)
    assert result.tangential_force.magnitude == 0.0


def test_known_anisotropies_are_recovered_and_stress_force_fabric_holds():
    rng = np.random.default_rng(7)
    m = 40000
    a_c, a_n, a_t, f0 = 0.4 * AXIAL, 0.3 * AXIAL, 0.2 * AXIAL, 3.0
    n = sample_from(rng, a_c, m)
    fn = f0 * (1.0 + np.einsum("ci,ij,cj->c", n, a_n, n))
    ft = f0 * (n @ a_t.T - np.einsum("ci,ij,cj->c", n, a_t, n)[:, None] * n)
    result = network_anisotropy(n, fn, ft)
    # standard error of a_c entries: 7.5 sqrt(var(n_i n_j)/m) with var <= 1/5 (|n_i n_j| <= 1, <n_z^4> <= 1/5
    # grows with the anisotropy: 1/4 is a safe bound for a_c = 0.4)
    se_c = 7.5 * math.sqrt(0.25 / m)
    assert np.all(np.abs(result.contact.tensor - a_c) < 4 * se_c)
    assert result.contact.magnitude == pytest.approx(0.4, abs=4 * se_c)
    # the force estimators are exact for these quadratic force laws up to the weights' error,
    # which enters to first order through a_c: the same bound scaled by |a_n| + 1
    assert np.all(np.abs(result.normal_force.tensor - a_n) < 4 * 1.3 * se_c)
    assert np.all(np.abs(result.tangential_force.tensor - a_t) < 4 * 1.3 * se_c)
    assert np.allclose(result.contact.directions[:, -1] ** 2, [0, 0, 1], atol=1e-3)
    # stress: branch vectors d n of equal spheres, forces f_n n + f_t on j
    d, volume = 0.002, 1.0
    sigma = love_weber(fn[:, None] * n + ft, d * n, volume)
    predicted = stress_force_fabric(result, d, volume)
    # The SFF relation is first order in the anisotropies. For these exactly quadratic E(n),
    # f_n(n), f_t(n) the exact integral has one more, second-order term, derived with the sixth
    # moment (1/4π)∮ n_i n_j n_k n_l n_p n_q dΩ = (15 pairings of δ)/105:
    #   normal:     [2 (A:B) δ + 4 (AB + BA)] / 105
    #   tangential: 2 CA/15 - [2 (A:C) δ + 4 (AC + CA)] / 105        (A = a^c, B = a^n, C = a^t)
    # times N_c d f0 / V. The prediction plus that term must meet the direct sum up to the
    # estimators' sampling error, which mostly cancels against the same sample's direct sum
    # (0.14-0.27 % of the mean stress over seeds 0-5): 1 % leaves four times the largest.
    identity = np.eye(3)
    second = ((2 * np.sum(a_c * a_n) * identity + 4 * (a_c @ a_n + a_n @ a_c)) / 105
              + 2 * (a_t @ a_c) / 15 - (2 * np.sum(a_c * a_t) * identity + 4 * (a_c @ a_t + a_t @ a_c)) / 105)
    scale = np.trace(sigma) / 3
    assert np.max(np.abs(predicted + m * d * f0 / volume * second - sigma)) < 0.01 * scale
    # the library's second-order term (computed from the estimated tensors) meets the same bound
    assert np.max(np.abs(predicted + sff_second_order(result, d, volume) - sigma)) < 0.01 * scale
    # without it the first-order prediction is off by the size of the second-order term (4.5 % on zz)
    assert np.max(np.abs(predicted - sigma)) > 0.03 * scale
    # and the sign and size of the deviator match: both are compression along z
    assert sigma[2, 2] > sigma[0, 0] and predicted[2, 2] > predicted[0, 0]


def test_empty_and_forceless_sets_give_zeros_not_nan():
    empty = network_anisotropy(np.zeros((0, 3)))
    assert empty.n_contacts == 0 and empty.contact.magnitude == 0.0
    forceless = network_anisotropy(np.array([[0, 0, 1.0], [1.0, 0, 0]]), np.full(2, np.nan))
    assert forceless.f0 == 0.0 and np.all(np.isfinite(forceless.contact.tensor))


# --------------------------------------------------------------------------- stress

def test_love_weber_index_order_is_force_then_branch():
    """σ_ij = (1/V) Σ f_i l_j: a sideways force on a vertical branch fills σ_xz, not σ_zx."""
    sigma = love_weber(np.array([[2.0, 0, 0]]), np.array([[0, 0, 0.5]]), 4.0)
    expected = np.zeros((3, 3))
    expected[0, 2] = 2.0 * 0.5 / 4.0
    assert np.array_equal(sigma, expected)


def test_love_weber_of_a_uniaxially_loaded_simple_cubic_lattice_is_force_over_area():
    """Vertical contacts of a simple cubic lattice of spacing d carry F: σ_zz = F/d², all else 0."""
    d, force, cells = 0.002, 0.7, 6
    points = simple_cubic(cells + 2, d) - d            # a margin of one cell around the region
    i, j, bond = neighbours_within(points, 1.01 * d)
    vertical = np.abs(bond[:, 2]) > 0.5 * d
    bond = np.where(bond[:, 2:3] < 0, -bond, bond)      # orient i -> j upwards
    f = np.where(vertical[:, None], force * bond / d, 0.0)
    mid = 0.5 * (points[i] + points[j])
    region = np.all((mid >= -0.5 * d) & (mid < (cells - 0.5) * d), axis=1)
    sigma = love_weber(f[region], bond[region], (cells * d) ** 3)
    expected = np.zeros((3, 3))
    expected[2, 2] = force / d ** 2
    assert np.allclose(sigma, expected, rtol=1e-12, atol=1e-9 * force / d ** 2)
    assert janssen_ratio(sigma) == 0.0


def test_a_column_under_gravity_carries_the_weight_above_each_layer():
    """n spheres stacked in a square tube of side d: the contact above sphere k carries the
    weight of the n - k spheres above it, so the layer around it has σ_zz = (n-k) m g / d²."""
    n, d, mass, g = 8, 0.002, 4.4e-6, 9.81
    z = (np.arange(n) + 0.5) * d
    centres = np.stack([np.zeros(n), np.zeros(n), z], axis=1)
    branch = centres[1:] - centres[:-1]
    carried = (n - 1 - np.arange(n - 1)) * mass * g      # spheres above contact k (k = 0 is lowest)
    force_on_upper = carried[:, None] * np.array([0, 0, 1.0])
    mid = 0.5 * (centres[1:] + centres[:-1])
    layers = layer_profile(force_on_upper, branch, mid, d * d, np.arange(n + 1) * d)
    for k, layer in enumerate(layers[1:]):               # layer k+1 holds the contact at z = (k+1) d
        assert layer.n_contacts == 1
        assert layer.stress[2, 2] == pytest.approx(carried[k] / d ** 2, rel=1e-12)
    assert layers[0].n_contacts == 0 and layers[0].stress[2, 2] == 0.0
    whole = love_weber(force_on_upper, branch, d * d * n * d)
    assert whole[2, 2] == pytest.approx(sum(l.stress[2, 2] for l in layers) / n, rel=1e-12)


# --------------------------------------------------------------------------- strong and weak

def test_strong_network_shares_on_a_literal_example():
    # four vertical contacts with forces 1, 1, 1, 5: mean 2, the strong network is the last one
    n = np.tile([0, 0, 1.0], (4, 1))
    f = np.array([1.0, 1.0, 1.0, 5.0])
    terms = np.einsum("c,ci,cj->cij", f, n, n * 0.002)
    nets = force_networks(n, f, terms)
    assert nets.mean_force == 2.0 and nets.strong.tolist() == [False, False, False, True]
    assert nets.strong_fraction == 0.25
    assert nets.strong_pressure_share == pytest.approx(5 / 8, rel=1e-12)
    assert nets.strong_deviator_share == pytest.approx(5 / 8, rel=1e-12)


def test_exponential_tail_rate_is_recovered():
    rng = np.random.default_rng(3)
    beta = 1.6
    x = np.concatenate([rng.uniform(0, 1, 20000), 1.0 + rng.exponential(1 / beta, 20000)])
    rate, error, count = exponential_tail(x)
    assert count == 20000
    assert error == pytest.approx(beta / math.sqrt(count), rel=0.05)
    assert abs(rate - beta) < 4 * beta / math.sqrt(count)


# --------------------------------------------------------------------------- power spectrum

def test_power_spectrum_of_lattice_bonds_equals_their_bond_order():
    positions = fcc(5)
    i, j, bond = neighbours_within(positions, 1.1 / math.sqrt(2))
    c = central(positions)
    mine = (i == c) | (j == c)
    spectrum = normal_power_spectrum(bond[mine] / np.linalg.norm(bond[mine], axis=1)[:, None])
    assert spectrum.power[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(spectrum.power[1::2] < 1e-12)               # central symmetry
    assert spectrum.power[4] == pytest.approx(0.19094, abs=1e-5)
    assert spectrum.power[6] == pytest.approx(0.57452, abs=1e-5)


def test_power_spectrum_of_isotropic_normals_stays_at_the_noise_level():
    rng = np.random.default_rng(5)
    m = 5000
    spectrum = normal_power_spectrum(isotropic_normals(rng, m))
    # m S_l^2 is chi-square with 2l+1 degrees of freedom over 2l+1 (each of the 2l+1 real
    # components of the mean of Y_lm has variance 1/(4π m)); bound each of the six even degrees
    # at its 1 - 1e-3/6 quantile
    for l in range(2, 13, 2):
        k = 2 * l + 1
        bound = math.sqrt(scipy_stats.chi2.ppf(1 - 1e-3 / 6, k) / k)
        assert spectrum.power[l] < bound * spectrum.noise, l


@pytest.mark.parametrize("n", [2, 500, 3000])
def test_neighbours_without_scipy_are_the_k_d_trees_pairs_in_the_same_order(n, monkeypatch):
    """The small sets' numpy cell search, the compiled cell search of larger sets and scipy's k-d
    tree give the same pairs, sorted by (i, j), and the same bond vectors, bit for bit; and they
    are the definition |xj - xi| <= cutoff (random points: no distance within an ulp of the
    cutoff, where the tests could differ)."""
    from scipy.spatial import cKDTree

    from contactnet.analysis import touching
    rng = np.random.default_rng(n)
    positions = rng.uniform(0.0, (n / 0.3) ** (1 / 3), (n, 3))      # ~4 neighbours within 1 each
    monkeypatch.setattr(touching, "SMALL_SPHERES", 2**62)
    small = neighbours_within(positions, 1.0)
    monkeypatch.setattr(touching, "SMALL_SPHERES", -1)
    compiled = neighbours_within(positions, 1.0)
    for got, want in zip(small, compiled):
        assert got.dtype == want.dtype and np.array_equal(got, want)
    pairs = cKDTree(positions).query_pairs(1.0, output_type="ndarray").astype(np.int64).reshape(-1, 2)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    assert np.array_equal(small[0], pairs[:, 0]) and np.array_equal(small[1], pairs[:, 1])
    assert np.array_equal(small[2], positions[pairs[:, 1]] - positions[pairs[:, 0]])
    if n <= 500:
        d = np.linalg.norm(positions[None] - positions[:, None], axis=2)
        i, j = np.nonzero(np.triu(d <= 1.0, k=1))
        assert np.array_equal(small[0], i) and np.array_equal(small[1], j)
        assert np.array_equal(small[2], positions[j] - positions[i])      # from i to j


def test_the_bond_order_in_chunks_adds_up_to_the_bond_order_in_one(monkeypatch):
    """Large sets take their bond vectors in chunks (HARMONICS_CHUNK), each summed over the
    particles it holds: a jittered lattice of 9261 particles (~110 000 bond vectors) in chunks
    of 5000 gives the one-chunk q_l and w_l up to the regrouping of a particle's ~12 terms (a
    few ulps; 1e-12 relative leaves room for w_l's cubes)."""
    from contactnet.analysis import order as order_module
    rng = np.random.default_rng(4)
    g = np.arange(21, dtype=float)
    positions = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    positions += rng.normal(scale=0.05, size=positions.shape)
    i, j, bond = neighbours_within(positions, 1.45)
    whole = bond_order(len(positions), i, j, bond)
    monkeypatch.setattr(order_module, "HARMONICS_CHUNK", 5000)
    chunked = bond_order(len(positions), i, j, bond)
    assert 2 * len(i) > 10 * 5000                                   # many chunks, each particle in several
    assert np.isfinite(whole.q6).all() and whole.q6.std() > 0
    for name in ("q4", "q6", "w4", "w6"):
        np.testing.assert_allclose(getattr(chunked, name), getattr(whole, name), rtol=1e-12, atol=1e-14)
