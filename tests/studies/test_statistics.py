"""The statistics of the validation chapters against hand computation, scipy and matplotlib."""
from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib import cbook
from scipy import stats

from pm2e_pin.studies.statistics import NOTCH, box_stats, rank_sum_p, signed_rank_p, trend


def test_box_stats_by_hand():
    """[1, 2, 3, 4, 10]: median 3, quartiles by linear interpolation 2 and 4, IQR 2, notch
    3 +- 1.57 * 2 / sqrt(5) = 3 +- 1.40425."""
    s = box_stats([10, 1, 3, 2, 4])
    assert (s.n, s.median, s.q1, s.q3) == (5, 3.0, 2.0, 4.0)
    assert s.notch == pytest.approx((3 - 1.57 * 2 / math.sqrt(5), 3 + 1.57 * 2 / math.sqrt(5)), abs=1e-15)
    assert s.median_abs == 3.0
    even = box_stats([-4, -1, 1, 2])  # median -> the mean of the middle two, q1 at 0.75 of the way
    assert even.median == 0.0 and even.q1 == pytest.approx(-1.75) and even.q3 == pytest.approx(1.25)
    assert even.median_abs == 1.5


@pytest.mark.parametrize("seed, n", [(0, 7), (1, 30), (2, 101)])
def test_box_stats_are_what_matplotlib_draws(seed, n):
    x = np.random.default_rng(seed).normal(size=n) ** 3
    s = box_stats(x)
    (m,) = cbook.boxplot_stats(x)  # what a notched box plot (ax.boxplot(notch=True)) draws
    assert (s.median, s.q1, s.q3) == pytest.approx((m["med"], m["q1"], m["q3"]), rel=1e-15)
    assert s.notch == pytest.approx((m["cilo"], m["cihi"]), rel=1e-14)
    assert NOTCH == 1.57


def test_empty_set_has_no_figures_not_nan():
    s = box_stats([])
    assert (s.n, s.median, s.q1, s.q3, s.notch, s.p_zero, s.median_abs) == (0, None, None, None, None, None, None)
    assert s.as_json()["notch"] is None


def test_rank_sum_by_hand_and_against_scipy():
    """Complete separation of 3 and 3 values: exact two-sided p = 2 / C(6, 3) = 0.1."""
    assert rank_sum_p([1, 2, 3], [4, 5, 6]) == pytest.approx(0.1, abs=1e-12)
    assert rank_sum_p([1, 4, 5], [2, 3, 6]) == pytest.approx(1.0, abs=1e-12)  # U = 4.5 of 9: the centre
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=60), rng.normal(0.5, 1.0, size=80)
    assert rank_sum_p(a, b) == pytest.approx(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue, rel=1e-12)
    # the Wilcoxon rank-sum statistic of scipy.stats.ranksums: the same test without the continuity correction
    assert rank_sum_p(a, b) == pytest.approx(stats.ranksums(a, b).pvalue, rel=0.02)
    assert rank_sum_p([], [1.0]) is None and rank_sum_p([1.0, 1.0], [1.0]) is None


def test_signed_rank_by_hand():
    """Five positive values: exact two-sided p = 2 / 2^5 = 0.0625."""
    assert signed_rank_p([1, 2, 3, 4, 5]) == pytest.approx(0.0625, abs=1e-12)
    assert signed_rank_p([-1, 2, -3, 4, -5, 6]) == pytest.approx(
        stats.wilcoxon([-1, 2, -3, 4, -5, 6]).pvalue, rel=1e-12)
    assert signed_rank_p([0.0, 0.0]) is None


def test_trend_by_hand():
    """x = 0, 1, 2; y = 0, 1, 3: slope s_xy / s_xx = 3 / 2, intercept 4/3 - 3/2, R^2 = 9 / (2 * 42/9)."""
    t = trend([0, 1, 2], [0, 1, 3])
    assert t.slope == pytest.approx(1.5) and t.intercept == pytest.approx(-1 / 6)
    assert t.r2 == pytest.approx(9 / (2 * 42 / 9))
    assert trend([1, 2, 3], [2, 4, 6]).r2 == pytest.approx(1.0)
    assert trend([1, 2], [1, 2]).r2 is None and trend([1, 1, 1], [1, 2, 3]).r2 is None
