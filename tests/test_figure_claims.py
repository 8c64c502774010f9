"""The statements about single figures (issue 18) on synthetic maps with a known answer: circles
of radius π/3, the strong spots of Fig. 4, forces against density within θ rows, the forces at
the equator, the dispersed cylinder's weakest equator, and the ordering without the cuboid's
unstated step. Also: the per-seed ring test and its null's false-positive rate, and the
modulus row's wording from the formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.projection import cells, project
from contactnet.case.materials import RAPESEED
from contactnet.paper import claims, patterns, ring_null, sentences
from contactnet.paper.claim_rows import claim_modulus, claim_ring
from contactnet.paper.verdicts import NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED, UNDECIDABLE, CaseKind

from test_claims import N_CONTACTS, close_packed_normals, isotropic_normals

CUBOID_CENTRIC = CaseKind("cuboid", "centric")
CUBOID_IN_VOLUME = CaseKind("cuboid", "in_volume")
CYLINDER_CENTRIC = CaseKind("cylinder", "centric")


def _basis(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.cross(c, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    return a, np.cross(c, a)


def circle_normals(centres_deg: tuple[float, ...], fraction: float, seed: int) -> np.ndarray:
    """Isotropic normals with a fraction moved onto circles of radius 60° (± 0.7°) around the
    equator points φ = centres_deg: the paper's circles, drawn exactly."""
    rng = np.random.default_rng(seed)
    n = isotropic_normals(N_CONTACTS, seed)
    k = int(fraction * N_CONTACTS)
    for idx in range(k):
        phi0 = math.radians(centres_deg[idx % len(centres_deg)])
        c = np.array([math.cos(phi0), math.sin(phi0), 0.0])
        a, b = _basis(c)
        psi, r = rng.uniform(0, 2 * math.pi), math.radians(60.0 + rng.normal(0.0, 0.7))
        n[idx] = math.cos(r) * c + math.sin(r) * (math.cos(psi) * a + math.sin(psi) * b)
    return n


def spot_normals(spots_deg: tuple[tuple[float, float], ...], fraction: float, seed: int) -> np.ndarray:
    """Isotropic normals with a fraction moved to small spots (Gaussian, 2°) at (θ, φ)."""
    rng = np.random.default_rng(seed)
    n = isotropic_normals(N_CONTACTS, seed)
    k = int(fraction * N_CONTACTS)
    for idx in range(k):
        theta, phi = (math.radians(x) for x in spots_deg[idx % len(spots_deg)])
        v = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])
        v = v + rng.normal(scale=math.radians(2.0), size=3)
        n[idx] = v / np.linalg.norm(v)
    return n


@pytest.fixture(scope="module")
def isotropic():
    return claims.measure_map(project(isotropic_normals(N_CONTACTS, seed=31)), seed=32)


@pytest.fixture(scope="module")
def four_circles():
    return claims.measure_map(project(circle_normals((90.0, 180.0, 270.0, 360.0), 0.15, seed=33)), seed=34)


def test_four_circles_are_found_and_absent_in_isotropic_maps(four_circles, isotropic):
    for key in ("circle_pair_90", "circle_pair_180"):
        # 15 % of the contacts on the circles: far beyond 2σ (each pair's excess is ~0.7, σ ~0.05)
        assert four_circles.values[key] > 2 * four_circles.sigmas[key]
        assert abs(isotropic.values[key]) <= 2 * isotropic.sigmas[key]
    table = claims.claims_table({"a": [four_circles], "b": [isotropic]}, {"a": CUBOID_CENTRIC, "b": CUBOID_IN_VOLUME})
    row = {c.key: c for c in table.claims}["circles"]
    assert row.cells["a"].verdict == REPRODUCED
    assert row.cells["b"].verdict == REPRODUCED          # no circles after in-volume filling: absent
    # circles in an in-volume cuboid contradict "no circles are visible"
    swapped = claims.claims_table({"a": [four_circles]}, {"a": CUBOID_IN_VOLUME})
    assert {c.key: c for c in swapped.claims}["circles"].cells["a"].verdict == NOT_REPRODUCED


