"""The delta method's standard errors (analysis.measure_noise_delta) against the bootstraps they
replace at large sizes (analysis.measure_noise), on a network of a settled bed's structure.

Tolerances. A variance from B resamples has a relative standard error sqrt(2/(B-1)), so an se
has half of it: 1.6 % at B = 2000. The dyadic se is sqrt(Var_p - Var_c) of two independent
estimates; with ρ = Var_p / Var_c its variance's relative error is sqrt(2/(B-1)) sqrt(ρ² + 1)/(ρ - 1),
the se's half of it: 9.5 % at the network's smallest ρ (1.27), 3.0 % at ρ = 2.3. The particle
bootstrap's own variance Var_p = se² + se_c² (the delta method's A) is known to 1.6 % in its
square root whatever ρ, so it is held too. Each is held to 4 of its own standard errors (ρ from
the bootstrap), 19 measures with a false alarm below 1e-4 each, plus the linearisation error:
against a B = 20 000 bootstrap (0.5 % Monte-Carlo error on se_contacts) the delta method's
se_contacts is within 2.6 % at 35 000 contacts and 2.0 % at 69 000 (this test's network), the
largest gap the strong pressure share's (the strong set changes by whole contacts at the cut),
so LINEARISATION is 3 %. Measured here at B = 2000: se_contacts within 2.6 % of the bootstrap's,
se within 14 % (wall layer's a_c, ρ = 1.27, bound 41 %), 6 % for the others.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from contactnet.analysis import measure_noise, measure_noise_delta
from contactnet.analysis.contact_sums import CONTACT_MEASURES, contact_columns
from contactnet.analysis.measure_noise import dyadic_bootstrap, network_noise, particle_bootstrap, _statistic_of
from contactnet.analysis.measure_noise_delta import contact_errors, dyadic_errors, ratio_errors

B = 2000
LINEARISATION = 0.03


def packing_network(cells: int, seed: int, keep: float = 0.377) -> dict:
    """A jittered FCC bed of touching unit spheres (4 cells³ particles), with a random 37.7 % of
    its touching pairs as contacts, vertical ones kept more often (z ≈ 4.5 and M ≈ 2.26 N as in
    the settled beds, and a fabric anisotropy: FCC's own is zero to second order). Normal forces
    grow with depth, carry a lognormal factor per particle (a particle's contacts share it: the
    correlation the dyadic error is about), an exponential spread per contact and a vertical
    anisotropy; tangential forces are friction mobilised along the vertical plus a random part.
    Regions: the whole bed, the bulk and a wall layer; four stress layers."""
    rng = np.random.default_rng(seed)
    corner = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.stack(np.meshgrid(*(np.arange(cells),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    positions = ((grid[:, None, :] + corner[None]).reshape(-1, 3) * math.sqrt(2.0)
                 + rng.normal(scale=0.02, size=(4 * len(grid), 3)))
    pairs = cKDTree(positions).query_pairs(1.1, output_type="ndarray")
    branch = positions[pairs[:, 1]] - positions[pairs[:, 0]]
    vertical = branch[:, 2] ** 2 / np.einsum("ci,ci->c", branch, branch)
    pairs = pairs[rng.uniform(size=len(pairs)) < keep * (0.8 + 0.6 * vertical)]
    i, j = pairs[:, 0], pairs[:, 1]
    branch = positions[j] - positions[i]
    normals = branch / np.linalg.norm(branch, axis=1)[:, None]
    middle = 0.5 * (positions[i] + positions[j])
    height = positions[:, 2].max()
    strength = rng.lognormal(sigma=0.4, size=len(positions))
    fn = ((1.0 + height - middle[:, 2]) * strength[i] * strength[j] * rng.exponential(1.0, len(i))
          * (1.0 + 0.5 * normals[:, 2] ** 2))
    raw = (rng.normal(scale=0.2, size=(len(i), 3)) + 0.3 * normals[:, 2:3] * [0.0, 0.0, 1.0]) * fn[:, None]
    tangential = raw - np.einsum("ci,ci->c", raw, normals)[:, None] * normals
    terms = np.einsum("ci,cj->cij", fn[:, None] * normals + tangential, branch)
    centre = 0.5 * (positions.max(axis=0) + positions.min(axis=0))
    near_wall = np.abs(middle[:, :2] - centre[:2]).max(axis=1) > 0.5 * (centre[0] - positions[:, 0].min())
    n_layers = 4
    return dict(index_i=i, index_j=j, n_particles=len(positions), normals=normals, normal_force=fn,
                tangential=tangential, terms=terms,
                contact_regions={"whole": np.ones(len(i), bool), "bulk": ~near_wall, "wall_layer": near_wall},
                layer=np.minimum((middle[:, 2] / height * n_layers).astype(np.int64), n_layers - 1),
                n_layers=n_layers, positions=positions)


def _columns(net: dict):
    return contact_columns(net["contact_regions"], net["normals"], net["normal_force"], net["tangential"],
                           net["terms"], net["layer"], net["n_layers"])


def test_influences_are_the_derivatives_of_the_statistic():
    """g_c is dT/du_c: the statistic itself, differentiated by central differences in the weight
    of one contact at a time (of every region and layer), gives the same numbers. One weight
    moved by 1e-4 moves the mean force by ~1e-8 of itself, which puts no contact across the cut,
    so the strong set stays fixed: the influence without the threshold term is compared.
    Measured agreement 4e-9 of each measure's largest influence (the difference's truncation
    error); a chain term left out (through a^c) moves them by 1e-2 or more."""
    net = _columns(packing_network(8, seed=1))
    m = len(net.fn)
    picks = np.random.default_rng(0).choice(m, 12, replace=False)
    eps = 1e-4
    u = np.ones((2 * len(picks), m))
    u[2 * np.arange(len(picks)), picks] += eps
    u[2 * np.arange(len(picks)) + 1, picks] -= eps
    values = _statistic_of(net)(u)
    numeric = (values[0::2] - values[1::2]) / (2 * eps)
    analytic = np.zeros((m, values.shape[1]))
    for region, g in enumerate(measure_noise_delta.region_influences(net, threshold=False)):
        analytic[:, 5 * region:5 * region + 5] = g
    placed, g = measure_noise_delta.layer_influences(net)
    analytic[placed, 15 + net.layer[placed]] = g
    scale = np.abs(numeric).max(axis=0)
    assert (scale > 0).all()
    np.testing.assert_array_less(np.abs(numeric - analytic[picks]) / scale, 1e-6)


def _bound(rho: np.ndarray, resamples: int) -> np.ndarray:
    """4 standard errors of a bootstrap se (the dyadic one for ρ = Var_p/Var_c, module docstring)."""
    return 4 * 0.5 * math.sqrt(2 / (resamples - 1)) * np.sqrt(rho ** 2 + 1) / (rho - 1)


def test_delta_errors_agree_with_a_2000_resample_bootstrap():
    net = packing_network(20, seed=1)
    contacts = _columns(net)
    args = (net["index_i"], net["index_j"], net["n_particles"])
    se, se_c = contact_errors(contacts, *args)
    boot, boot_c = dyadic_bootstrap(_statistic_of(contacts), *args, B, seed=3)
    rho = (boot ** 2 + boot_c ** 2) / boot_c ** 2
    assert rho.min() > 1.2          # the bound needs Var_p clearly above Var_c
    names = [f"{r}.{k}" for r in net["contact_regions"] for k in CONTACT_MEASURES] + ["K"] * net["n_layers"]
    one_variance = 4 * 0.5 * math.sqrt(2 / (B - 1)) + LINEARISATION
    for got, want, bound in ((se_c, boot_c, one_variance),
                             (np.hypot(se, se_c), np.hypot(boot, boot_c), one_variance),     # sqrt(A), sqrt(Var_p)
                             (se, boot, _bound(rho, B) + LINEARISATION)):
        within = np.abs(got / want - 1) < bound
        assert within.all(), [(n, r) for n, r, ok in zip(names, got / want, within) if not ok]


def test_a_linear_statistic_gets_the_exact_dyadic_variance():
    """T = Σ u y has the influences y, and the bootstraps' variances are known exactly: with the
    incidence H (M, N) (u = H w - 1) and Cov(w) = I - 11ᵀ/N of multinomial counts,
    Var_p = yᵀ H (I - 11ᵀ/N) Hᵀ y, Var_c = yᵀ (I - 11ᵀ/M) y. y has a mean far from zero, so an
    uncentred Σ_p G_p² would be off by (Σ_p G_p)²/N, several times the variance; a B = 2000
    bootstrap of T agrees with the centred values (1.6 % per se, 4 of them)."""
    rng = np.random.default_rng(4)
    n, m = 150, 400
    i = rng.integers(0, n, m)
    j = (i + rng.integers(1, n, m)) % n
    y = rng.normal(3.0, 1.0, m) * (1.0 + (i % 5))       # a particle's contacts alike
    incidence = np.zeros((m, n))
    np.add.at(incidence, (np.arange(m), i), 1.0)
    np.add.at(incidence, (np.arange(m), j), 1.0)
    var_p = y @ incidence @ (np.eye(n) - 1.0 / n) @ incidence.T @ y
    var_c = y @ (np.eye(m) - 1.0 / m) @ y
    se, se_c = dyadic_errors(y[:, None], i, j, n, m)
    assert se[0] ** 2 == pytest.approx(var_p - var_c, rel=1e-10)
    assert se_c[0] ** 2 == pytest.approx(var_c, rel=1e-10)
    uncentred = (incidence.T @ y) @ (incidence.T @ y)
    assert uncentred > 3 * var_p
    boot, boot_c = dyadic_bootstrap(lambda u: (u @ y)[:, None], i, j, n, B, seed=5)
    tolerance = 4 * 0.5 * math.sqrt(2 / (B - 1))
    assert math.sqrt(boot[0] ** 2 + boot_c[0] ** 2) == pytest.approx(math.sqrt(var_p), rel=tolerance)
    assert boot_c[0] == pytest.approx(math.sqrt(var_c), rel=tolerance)


def test_ratio_errors_are_the_particle_bootstraps():
    """A mean's delta variance is exactly the bootstrap's, var(v)/n; a ratio of two sums (a
    Voronoi packing fraction) agrees with a B = 2000 bootstrap within 4 of its 1.6 %."""
    rng = np.random.default_rng(6)
    n = 5000
    values = rng.uniform(0.5, 0.8, n)
    ones = np.ones(n)
    assert ratio_errors([values], [ones])[0] == pytest.approx(math.sqrt(values.var() / n), rel=1e-12)
    cell = rng.uniform(1.0, 3.0, n)
    solid = cell * rng.uniform(0.55, 0.7, n) * (1.0 + 0.2 * (cell > 2.0))
    inside = (rng.uniform(size=n) < 0.6).astype(float)
    se = ratio_errors([inside * solid, inside * values], [inside * cell, inside])

    def statistic(w):
        return np.column_stack([(w @ (inside * solid)) / (w @ (inside * cell)), (w @ (inside * values)) / (w @ inside)])
    boot = particle_bootstrap(statistic, n, B, seed=7)
    np.testing.assert_allclose(se, boot, rtol=4 * 0.5 * math.sqrt(2 / (B - 1)))
    assert np.isnan(ratio_errors([values], [np.zeros(n)])[0])


def test_threads_and_parts_give_the_same_errors(monkeypatch):
    """The passes are taken in parts on threads and added in part order, the regions and layers
    on threads of their own: the errors are the same doubles on one thread or two."""
    net = packing_network(8, seed=2)
    monkeypatch.setattr(measure_noise_delta, "PART", 700)
    args = (_columns(net), net["index_i"], net["index_j"], net["n_particles"])
    one, two = contact_errors(*args, threads=1), contact_errors(*args, threads=2)
    for got, want in zip(two, one):
        np.testing.assert_array_equal(got, want)
    assert np.isfinite(one[0]).all()


def test_a_region_or_layer_without_contacts_has_no_error_by_either_method():
    net = packing_network(6, seed=3)
    net["contact_regions"]["none"] = np.zeros(len(net["index_i"]), bool)
    net["layer"] = np.minimum(net["layer"], 2)                 # layer 3 of 4 left empty
    contacts = _columns(net)
    args = (net["index_i"], net["index_j"], net["n_particles"])
    se, se_c = contact_errors(contacts, *args)
    boot, boot_c = dyadic_bootstrap(_statistic_of(contacts), *args, 20, seed=1)
    nan = np.zeros(len(se), bool)
    nan[15:20] = nan[-1] = True
    for errors in (se, se_c, boot, boot_c):
        np.testing.assert_array_equal(np.isnan(errors), nan)


def _noise(net: dict, resamples: int = 40):
    n = net["n_particles"]
    rng = np.random.default_rng(2)
    cell = rng.uniform(1.0, 1.2, n)
    return network_noise(
        index_i=net["index_i"], index_j=net["index_j"], n_particles=n, normals=net["normals"],
        normal_force=net["normal_force"], tangential=net["tangential"], terms=net["terms"],
        contact_regions=net["contact_regions"], layer=net["layer"], n_layers=net["n_layers"],
        q6=np.where(rng.uniform(size=n) < 0.95, rng.uniform(0.3, 0.6, n), np.nan),
        kind=rng.choice(np.array(["fcc", "hcp", "other"]), n), particle_regions={"whole": np.ones(n, bool)},
        solid=0.6 * cell * rng.uniform(0.9, 1.1, n), cell_volume=cell, local_fraction=rng.uniform(0.5, 0.7, n),
        resamples=resamples, seed=1)


def test_the_size_bound_picks_the_method_and_the_json_says_which(monkeypatch):
    net = packing_network(8, seed=1)
    m = len(net["index_i"])
    assert m < measure_noise.DELTA_FROM_CONTACTS
    below = _noise(net)
    assert not below.delta and "bootstrap" in below.to_json()["method"]
    assert "delta" not in below.to_json()["method"]
    monkeypatch.setattr(measure_noise, "DELTA_FROM_CONTACTS", m)
    above = _noise(net)
    assert above.delta and above.to_json()["method"].startswith("delta method")
    se, se_c = contact_errors(_columns(net), net["index_i"], net["index_j"], net["n_particles"])
    assert above.regions["bulk"]["a_n"].se == se[6] and above.regions["bulk"]["a_n"].se_contacts == se_c[6]
    assert above.janssen_layers[2].se == se[17]
    for name in ("mean_q6", "fcc_fraction", "hcp_fraction"):     # the same measure, its error by either method
        assert above.bond_order[name].value == below.bond_order[name].value
        assert above.bond_order[name].se == pytest.approx(below.bond_order[name].se, rel=0.6)
    assert above.voronoi["whole"]["packing_fraction"].se > 0
    again = _noise(net, resamples=80)          # nothing is resampled: the same errors, every measure
    assert again.to_json()["regions"] == above.to_json()["regions"]
    assert again.to_json()["bond_order"] == above.to_json()["bond_order"]
    assert again.to_json()["voronoi"] == above.to_json()["voronoi"]
    monkeypatch.setattr(measure_noise, "DELTA_FROM_CONTACTS", m + 1)
    assert not _noise(net).delta
