"""Claim measures on synthetic contact networks whose answer is known.

A close-packed crystal on a flat floor has contacts in its hexagonal layers (θ = 90°, six
directions 60° apart) and between layers at θ = arccos(sqrt(2/3)) = 35.26° and 144.74°.
Isotropic random normals have no equator excess, no bands, no azimuthal period and no lines.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from contactnet.paper import claims
from contactnet.analysis.projection import project

N_CONTACTS = 7500      # the paper's ~7-8k contacts (PHYSICS.md), so noise levels are realistic
INTERLAYER_THETA_DEG = math.degrees(math.acos(math.sqrt(2.0 / 3.0)))   # 35.26°


def _unit(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    return np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


def close_packed_normals(stacking: str, n_contacts: int, rotation_deg: float, jitter_deg: float,
                         seed: int) -> np.ndarray:
    """Contact normals of an FCC (ABC) or HCP (AB) crystal with close-packed layers on the floor.

    Built from the lattice vectors: per sphere 3 in-layer bonds (φ = 0°, 60°, 120°; the other
    three are their -n) and 3 bonds to the layer above, at θ = 35.26° and φ = 30°, 150°, 270°
    (A→B, and B→C in FCC) or φ = 90°, 210°, 330° (B→A in HCP). Directions are jittered by a
    small Gaussian angle, as a real packing is never perfect.
    """
    rng = np.random.default_rng(seed)
    theta_up = math.radians(INTERLAYER_THETA_DEG)
    dirs = [(math.pi / 2, math.radians(a)) for a in (0, 60, 120)]
    dirs += [(theta_up, math.radians(a)) for a in (30, 150, 270)]
    if stacking == "hcp":
        dirs += [(theta_up, math.radians(a)) for a in (90, 210, 330)]
    choice = rng.integers(0, len(dirs), n_contacts)
    theta = np.array([dirs[i][0] for i in choice])
    phi = np.array([dirs[i][1] for i in choice]) + math.radians(rotation_deg)
    n = _unit(theta, phi)
    n += rng.normal(scale=math.radians(jitter_deg), size=n.shape)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def isotropic_normals(n_contacts: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n_contacts, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def wall_line_normals(n_contacts: int, fraction: float, seed: int) -> np.ndarray:
    """Isotropic normals with a fraction replaced by vertical lines at φ = kπ/2 (any θ)."""
    rng = np.random.default_rng(seed)
    n = isotropic_normals(n_contacts, seed)
    k = int(fraction * n_contacts)
    theta = np.arccos(rng.uniform(-1, 1, k))
    phi = rng.integers(0, 4, k) * math.pi / 2 + rng.normal(scale=math.radians(0.5), size=k)
    n[:k] = _unit(theta, phi)
    return n


@pytest.fixture(scope="module")
def fcc():
    cmap = project(close_packed_normals("fcc", N_CONTACTS, rotation_deg=17.0, jitter_deg=1.0, seed=1))
    return cmap, claims.measure_map(cmap, seed=2)


@pytest.fixture(scope="module")
def isotropic():
    cmap = project(isotropic_normals(N_CONTACTS, seed=3))
    return cmap, claims.measure_map(cmap, seed=4)


def test_fcc_bands_are_found_at_the_interlayer_angle(fcc):
    _, m = fcc
    # The 2° cell holding 35.26° has its centre at 35°, and 144.74° at 145°: exact to the cell.
    assert m.values["upper_band_peak_deg"] == pytest.approx(35.0)
    assert m.values["lower_band_peak_deg"] == pytest.approx(145.0)
    # Half the non-layer bonds are inter-layer: the band contrast is many times its noise.
    assert m.values["upper_band_contrast"] > 10 * m.sigmas["upper_band_contrast"]
    assert m.values["lower_band_contrast"] > 10 * m.sigmas["lower_band_contrast"]


def test_fcc_equator_excess_matches_the_lattice_share(fcc):
    cmap, m = fcc
    # Half of the bonds are in-layer (θ = 90° ± 1° jitter, nearly all inside 88°-92°), so the
    # ring holds ~1/2 of the normals in a solid angle 4π·sin(2°): excess ≈ 0.5/sin(2°) - 1.
    ring_share = cmap.counts[44:46].sum() / cmap.total
    expected = ring_share / math.sin(math.radians(2.0)) - 1.0
    assert m.values["equator_excess"] == pytest.approx(expected, rel=1e-9)
    assert 0.45 < ring_share < 0.5    # ~0.5 minus the 2σ jitter tail outside ±2° (≈5 %)


@pytest.mark.parametrize("stacking", ["fcc", "hcp"])
def test_close_packed_layer_has_period_pi_over_3(stacking):
    cmap = project(close_packed_normals(stacking, N_CONTACTS, rotation_deg=-41.0, jitter_deg=1.0, seed=5))
    spectrum = claims.ring_spectrum(cmap)
    # Six in-layer directions 60° apart: the ring's dominant harmonic is m = 6, period π/3.
    assert spectrum.dominant == 6
    assert spectrum.p_value < 1e-6
    # The lattice rotation changes the phase, not the amplitude: |F_6|/F_0 ≈ exp(-(6σ)²/2) for
    # σ = 1° Gaussian jitter (≈ 0.995) times the 2°-cell sinc (≈ 0.998); allow the 1/sqrt(n) noise.
    assert spectrum.amplitude[6] == pytest.approx(0.99, abs=0.03)


def test_ring_spectrum_has_only_even_harmonics(fcc):
    cmap, _ = fcc
    spectrum = claims.ring_spectrum(cmap)
    # n and -n are both in the ring, φ apart by π: odd harmonics cancel exactly (float noise).
    assert np.max(spectrum.amplitude[1::2]) < 1e-12


def test_isotropic_network_has_no_claimed_effect(isotropic):
    cmap, m = isotropic
    for key in ("equator_excess", "upper_band_contrast", "lower_band_contrast",
                "wall_line_excess", "order_divergence"):
        # Decision rule of claims.py: |effect| <= 2σ is not decided. 5 measures at ~95 % each:
        # the fixed seed makes the test deterministic.
        assert abs(m.values[key]) <= claims.DECISION_SIGMAS * m.sigmas[key], key
    assert m.ring_p_value > claims.PERIODOGRAM_ALPHA


def test_isotropic_ring_power_has_unit_mean(isotropic):
    cmap, _ = isotropic
    spectrum = claims.ring_spectrum(cmap)
    even = spectrum.power[2::2]
    # Schuster: n|F_m|²/F_0² ~ Exp(1) under isotropy; the mean of 45 has sd 1/sqrt(45) ≈ 0.15.
    assert np.mean(even) == pytest.approx(1.0, abs=4 * 1 / math.sqrt(even.size))


def test_bootstrap_sigma_of_equator_excess_is_binomial(isotropic):
    cmap, m = isotropic
    # A contact is in the 88-92° ring (with its mirror) with p = sin(2°); the excess is
    # k/(M p) - 1 with k ~ Binomial(M, p): σ = sqrt((1-p)/(M p)). 100 resamples estimate a σ
    # to ~7 % (1/sqrt(2·99)); 25 % is 3.5 of those.
    p = math.sin(math.radians(2.0))
    expected = math.sqrt((1 - p) / (N_CONTACTS * p))
    assert m.sigmas["equator_excess"] == pytest.approx(expected, rel=0.25)


def test_wall_lines_are_found_where_injected():
    cmap = project(wall_line_normals(N_CONTACTS, fraction=0.1, seed=7))
    m = claims.measure_map(cmap, seed=8)
    # 10 % of the normals on the lines, 8 of 180 columns: excess ≈ 0.1·(180/8)·(1 - 8/180)/(…)
    # ≈ 2.2 (before the equator/cap cut, which removes the same share of line and background).
    expected = 0.1 / (8 / 180) + 0.9 - 1.0
    assert m.values["wall_line_excess"] == pytest.approx(expected, rel=0.15)   # Poisson ~5 %
    assert m.values["wall_line_excess"] > 2 * m.sigmas["wall_line_excess"]


def test_order_divergence_ranks_crystal_above_random(fcc, isotropic):
    # The crystal's normals sit in a few cells: its chi-square divergence is large; isotropic ~0.
    assert fcc[1].values["order_divergence"] > 10.0
    assert abs(isotropic[1].values["order_divergence"]) < 0.3


def test_force_density_correlation_of_a_force_following_density():
    normals = close_packed_normals("fcc", N_CONTACTS, rotation_deg=0.0, jitter_deg=3.0, seed=9)
    cmap = project(normals)
    # Force proportional to the local cell count: the correlation must be strongly positive.
    from contactnet.analysis.projection import cells
    c = cells(normals, cmap.binning)
    force = cmap.counts[c.row, c.col].astype(float)
    forced = project(normals, normal_force=force)
    assert claims.force_density_correlation(forced) > 0.8
    random = project(normals, normal_force=np.random.default_rng(10).uniform(size=len(normals)))
    # Independent forces: |r| within 3 Fisher σ of zero.
    assert abs(claims.force_density_correlation(random)) < 3 * claims.correlation_sigma(random)


# What each paper case is, by content (the verdicts are routed by it, not by the names).
KINDS = {f"{shape}_{method}": claims.CaseKind(shape, method)
         for shape in ("cuboid", "cylinder") for method in ("centric", "in_volume", "dispersed")}


def test_claims_table_verdicts_on_synthetic_cases(fcc, isotropic):
    lines = claims.measure_map(project(wall_line_normals(N_CONTACTS, 0.1, seed=11)), seed=12)
    table = claims.claims_table({
        "cuboid_centric": [fcc[1]],
        "cylinder_centric": [fcc[1]],
        "cuboid_in_volume": [lines],
        "cylinder_dispersed": [isotropic[1]],
    }, KINDS)
    rows = {c.key: c for c in table.claims}
    assert rows["equator_excess"].cells["cuboid_centric"].verdict == claims.REPRODUCED
    assert rows["equator_excess"].cells["cylinder_dispersed"].verdict == claims.UNDECIDABLE
    assert rows["bands"].cells["cuboid_centric"].verdict == claims.REPRODUCED
    assert rows["bands"].cells["cylinder_dispersed"].verdict == claims.UNDECIDABLE
    # A hexagonal crystal gives m = 6: the cylinder's 2π/3 (symmetrised) yes, the cuboid's π/12 no.
    assert rows["azimuthal_order"].cells["cylinder_centric"].verdict == claims.REPRODUCED
    assert rows["azimuthal_order"].cells["cuboid_centric"].verdict == claims.NOT_REPRODUCED
    assert rows["wall_lines"].cells["cuboid_in_volume"].verdict == claims.REPRODUCED
    assert rows["wall_lines"].cells["cylinder_dispersed"].verdict == claims.REPRODUCED   # absent
    assert set(table.to_dict()["cases"]) == {"cuboid_centric", "cylinder_centric",
                                              "cuboid_in_volume", "cylinder_dispersed"}


def test_two_seeds_use_their_spread(fcc):
    a, b = fcc[1], claims.measure_map(project(close_packed_normals("fcc", N_CONTACTS, 50.0, 1.0, 13)), seed=14)
    table = claims.claims_table({"cylinder_centric": [a, b]}, KINDS)
    cell = {c.key: c for c in table.claims}["equator_excess"].cells["cylinder_centric"]
    vals = [a.values["equator_excess"], b.values["equator_excess"]]
    assert cell.mean == pytest.approx(np.mean(vals))
    assert cell.std == pytest.approx(np.std(vals, ddof=1))
    assert cell.sigma >= cell.std


def test_order_divergence_sigma_matches_isotropic_realisations():
    # 40 isotropic maps: the spread of the divergence must match the Poisson formula. The std
    # of a std from 40 samples is ~11 % (1/sqrt(2·39)); 35 % is 3 of those, and multinomial
    # (fixed N) counts are slightly less variable than Poisson.
    values, sigma = [], None
    for seed in range(40):
        cmap = project(isotropic_normals(N_CONTACTS, seed=100 + seed))
        values.append(claims.order_divergence(cmap))
        sigma = claims.order_divergence_sigma(cmap)
    assert np.std(values, ddof=1) == pytest.approx(sigma, rel=0.35)
    assert abs(np.mean(values)) < 3 * sigma / math.sqrt(len(values))    # unbiased: mean 0


def test_verdicts_follow_the_case_content_not_its_name(fcc):
    # issue 11.5: a cuboid case renamed 'my_silo' was judged as a cylinder. The same wall-line
    # measures are judged by the kind passed with them, whatever the column is called.
    lines = claims.measure_map(project(wall_line_normals(N_CONTACTS, 0.1, seed=11)), seed=12)
    as_cuboid = claims.claims_table({"my_silo": [lines]}, {"my_silo": claims.CaseKind("cuboid", "in_volume")})
    as_cylinder = claims.claims_table({"cuboid_in_volume": [lines]},
                                      {"cuboid_in_volume": claims.CaseKind("cylinder", "in_volume")})
    walls = {c.key: c for c in as_cuboid.claims}["wall_lines"].cells["my_silo"]
    assert walls.verdict == claims.REPRODUCED                        # lines claimed in a cuboid
    walls = {c.key: c for c in as_cylinder.claims}["wall_lines"].cells["cuboid_in_volume"]
    assert walls.verdict == claims.NOT_REPRODUCED                    # claimed absent in a cylinder
    # the ring's expected period too: a hexagonal crystal is the cylinder-centric m = 6
    ring = claims.claims_table({"cuboid_centric": [fcc[1]]},
                               {"cuboid_centric": claims.CaseKind("cylinder", "centric")})
    assert {c.key: c for c in ring.claims}["azimuthal_order"].cells["cuboid_centric"].verdict == claims.REPRODUCED
    # and the fill ranking finds its cases by kind: renamed columns still rank
    kinds = {"a": claims.CaseKind("cuboid", "centric"), "b": claims.CaseKind("cuboid", "in_volume"),
             "c": claims.CaseKind("cuboid", "dispersed")}
    table = claims.claims_table({"a": [fcc[1]], "b": [lines], "c": [lines]}, kinds)
    assert "cuboid: centric" in {c.key: c for c in table.claims}["ordering"].summary


def test_claims_table_round_trips_through_json(fcc, isotropic):
    table = claims.claims_table({"cylinder_centric": [fcc[1]], "cylinder_dispersed": [isotropic[1]]}, KINDS)
    text = json.dumps(table.to_json())
    assert claims.ClaimsTable.from_json(json.loads(text)) == table
    measures = fcc[1]
    assert claims.RunMeasures.from_json(json.loads(json.dumps(measures.to_json()))) == measures