def test_circles_at_other_centres_are_not_the_cuboids():
    # circles centred at φ = 45°, 135°, ...: the pairs at 90°/270° and 180°/360° see none of them
    shifted = claims.measure_map(project(circle_normals((45.0, 135.0, 225.0, 315.0), 0.15, seed=35)), seed=36)
    table = claims.claims_table({"a": [shifted]}, {"a": CUBOID_CENTRIC})
    assert {c.key: c for c in table.claims}["circles"].cells["a"].verdict != REPRODUCED


def test_cylinder_circles_are_centred_on_the_rings_m6_spots():
    # A hexagonal layer turned by 17°: the circles around its in-layer directions pass through the
    # interlayer spots (60° from an in-layer direction), so the best candidate pair stands out.
    crystal = close_packed_normals("fcc", N_CONTACTS, rotation_deg=17.0, jitter_deg=1.0, seed=37)
    cmap = project(crystal)
    assert min(abs((patterns.ring_phase_deg(cmap) - 17.0 + 30.0) % 60.0 - 30.0), 60.0) < 1.0
    m = claims.measure_map(cmap, seed=38)
    table = claims.claims_table({"a": [m]}, {"a": CYLINDER_CENTRIC})
    assert {c.key: c for c in table.claims}["circles"].cells["a"].verdict == REPRODUCED


def test_strong_spots_are_found_where_the_paper_puts_them(isotropic):
    spots = ((30.0, 90.0), (30.0, 270.0))
    found = claims.measure_map(project(spot_normals(spots, 0.03, seed=39)), seed=40)
    table = claims.claims_table({"a": [found], "b": [isotropic]}, {"a": CUBOID_CENTRIC, "b": CUBOID_CENTRIC})
    row = {c.key: c for c in table.claims}["strong_spots"]
    assert row.cells["a"].verdict == REPRODUCED
    assert row.cells["b"].verdict == UNDECIDABLE
    # a spot at the band but at φ = 0 is not the paper's
    elsewhere = claims.measure_map(project(spot_normals(((30.0, 0.0), (30.0, 180.0)), 0.03, seed=41)), seed=42)
    assert abs(elsewhere.values["spot_90"]) <= 2 * elsewhere.sigmas["spot_90"]


def _forces(normals: np.ndarray, rule) -> np.ndarray:
    c = cells(normals, project(normals).binning)
    counts = project(normals).counts
    return rule(counts[c.row, c.col].astype(float), np.degrees(np.arccos(np.clip(normals[:, 2], -1, 1))))


def test_force_row_contrast_sees_density_within_rows_not_theta():
    crystal = close_packed_normals("fcc", N_CONTACTS, rotation_deg=17.0, jitter_deg=3.0, seed=43)
    rng = np.random.default_rng(44)
    noise = rng.uniform(0.5, 1.5, len(crystal))
    # (a) force grows with the count of the contact's own cell: dense cells carry larger forces
    following = project(crystal, normal_force=_forces(crystal, lambda count, theta: count * noise))
    # (b) force depends on θ only (larger at the equator), never on the cell's density within its row
    by_theta = project(crystal, normal_force=_forces(crystal, lambda count, theta:
                                                     (1.0 + 2.0 * (np.abs(theta - 90.0) < 2.0)) * noise))
    a = patterns.force_row_contrast(following)
    assert a > 2 * patterns.force_row_contrast_sigma(following)
    b = patterns.force_row_contrast(by_theta)
    assert abs(b) <= 2 * patterns.force_row_contrast_sigma(by_theta)
    # the Pearson correlation over all cells calls (b) force-follows-density: the θ effect
    assert claims.force_density_correlation(by_theta) > 2 * claims.correlation_sigma(by_theta)
    # and (b) is what "forces raised at the equator" means
    assert patterns.equator_force_excess(by_theta) > 2 * patterns.equator_force_excess_sigma(by_theta)


