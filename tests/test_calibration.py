"""The calibration table and figure of P_home (comparisons.calibration)."""
from __future__ import annotations

import numpy as np

from comparisons.calibration import (
    calibration_figure,
    calibration_table,
    wilson_interval,
)


def test_calibrated_predictions_are_within_two_points_and_optimistic_ones_are_not():
    rng = np.random.default_rng(0)
    p = np.r_[rng.uniform(0.5, 0.8, 4000), rng.uniform(0.95, 0.99, 4000), np.full(3000, 0.9995)]
    arrived = rng.random(p.size) < p
    rows = calibration_table(p, arrived)
    assert [r["n"] for r in rows] == [4000, 4000, 3000]
    assert all(r["within"] for r in rows)
    assert all(r["low"] <= r["mean_predicted"] <= r["high"] for r in rows)
    optimistic = calibration_table(p, rng.random(p.size) < p - 0.1)
    assert [r["within"] for r in optimistic][:2] == [False, False]


def test_a_bin_with_few_plans_is_not_judged_and_one_is_kept_in_the_top_bin():
    rows = calibration_table([1.0] * 5 + [0.3] * 40, [True] * 5 + [False] * 40)
    assert rows[-1]["lo"] == 0.9999 and rows[-1]["n"] == 5 and rows[-1]["within"] is None
    assert rows[0]["n"] == 40 and rows[0]["within"] is False


def test_wilson_interval_covers_the_frequency():
    lo, hi = wilson_interval(30, 30)
    assert hi == 1.0 and 0.88 < lo < 0.9
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_calibration_figure_is_written(tmp_path):
    rows = calibration_table(np.r_[np.full(50, 0.9995), np.full(40, 0.7)], np.r_[np.ones(50, bool), np.arange(40) < 28])
    out = calibration_figure(rows, tmp_path / "cal.png")
    assert out.exists() and out.stat().st_size > 5000


def test_the_wilson_interval_holds_the_frequency_itself_at_the_ends():
    from comparisons.calibration import wilson_interval

    for k, n in [(100, 100), (30, 30), (0, 40), (1, 1), (7, 9)]:
        lo, hi = wilson_interval(k, n)
        assert 0.0 <= lo <= k / n <= hi <= 1.0
    assert wilson_interval(100, 100)[1] == 1.0
