"""Paired Wilcoxon signed-rank test, Hodges-Lehmann shift and its confidence interval."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from kiterunner.errors import ConfigError
from kiterunner.evaluation.statistics import signed_rank_cdf, paired_wilcoxon, walsh_averages


def test_p_value_is_scipys():
    rng = np.random.default_rng(0)
    b = rng.integers(0, 6, 20).astype(float)
    a = b + rng.integers(-1, 3, 20)  # ties and zero differences, as interventions counts have
    res = paired_wilcoxon(a, b)
    ref = stats.wilcoxon(a, b, zero_method="wilcox", alternative="two-sided")
    assert res["p_value"] == pytest.approx(float(ref.pvalue), rel=1e-12)
    assert res["statistic"] == pytest.approx(float(ref.statistic))
    assert res["n"] == 20 and res["n_nonzero"] == int(np.count_nonzero(a - b))
    assert res["mean_a"] == pytest.approx(a.mean()) and res["mean_b"] == pytest.approx(b.mean())


def test_hodges_lehmann_by_hand():
    # d = a - b = [1, 2, 4]; Walsh averages 1, 1.5, 2.5, 2, 3, 4 -> sorted 1, 1.5, 2, 2.5, 3, 4 -> median 2.25.
    res = paired_wilcoxon([3.0, 5.0, 10.0], [2.0, 3.0, 6.0])
    assert res["median_difference"] == pytest.approx(2.25)
    # n = 3 is too few for any finite 95 % interval (the smallest tail probability is 1/8).
    assert res["ci_low"] == -math.inf and res["ci_high"] == math.inf and res["ci_method"] == "exact"


def test_signed_rank_distribution_matches_brute_force():
    n = 8
    sums = [sum(s) for k in range(n + 1) for s in itertools.combinations(range(1, n + 1), k)]
    brute = np.array([np.mean(np.array(sums) <= k) for k in range(n * (n + 1) // 2 + 1)])
    assert signed_rank_cdf(n) == pytest.approx(brute)


def test_exact_interval_n10_uses_the_tabled_critical_value():
    # n = 10 at 95 %: P(T+ <= 8) = 25/1024 = 0.0244 <= 0.025 < P(T+ <= 9), so C = 9: [W_(9), W_(47)].
    d = np.array([-1.3, 0.4, 1.1, 1.7, 2.2, 2.9, 3.1, 3.8, 4.6, 5.5])
    res = paired_wilcoxon(d, np.zeros(10))
    w = walsh_averages(d)
    assert (res["ci_low"], res["ci_high"]) == (pytest.approx(w[8]), pytest.approx(w[46]))
    assert res["ci_method"] == "exact"
    assert res["ci_coverage"] == pytest.approx(1 - 2 * 25 / 1024)
    assert res["ci_low"] <= res["median_difference"] <= res["ci_high"]


def test_clearly_shifted_sample_excludes_zero():
    rng = np.random.default_rng(1)
    b = rng.normal(10.0, 1.0, 20)
    a = b + 2.0 + rng.normal(0.0, 0.5, 20)
    res = paired_wilcoxon(a, b)
    assert res["p_value"] < 0.001
    assert 0.0 < res["ci_low"] <= res["median_difference"] <= res["ci_high"]
    assert res["median_difference"] == pytest.approx(2.0, abs=0.5)


def test_normal_approximation_above_25():
    rng = np.random.default_rng(2)
    b = rng.normal(0.0, 1.0, 40)
    a = b + rng.normal(0.3, 1.0, 40)
    res = paired_wilcoxon(a, b)
    assert res["ci_method"] == "normal"
    assert res["ci_low"] <= res["median_difference"] <= res["ci_high"]
    # The normal critical value is close to the exact one at this size.
    n, m = 40, 40 * 41 // 2
    c = math.floor(n * (n + 1) / 4 - 1.959964 * math.sqrt(n * (n + 1) * (2 * n + 1) / 24))
    w = walsh_averages(a - b)
    assert (res["ci_low"], res["ci_high"]) == (pytest.approx(w[c - 1]), pytest.approx(w[m - c]))


def test_all_equal_gives_p_one_and_zero_width_interval():
    for n in (3, 20):
        x = np.arange(n, dtype=float)
        res = paired_wilcoxon(x, x.copy())
        assert res["p_value"] == 1.0 and res["statistic"] == 0.0
        assert res["median_difference"] == 0.0 and res["ci_low"] == 0.0 and res["ci_high"] == 0.0


@pytest.mark.parametrize("a,b,match", [([1.0, 2.0], [1.0], "same length"), ([], [], "at least one"),
                                       ([1.0, math.nan], [1.0, 2.0], "finite"),
                                       ([1.0, 2.0], [1.0, math.inf], "finite")])
def test_bad_samples_refused(a, b, match):
    with pytest.raises(ConfigError, match=match):
        paired_wilcoxon(a, b)


def test_bad_confidence_refused():
    with pytest.raises(ConfigError, match="confidence"):
        paired_wilcoxon([1.0, 2.0], [0.0, 0.0], confidence=1.0)