def test_row_contrast_null_is_calibrated():
    # forces independent of everything: σ is the null's, so |z| > 2 in about 4.6 % of maps;
    # over 60 maps the count exceeds 9 with probability < 0.3 % (binomial). A shuffle of cell
    # means (dense cells' means are less noisy) failed this with 16 of 60.
    exceed = 0
    for seed in range(60):
        normals = close_packed_normals("fcc", 3000, rotation_deg=7.0 * seed, jitter_deg=3.0, seed=100 + seed)
        cmap = project(normals, normal_force=np.random.default_rng(200 + seed).uniform(size=len(normals)))
        exceed += abs(patterns.force_row_contrast(cmap)) > 2 * patterns.force_row_contrast_sigma(cmap)
    assert exceed <= 9


def test_equator_weakest_ranks_the_dispersed_cylinder(isotropic):
    crystal = claims.measure_map(project(close_packed_normals("fcc", N_CONTACTS, 17.0, 1.0, 45)), seed=46)
    kinds = {"cc": CaseKind("cuboid", "centric"), "cd": CaseKind("cylinder", "dispersed"),
             "xd": CaseKind("cuboid", "dispersed")}
    weakest = claims.claims_table({"cc": [crystal], "cd": [isotropic], "xd": [isotropic]}, kinds)
    assert {c.key: c for c in weakest.claims}["equator_weakest"].verdict == REPRODUCED
    strongest = claims.claims_table({"cc": [isotropic], "cd": [crystal]}, kinds)
    assert {c.key: c for c in strongest.claims}["equator_weakest"].verdict == NOT_REPRODUCED
    # cuboid dispersed has no figure: it never enters the ranking
    alone = claims.claims_table({"xd": [isotropic], "cd": [crystal]}, kinds)
    assert {c.key: c for c in alone.claims}["equator_weakest"].verdict == NOT_APPLICABLE


def test_cuboid_in_volume_vs_dispersed_step_carries_no_verdict(isotropic):
    crystal = claims.measure_map(project(close_packed_normals("fcc", N_CONTACTS, 17.0, 1.0, 47)), seed=48)
    kinds = {"c": CaseKind("cuboid", "centric"), "i": CaseKind("cuboid", "in_volume"),
             "d": CaseKind("cuboid", "dispersed")}
    # dispersed far more ordered than in-volume: the unstated step would be reversed, but it is not judged
    table = claims.claims_table({"c": [crystal], "i": [isotropic], "d": [crystal]}, kinds)
    row = {c.key: c for c in table.claims}["ordering"]
    assert row.verdict == REPRODUCED
    assert "no verdict" in row.summary
    # in the cylinder the same reversal is judged: dispersed must be the most random
    cyl = {k: CaseKind("cylinder", v.filling) for k, v in kinds.items()}
    assert {c.key: c for c in claims.claims_table({"c": [crystal], "i": [isotropic], "d": [crystal]},
                                                  cyl).claims}["ordering"].verdict == NOT_REPRODUCED


def test_crystal_fraction_sits_beside_the_map_measure(isotropic):
    crystal = claims.measure_map(project(close_packed_normals("fcc", N_CONTACTS, 17.0, 1.0, 49)), seed=50)
    ordered = claims.RunMeasures({**crystal.values, "crystal_fraction": 0.30}, {**crystal.sigmas, "crystal_fraction": 0.01},
                                 crystal.ring_power, crystal.ring_dominant, crystal.ring_p_value, crystal.n_contacts)
    random = claims.RunMeasures({**isotropic.values, "crystal_fraction": 0.40}, {**isotropic.sigmas, "crystal_fraction": 0.01},
                                isotropic.ring_power, isotropic.ring_dominant, isotropic.ring_p_value, isotropic.n_contacts)
    kinds = {"c": CaseKind("cuboid", "centric"), "i": CaseKind("cuboid", "in_volume")}
    row = {c.key: c for c in claims.claims_table({"c": [ordered], "i": [random]}, kinds).claims}["ordering"]
    # the map says centric > in-volume, the rotation-invariant fraction says the reverse: not reproduced
    assert row.verdict == NOT_REPRODUCED
    assert "crystal fraction, cuboid" in row.summary


