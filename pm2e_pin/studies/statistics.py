"""The statistics of the validation chapters (Sects. 3.3, 5.7, 6.4), with scipy.stats.

- box-plot figures of a set of normalised errors: median, quartiles and the notch, the
  confidence interval of the median of McGill et al., median +- 1.57 IQR / sqrt(n), which is
  what a notched box plot of matplotlib draws (Figs. 3.8, 3.9, 6.6, 6.8);
- the Wilcoxon rank-sum test of two sets (equal medians, two-sided; ``scipy.stats.mannwhitneyu``,
  the same test, with the tie correction): on the errors, as the thesis (is one model's bias
  different?), and on their sizes |error| (is one model more accurate?: a model whose errors
  straddle zero has a median near zero without being accurate);
- the Wilcoxon signed-rank test of one set against zero (is a median error significant?);
- R^2 of predicted against measured values around their linear trend (``scipy.stats.linregress``,
  Table 5.2, Figs. 5.7-5.9, 6.5, 6.7).

scipy.stats is imported when first used, so that ``pm2e`` starts fast. A figure that cannot be
computed (an empty set, no spread) is ``None``, never NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NOTCH = 1.57  # McGill, Tukey and Larsen (1978); matplotlib's notched box plot


@dataclass(frozen=True)
class BoxStats:
    n: int
    median: float | None
    q1: float | None
    q3: float | None
    notch: tuple | None  # (low, high): the median's confidence interval
    p_zero: float | None = None  # signed-rank test of the median against 0
    median_abs: float | None = None  # the median of |values|: the typical size of an error

    def as_json(self) -> dict:
        return {"n": self.n, "median": self.median, "q1": self.q1, "q3": self.q3,
                "notch": list(self.notch) if self.notch is not None else None, "p_zero": self.p_zero,
                "median_abs": self.median_abs}


def box_stats(values) -> BoxStats:
    """Median, quartiles (linear interpolation, as numpy and matplotlib) and notch of ``values``."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return BoxStats(0, None, None, None, None)
    q1, median, q3 = (float(v) for v in np.percentile(x, [25, 50, 75]))
    half = NOTCH * (q3 - q1) / math.sqrt(x.size)
    return BoxStats(int(x.size), median, q1, q3, (median - half, median + half), signed_rank_p(x),
                    float(np.median(np.abs(x))))


def _finite(p) -> float | None:
    p = float(p)
    return p if math.isfinite(p) else None


def rank_sum_p(a, b) -> float | None:
    """Two-sided p-value of the Wilcoxon rank-sum (Mann-Whitney U) test that ``a`` and ``b`` come
    from distributions with equal medians; None if a set is empty or every value is tied."""
    from scipy import stats
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size == 0 or b.size == 0 or np.ptp(np.concatenate((a, b))) == 0:
        return None
    return _finite(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def signed_rank_p(x) -> float | None:
    """Two-sided p-value of the Wilcoxon signed-rank test that the median of ``x`` is zero; None
    if every value is zero or there are none."""
    from scipy import stats
    x = np.asarray(x, dtype=float)
    if x.size == 0 or not np.any(x != 0):
        return None
    return _finite(stats.wilcoxon(x, zero_method="wilcox", alternative="two-sided").pvalue)


@dataclass(frozen=True)
class Trend:
    n: int
    r2: float | None
    slope: float | None
    intercept: float | None

    def as_json(self) -> dict:
        return {"n": self.n, "r2": self.r2, "slope": self.slope, "intercept": self.intercept}


def trend(measured, predicted) -> Trend:
    """The linear trend of predicted against measured values and its R^2 (None with fewer than
    three points or no spread)."""
    from scipy import stats
    x, y = np.asarray(measured, dtype=float), np.asarray(predicted, dtype=float)
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return Trend(int(x.size), None, None, None)
    fit = stats.linregress(x, y)
    return Trend(int(x.size), _finite(fit.rvalue ** 2), _finite(fit.slope), _finite(fit.intercept))
