"""The tall smoke silo in LIGGGHTS: after the settlement step (the floor lowered by half a
diameter once the fill settled) the wall stress saturates with depth as Janssen's fit says.

cases/examples/tall_silo_smoke.toml: 800 spheres in a cylinder 6 d wide, mu = mu_w = 0.5, a bed
about 28 d deep (R_h = 1.5 d, so the bed is several decay lengths deep). Measured over three other
seeds of the same case (seed + 1000, + 2000, + 3000; LIGGGHTS 3.8, 2026-12-21), the numbers each
tolerance below is chosen from:

    seed          walls' share  fit mu_w / mobilised  residual  deep sigma_n / sigma_inf  deep tau / (rho_b g R_h)
    +1000            0.723          1.005              0.19          0.87                     0.63
    +2000            0.696          1.165              0.27          0.94                     0.85
    +3000            0.687          1.130              0.20          0.99                     0.78

and |K_fit - K_floor| was 0.6, 1.2 and 1.1 of the fit's own standard error of K. Without the
settlement step (seed + 1000 as it settled) the walls carried 1.7 % of the weight, the mobilised
friction was 0.002 against the fit's 0.029 (ratio 15), the fit's saturation depth 281 mm in a
57 mm bed, and its residual 0.21: the residual is band noise, the other checks tell saturation.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.pipeline import analyze_run
from contactnet.analysis.walls import BAND_IN_DIAMETERS
from contactnet.case import load_case
from contactnet.case.container_mesh import read_mesh, volume_below
from contactnet.engines import run_case

pytestmark = pytest.mark.liggghts

TALL = Path(__file__).resolve().parents[1] / "cases" / "examples" / "tall_silo_smoke.toml"


@pytest.fixture(scope="module")
def silo(tmp_path_factory):
    """The shipped tall silo, filled, settled, its floor lowered, settled again and analysed
    (about 30 s of one core in LIGGGHTS)."""
    folder = tmp_path_factory.mktemp("tall_silo")
    case = load_case(TALL)
    record = run_case(case, folder / "run", engine="liggghts", progress=False)
    assert record.status == "settled"
    result = analyze_run(folder / "run", figures=False, bootstrap=10, progress=lambda _m: None)
    loads = result.summary["walls"]["loads"]
    assert loads["janssen"] is not None, loads["janssen_problem"]
    mesh = read_mesh(folder / "run" / "container.stl")
    d = case.particles.diameter
    rho_b = loads["weight_N"] / case.gravity / volume_below(mesh, loads["bed_surface_m"])
    return case, loads, rho_b, d


def _bands(loads):
    z = np.array(loads["z_edges_m"])
    depth = loads["bed_surface_m"] - 0.5 * (z[1:] + z[:-1])
    normal = np.array([np.nan if v is None else v for v in loads["band_normal_stress_Pa"]])
    shear = np.array([np.nan if v is None else v for v in loads["band_shear_stress_Pa"]])
    return depth, normal, shear


def test_floor_and_walls_balance_the_weight(silo):
    _, loads, _, _ = silo
    # the brief's bound; the three seeds balanced to 0.2 % (contacts in a settled bed)
    assert abs(loads["balance"]) < 0.01


def test_the_bed_slid_down_after_the_floor_was_lowered(silo):
    case, loads, _, d = silo
    # the floor's final position is -drop: the bed's bottom band starts there
    assert loads["z_edges_m"][0] == pytest.approx(-case.settlement.drop(d), abs=1e-9)
    # the walls carry most of the weight (0.69-0.72 over three seeds, 0.017 without the step):
    # half is far outside both
    assert loads["wall_load_N"] / loads["weight_N"] > 0.5


def test_the_fitted_wall_friction_is_the_one_the_walls_mobilised(silo):
    """Janssen's saturation stress is sigma_inf = rho_b g R_h / mu_w: the fit's mu_w comes from
    the level the wall stress saturates at, the mobilised one from the contacts' shear over
    their normal load. Three seeds gave ratios 1.00-1.17; 0.8-1.25 leaves one spread beyond,
    while a factor 2 in the fit or shear of the wrong sign falls far outside."""
    _, loads, _, _ = silo
    fit = loads["janssen"]
    ratio = fit["mu_w"] / loads["mobilised_wall_friction"]
    assert 0.8 < ratio < 1.25, ratio


def test_the_wall_stress_saturates_with_depth_as_the_fit_says(silo):
    case, loads, rho_b, d = silo
    fit = loads["janssen"]
    depth, normal, shear = _bands(loads)
    # about 14 bands of 2 d, each ~25 wall contacts: the residual is their noise (0.19-0.27 over
    # three seeds, 0.21 without the step too), so 0.35 only says the law fits as well as noise allows
    assert fit["rms_relative_residual"] < 0.35
    assert fit["points"] >= 10
    # the bed is deeper than the saturation depth (3 decay lengths): it saturates within it
    # (without the step: 281 mm in a 57 mm bed)
    assert fit["saturation_depth"] < loads["bed_surface_m"] - loads["z_edges_m"][0]
    deep = (depth > fit["saturation_depth"]) & np.isfinite(normal)
    assert deep.sum() >= 2
    # below the saturation depth the measured stress is sigma_inf to the band noise (three seeds:
    # 0.87-0.99 of it, over 2-6 bands)
    assert np.mean(normal[deep]) / fit["saturation_stress"] == pytest.approx(1.0, abs=0.2)
    # where sigma_v no longer grows, each slice hangs on the wall: tau = rho_b g R_h (a balance of
    # forces that uses neither the fit nor K); three seeds: 0.63-0.85
    hydraulic_radius = case.container.width_in_diameters * d / 4.0
    assert np.mean(shear[deep]) / (rho_b * case.gravity * hydraulic_radius) == pytest.approx(1.0, abs=0.5)


def test_janssen_predicts_the_floor_load_and_the_bed_stress_ratio(silo):
    case, loads, _, d = silo
    fit = loads["janssen"]
    depth, normal, _ = _bands(loads)
    bed = loads["bed_surface_m"] - loads["z_edges_m"][0]
    # Janssen's vertical stress at the floor sigma_v(H) = sigma_inf/K (1 - exp(-H/z0)) times the
    # floor's area is the floor's share of the weight (the rest hangs on the walls)
    predicted = (fit["saturation_stress"] / fit["K"] * (1.0 - math.exp(-bed / fit["decay_length"]))
                 * loads["floor_area_m2"] / loads["weight_N"])
    measured = loads["floor_load_N"] / loads["weight_N"]
    # 1/K carries the fit's relative error of K; three of them (three seeds: within 0.03-0.12)
    assert measured == pytest.approx(predicted, abs=3.0 * predicted * fit["K_error"] / fit["K"])
    # K measured from the bed: the deep wall stress over the floor's vertical stress, against the
    # fit's K (three seeds: 0.6-1.2 of its standard error)
    deep = (depth > fit["saturation_depth"]) & np.isfinite(normal)
    k_floor = np.mean(normal[deep]) / loads["floor_stress_Pa"]
    assert abs(fit["K"] - k_floor) < 2.5 * fit["K_error"]
    assert BAND_IN_DIAMETERS * d == pytest.approx(loads["z_edges_m"][1] - loads["z_edges_m"][0])
