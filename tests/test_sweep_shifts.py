"""The sweep's measure shifts (paper/sweep_shifts.py): a point's measures against the baseline's.

Expected thresholds come from Student's t table, not from the code: t(0.975, 2) = 4.303 and
t(0.975, 4) = 2.776 (any statistics textbook), so a one-seed point against three baseline seeds
of std s detects shifts above 4.303 · s · sqrt(1 + 1/3), three against three above
2.776 · sqrt(s_b²/3 + s_p²/3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.paper.measures import RunMeasures
from contactnet.paper.sweep_shifts import critical_t, markdown, measure_shifts

T2, T4 = 4.303, 2.776          # t(0.975, 2) and t(0.975, 4), from the table; 4 digits


def runs(values, key="equator_excess", boot=0.0, extra=None):
    return [RunMeasures({key: v, **(extra or {})}, {key: boot, **{k: 0.0 for k in (extra or {})}}, [], 0, 1.0, 100)
            for v in values]


def shift_of(point, base, key="equator_excess", cell_deg=2.0):
    [s] = [s for s in measure_shifts({"c": point}, {"c": base}, cell_deg=cell_deg) if s.measure == key]
    return s


def test_critical_values_are_students():
    assert critical_t(1, 3) == pytest.approx(T2, abs=5e-4)
    assert critical_t(3, 3) == pytest.approx(T4, abs=5e-4)
    assert critical_t(1, 1) == pytest.approx(1.960, abs=5e-4)     # no seed spread: the normal quantile


def test_one_seed_against_three_detects_only_five_baseline_sigmas():
    base = runs([0.9, 1.0, 1.1])                # mean 1, seed std 0.1
    detectable = T2 * 0.1 * math.sqrt(1 + 1 / 3)  # 0.497
    s = shift_of(runs([1.0 + 0.98 * detectable]), base)
    assert s.detectable == pytest.approx(detectable, rel=2e-4) and not s.moved
    assert s.sigma == pytest.approx(0.1 * math.sqrt(4 / 3))
    assert s.seeds == (1, 3)
    moved = shift_of(runs([1.0 - 1.02 * detectable]), base)
    assert moved.moved and moved.difference == pytest.approx(-1.02 * detectable)


def test_three_against_three_pool_both_spreads():
    base, point = runs([0.9, 1.0, 1.1]), runs([1.3, 1.5, 1.7])    # seed stds 0.1 and 0.2
    s = shift_of(point, base)
    assert s.sigma == pytest.approx(math.sqrt(0.01 / 3 + 0.04 / 3))
    assert s.detectable == pytest.approx(T4 * s.sigma, rel=2e-4)
    assert s.difference == pytest.approx(0.5) and s.moved           # 0.5 against 2.776 x 0.129 = 0.358


def test_each_side_divides_its_own_spread_by_its_own_seeds():
    base, point = runs([0.9, 1.0, 1.1]), runs([1.4, 1.6])           # stds 0.1 (3 seeds), 0.1414 (2)
    s = shift_of(point, base)
    assert s.sigma == pytest.approx(math.sqrt(0.01 / 3 + 0.02 / 2))   # 0.1155; swapped n: 0.1080
    assert s.detectable == pytest.approx(3.182 * s.sigma, rel=2e-4)    # t(0.975, 3), from the table


def test_the_noise_of_one_run_floors_a_spread_smaller_than_it():
    base = runs([1.0, 1.0, 1.0], boot=0.05)      # the seeds agree exactly: the bootstrap σ stands
    s = shift_of(runs([1.1], boot=0.05), base)
    assert s.sigma == pytest.approx(0.05 * math.sqrt(4 / 3))


def test_a_position_in_degrees_is_never_surer_than_its_cell():
    """Every seed's band peak in the same 2° cell gives a seed std and bootstrap σ of 0; the
    quantisation error of a cell (cell/√12) stands in, so a one-cell move is no move."""
    key = "upper_band_peak_deg"
    base = runs([35.0, 35.0, 35.0], key=key)
    one_cell = shift_of(runs([33.0], key=key), base, key=key, cell_deg=2.0)
    assert one_cell.sigma == pytest.approx(2.0 / math.sqrt(12) * math.sqrt(4 / 3))
    assert not one_cell.moved                               # 2° against 4.303 x 0.667° = 2.87°
    assert shift_of(runs([31.0], key=key), base, key=key, cell_deg=2.0).moved
    # a 5° cell is coarser: the same 4° is no move
    assert not shift_of(runs([31.0], key=key), base, key=key, cell_deg=5.0).moved


def test_five_percent_of_comparisons_move_when_nothing_changed():
    """Normal seed noise, no effect: the fraction of moves is the test's 5 %. 20,000 draws give a
    binomial σ of 0.0015 on the fraction; the tolerance is 4 of those."""
    rng = np.random.default_rng(7)
    for n_point in (1, 3):
        moves = 0
        draws = 20_000
        for _ in range(draws):
            moves += shift_of(runs(rng.normal(0, 1, n_point)), runs(rng.normal(0, 1, 3))).moved
        assert moves / draws == pytest.approx(0.05, abs=0.006), n_point


def test_ring_statistics_mirror_images_and_measures_a_run_lacks_are_not_compared():
    base = runs([1.0, 1.1, 0.9], extra={"ring_robust_p": 0.01, "crystal_fraction": 0.1, "lower_band_contrast": 1.0})
    point = runs([1.0], extra={"ring_robust_p": 0.5, "lower_band_contrast": 2.0})
    names = {s.measure for s in measure_shifts({"c": point}, {"c": base}, cell_deg=2.0)}
    assert names == {"equator_excess"}
    # a measure a run could not take (NaN) is no comparison, rather than a silent "not moved"
    nan = measure_shifts({"c": runs([float("nan")])}, {"c": base}, cell_deg=2.0)
    assert nan == []
    # a case the baseline does not have is skipped, not an error
    assert measure_shifts({"other": point}, {"c": base}, cell_deg=2.0) == []


def test_markdown_counts_moves_and_lists_every_comparison_of_a_point_of_fewer_seeds():
    base = runs([0.9, 1.0, 1.1])
    shifts = {"p3": measure_shifts({"c": runs([1.5, 1.6, 1.4])}, {"c": base}, cell_deg=2.0),
              "p1": measure_shifts({"c": runs([1.05])}, {"c": base}, cell_deg=2.0)}
    text = markdown(shifts, full=["p1"])
    assert "### p3\n\n1 of 1 comparisons moved (3 seed(s) against 3" in text
    assert "### p1\n\n0 of 1 comparisons moved (1 seed(s) against 3" in text
    assert "Every comparison of p1" in text and "Every comparison of p3" not in text
    assert "| c | equator_excess | 1 | 1.05 | +0.05 |" in text