# --------------------------------------------------------------------------- ring per seed

HUBS = 300


def hexagonal_stars(seed: int, common: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HUBS particles, each with six in-plane contacts 60° apart to leaves of its own: turned at
    random per particle (no global order: the null) or all alike (a lattice)."""
    rng = np.random.default_rng(seed)
    alpha = np.zeros(HUBS) if common else rng.uniform(0.0, 2.0 * math.pi, HUBS)
    phi = (alpha[:, None] + np.arange(6)[None, :] * math.pi / 3 + rng.normal(0, math.radians(3.0), (HUBS, 6))).ravel()
    theta = math.pi / 2 + rng.normal(0, math.radians(0.5), HUBS * 6)
    normals = np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    return normals, np.repeat(np.arange(HUBS), 6), HUBS + np.arange(HUBS * 6)


def test_particle_null_false_positive_rate_is_nominal():
    # Randomly turned stars: Schuster's test (independent contacts) calls ~60 % of them ordered.
    # The particle null's rate must be near its 5 %: over 100 networks the binomial σ is 2.2 %,
    # so at most 11 hits is 5 % + 3σ; at least one (no hit at all has probability 0.6 % at 5 %)
    # catches a null so wide that it never fires.
    hits = sum(ring_null.robust_ring_test(*hexagonal_stars(s, common=False)).significant for s in range(100))
    assert 1 <= hits <= 11


def test_particle_null_still_finds_a_lattice():
    result = ring_null.robust_ring_test(*hexagonal_stars(7, common=True))
    assert result.significant and result.dominant == 6


def test_particle_null_reduces_to_schuster_for_independent_contacts():
    # each contact between two particles of its own: V = 4 (Σ|S|² - n) = 4 n exactly, Schuster's
    normals = isotropic_normals(20000, seed=51)
    ring = np.abs(normals[:, 2]) <= math.sin(math.radians(2.0))
    ids = np.arange(2 * len(normals))
    result = ring_null.robust_ring_test(normals, ids[::2], ids[1::2])
    phi = np.arctan2(normals[ring, 1], normals[ring, 0])
    z = np.abs(2 * np.exp(-1j * result.dominant * phi).sum()) ** 2 / (4 * ring.sum())
    assert result.z == pytest.approx(z, rel=1e-9)


def test_ring_row_decides_per_seed_and_counts_agreement():
    def seed(dominant: int, p: float) -> claims.RunMeasures:
        return claims.RunMeasures({"ring_robust_dominant": float(dominant), "ring_robust_p": p}, {},
                                  [0.0] * 91, dominant, p, 1000)
    kinds = {"cyl": CYLINDER_CENTRIC}
    # the committed cylinder-centric seeds peaked at m = 6, 30 and 12: no majority for m = 6
    split = claim_ring({"cyl": [seed(6, 0.001), seed(30, 0.001), seed(12, 0.001)]}, kinds)
    assert split.cells["cyl"].verdict == NOT_REPRODUCED
    assert "1 of 3 seeds agree" in split.cells["cyl"].text
    agree = claim_ring({"cyl": [seed(6, 0.001), seed(6, 0.01), seed(12, 0.5)]}, kinds)
    assert agree.cells["cyl"].verdict == REPRODUCED
    weak = claim_ring({"cyl": [seed(6, 0.2), seed(6, 0.3), seed(30, 0.001)]}, kinds)
    assert weak.cells["cyl"].verdict == UNDECIDABLE


# --------------------------------------------------------------------------- texts and the sentence table

def test_modulus_row_says_standard_is_softer():
    # equal particles: paper E* = E/(2(1-ν)), standard E/(2(1-ν²)); standard/paper = 1/(1+ν)
    nu = RAPESEED.poisson_ratio
    softer = 100.0 * (1.0 - 1.0 / (1.0 + nu))
    m = claims.measure_map(project(isotropic_normals(2000, seed=52)), seed=53, samples=2)
    row = claim_modulus("x", [m], [m])
    assert f"{softer:.1f} % softer" in row.statement and "14.5 % softer" in row.statement
    assert f"printed formula is {100 * nu:.0f} % stiffer" in row.statement


def test_every_sentence_names_existing_rows_and_every_row_is_named(isotropic):
    keys = {c.key for c in claims.claims_table({"a": [isotropic]}, {"a": CUBOID_CENTRIC}).claims}
    named = {k for s in sentences.SENTENCES for k in s.claims}
    assert named <= keys
    assert keys - {"effective_modulus"} <= named
    for s in sentences.SENTENCES:
        assert s.claims or s.not_testable, s.quote       # each tested or said why not


def layered_normals(interlayer_phis_deg: tuple[float, ...], rotation_deg: float, seed: int) -> np.ndarray:
    """A hexagonal floor layer (in-layer bonds every 60°) whose upward bonds at θ = 35.26° point
    to the given φ (and downward ones to their mirrors): a known band-to-equator offset."""
    rng = np.random.default_rng(seed)
    theta_up = math.acos(math.sqrt(2.0 / 3.0))
    dirs = [(math.pi / 2, math.radians(a)) for a in (0, 60, 120)]
    dirs += [(theta_up, math.radians(a)) for a in interlayer_phis_deg]
    choice = rng.integers(0, len(dirs), N_CONTACTS)
    theta = np.array([dirs[i][0] for i in choice])
    phi = np.array([dirs[i][1] for i in choice]) + math.radians(rotation_deg)
    n = np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    n += rng.normal(scale=math.radians(1.0), size=n.shape)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def test_band_spot_offset_tells_aligned_spots_from_hollow_sites():
    # close-packed (FCC): upward bonds at 30°, 150°, 270°, halfway between in-layer bonds -> 30°
    hollow = project(layered_normals((30.0, 150.0, 270.0), rotation_deg=11.0, seed=61))
    assert patterns.band_spot_offset_deg(hollow) == pytest.approx(30.0, abs=1.0)    # the 2° cells' half width
    # upward bonds at the in-layer directions 0°, 120°, 240° (the paper's reading) -> 0°
    aligned = project(layered_normals((0.0, 120.0, 240.0), rotation_deg=11.0, seed=62))
    assert patterns.band_spot_offset_deg(aligned) == pytest.approx(0.0, abs=1.0)
    kinds = {"h": CYLINDER_CENTRIC, "a": CYLINDER_CENTRIC}
    table = claims.claims_table({"h": [claims.measure_map(hollow, seed=63)], "a": [claims.measure_map(aligned, seed=64)]},
                                kinds)
    row = {c.key: c for c in table.claims}["band_spot_offset"]
    assert row.cells["h"].verdict == NOT_REPRODUCED and row.cells["a"].verdict == REPRODUCED


def test_forces_at_concentrations_judge_the_measures_each_figure_states():
    """Fig. 4 (cuboid centric) states both the equator force excess and the force at the equator's
    dense spots; Figs 7, 8 (cylinder in-volume, dispersed) only the excess; the cylinder centric
    fill's figure says nothing about forces (n/a). Synthetic measures with a known sign decide it."""
    keys = ("equator_force_excess", "equator_force_spot_contrast")
    strong = claims.RunMeasures({k: 1.0 for k in keys}, {k: 0.1 for k in keys}, [0.0] * 91, 0, 1.0, 1000)  # 10 σ
    kinds = {"cc": CaseKind("cuboid", "centric"), "ci": CaseKind("cylinder", "in_volume"),
             "cy": CaseKind("cylinder", "centric")}
    from contactnet.paper.figure_claims import claim_forces_at_concentrations

    claim = claim_forces_at_concentrations({case: [strong] for case in kinds}, kinds)
    assert "equator_force_spot_contrast" in claim.cells["cc"].text
    assert "equator_force_spot_contrast" not in claim.cells["ci"].text
    assert claim.cells["cc"].verdict == claim.cells["ci"].verdict == REPRODUCED
    assert claim.cells["cy"].verdict == NOT_APPLICABLE
