"""The time-step study's "free" verdict with its power beside it, and the points that may never
be free: above the stability limit, or a single collision off by more than the stated tolerance
(issue 18)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from contactnet.case import load_case
from contactnet.study.grid import build_axes
from contactnet.study.metrics import (DETECTION_POWER, FREE_NOISE_FACTOR, SINGLE_CONTACT_TOLERANCE,
                                      detectable_difference, not_free_because)
from contactnet.study.report import write_outputs

from test_study_report import SMOKE, _fake_results


def test_detectable_difference_is_flagged_with_the_stated_power():
    # Monte Carlo of the rule itself: two means of 3 seeds with seed std 1, true difference D;
    # the rule flags |Δ| > 2. At D = detectable the flagged share must be 80 %; with 40,000
    # trials its binomial σ is 0.2 %, so ± 1 % is 5σ.
    noise, n = 1.0, 3
    d = detectable_difference(noise, n, n)
    rng = np.random.default_rng(1)
    diff = d + rng.normal(size=(40000, n)).mean(axis=1) - rng.normal(size=(40000, n)).mean(axis=1)
    flagged = np.mean(np.abs(diff) > FREE_NOISE_FACTOR * noise)
    assert flagged == pytest.approx(DETECTION_POWER, abs=0.01)
    assert detectable_difference(None, 3, 3) is None and detectable_difference(1.0, 0, 3) is None


def test_points_beyond_the_limit_or_the_contact_tolerance_are_never_free():
    assert not_free_because(True, 0.0) == "above the stability limit"
    assert "e error" in not_free_because(False, SINGLE_CONTACT_TOLERANCE * 1.5)
    assert not_free_because(False, SINGLE_CONTACT_TOLERANCE) == ""       # at the tolerance: allowed
    assert not_free_because(False, None) == ""


def test_setting_table_bars_free_and_reports_power(tmp_path):
    case = load_case(SMOKE)
    axes = build_axes(["timestep=0.02,0.05,0.2,0.35", "seed=1,2,3"])
    # no packing change anywhere; the fake collision error is dt itself (0.2 → 20 %), and
    # dt > 0.3 is above the limit in the fake results
    results = _fake_results(tmp_path, case, axes, {0.02: 0.0, 0.05: 0.0, 0.2: 0.0, 0.35: 0.0},
                            {0.02: 0.0, 0.05: 0.0, 0.2: 0.0, 0.35: 0.0})
    paths = write_outputs(results, axes, tmp_path)
    settings = pd.read_csv(paths["settings_csv"]).set_index("setting")
    assert settings.loc["dt=0.05 tR", "verdict"] == "free"
    assert settings.loc["dt=0.2 tR", "verdict"].startswith("not free: collision e error 20.0%")
    assert settings.loc["dt=0.35 tR", "verdict"].startswith("not free: above the stability limit")
    # the power beside it: seed std 0.005 exactly (fake seeds -0.005, 0, +0.005), 3 seeds each
    expected = 2 * 0.005 + 0.8416212335729143 * 0.005 * math.sqrt(2 / 3)
    assert settings.loc["dt=0.05 tR", "packing_fraction_core_detectable"] == pytest.approx(expected, rel=1e-6)
    assert "smallest Δφ_core seen" in paths["md"].read_text()
