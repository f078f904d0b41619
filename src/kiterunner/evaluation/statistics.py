"""Paired comparison of two methods on one metric, as in the paper's Table II: the Wilcoxon signed-rank test and the
distribution-free confidence interval of the location shift (Hodges-Lehmann) it goes with.

The interval is the one of Hollander & Wolfe (Nonparametric Statistical Methods, sec. 3.3): with the M = n(n+1)/2
Walsh averages (d_i + d_j) / 2, i <= j, of the differences d = a - b in increasing order, it is
[W_(C), W_(M+1-C)], where C - 1 is the largest k with P(T+ <= k) <= (1 - confidence) / 2 under the null hypothesis.
P is the exact distribution of the signed-rank statistic T+ for n <= 25 (its coverage, at least `confidence`, is
returned) and the normal approximation above. Both assume continuous differences; with ties (interval counts) the
coverage is approximate. Unlike the test (zero_method="wilcox" drops zero differences), the interval uses all n
differences, zeros included, as the estimate of the shift should.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from kiterunner.errors import ConfigError

EXACT_MAX_N = 25


def signed_rank_cdf(n: int) -> np.ndarray:
    """P(T+ <= k) for k = 0..n(n+1)/2 under the null: T+ is the sum of a uniformly random subset of {1..n}."""
    counts = np.zeros(n * (n + 1) // 2 + 1, dtype=np.int64)
    counts[0] = 1
    for r in range(1, n + 1):
        counts[r:] = counts[r:] + counts[:-r].copy()
    return np.cumsum(counts) / 2.0 ** n


def walsh_averages(d: np.ndarray) -> np.ndarray:
    """All (d_i + d_j) / 2 with i <= j, sorted."""
    i, j = np.triu_indices(len(d))
    return np.sort((d[i] + d[j]) / 2.0)


def shift_interval(d: np.ndarray, confidence: float) -> tuple[float, float, str, float]:
    """(low, high, method, coverage) of the distribution-free interval of the location shift of `d`; (-inf, inf)
    where n is too small for any finite interval at this confidence (n <= 5 at 95 %)."""
    n = len(d)
    m = n * (n + 1) // 2
    alpha_half = (1.0 - confidence) / 2.0
    if n <= EXACT_MAX_N:
        cdf = signed_rank_cdf(n)
        c = int(np.count_nonzero(cdf <= alpha_half))  # cdf increases, so this is 1 + the largest such k
        method, coverage = "exact", (1.0 - 2.0 * cdf[c - 1]) if c else 1.0
    else:
        z = stats.norm.ppf(1.0 - alpha_half)
        c = max(1, math.floor(n * (n + 1) / 4.0 - z * math.sqrt(n * (n + 1) * (2 * n + 1) / 24.0)))
        method, coverage = "normal", confidence
    if c == 0:
        return -math.inf, math.inf, method, coverage
    w = walsh_averages(d)
    return float(w[c - 1]), float(w[m - c]), method, float(coverage)


def paired_wilcoxon(a, b, confidence: float = 0.95) -> dict:
    """Two-sided Wilcoxon signed-rank test of a against b (paired; differences a - b), with the Hodges-Lehmann
    estimate of the shift a - b and its confidence interval (see the module docstring).

    Returns n, n_nonzero, statistic (scipy's: the smaller of T+ and T-), p_value, median_difference, ci_low,
    ci_high, ci_method ("exact" or "normal"), ci_coverage, mean_a, mean_b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or b.ndim != 1 or len(a) != len(b):
        raise ConfigError(f"paired samples must be 1-D and of the same length, got shapes {a.shape} and {b.shape}")
    if len(a) < 1:
        raise ConfigError("paired samples must hold at least one pair")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ConfigError("paired samples must be finite")
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float)) or not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence must be within (0, 1), got {confidence!r}")
    d = a - b
    nonzero = int(np.count_nonzero(d))
    low, high, method, coverage = shift_interval(d, confidence)
    if nonzero == 0:  # scipy refuses; there is no evidence of a difference and the shift is exactly 0
        statistic, p_value, low, high = 0.0, 1.0, 0.0, 0.0
    else:
        res = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided")
        statistic, p_value = float(res.statistic), float(res.pvalue)
    return {"n": len(d), "n_nonzero": nonzero, "statistic": statistic, "p_value": p_value,
            "median_difference": float(np.median(walsh_averages(d))), "ci_low": low, "ci_high": high,
            "ci_method": method, "ci_coverage": coverage, "mean_a": float(a.mean()), "mean_b": float(b.mean())}
