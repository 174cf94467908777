"""pytest: the package's statistics (dropout_mpc.stats) against scipy's, where scipy has them."""
import math

import numpy as np
import pytest
from scipy import stats as st

from dropout_mpc import stats


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (17, 20), (160, 320), (1, 1)])
def test_wilson_is_scipys_wilson_interval(k, n):
    want = st.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = stats.wilson(k, n)
    assert lo == pytest.approx(want.low, abs=1e-6) and hi == pytest.approx(want.high, abs=1e-6)


def test_wilson_of_no_trials_is_nan():
    assert all(math.isnan(v) for v in stats.wilson(0, 0))


@pytest.mark.parametrize("pos, neg", [(0, 0), (1, 0), (7, 2), (3, 3), (12, 1), (40, 55)])
def test_sign_test_is_scipys_exact_binomial_test(pos, neg):
    want = 1.0 if pos + neg == 0 else st.binomtest(pos, pos + neg, 0.5).pvalue
    assert stats.sign_test(pos, neg) == pytest.approx(want, rel=1e-12)


def test_t_interval_is_scipys():
    v = np.array([0.91, 1.04, 0.97, 1.10, 0.88, 0.95])
    m, lo, hi = stats.t_interval(v)
    want = st.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=st.sem(v))
    assert m == pytest.approx(v.mean()) and (lo, hi) == pytest.approx(want, rel=1e-12)
    assert math.isnan(stats.t_interval([1.0])[1])


def test_wilcoxon_is_scipys_and_leaves_out_ties_at_zero():
    a = np.array([1.2, 0.4, 2.2, 0.9, 1.6, 0.3, 1.1, 0.7])
    b = np.array([1.0, 0.4, 1.5, 1.0, 1.1, 0.1, 0.6, 0.9])
    d = (a - b)[a != b]
    assert stats.wilcoxon(a, b) == pytest.approx(st.wilcoxon(d).pvalue, rel=1e-12)
    assert stats.wilcoxon(a, a) == 1.0


def test_the_bootstrap_is_seeded_by_its_values_and_agrees_with_scipys():
    rng = np.random.default_rng(3)
    v = rng.exponential(1.0, 200)
    m, lo, hi = stats.bootstrap_mean(v)
    assert (m, lo, hi) == stats.bootstrap_mean(v.copy())  # the same values, the same interval
    assert stats.bootstrap_mean(v[::-1])[1:] != (lo, hi)  # other bytes, other resamples
    ref = st.bootstrap(
        (v,),
        np.mean,
        confidence_level=0.95,
        method="percentile",
        n_resamples=20000,
        random_state=np.random.default_rng(0),
    ).confidence_interval
    se = v.std(ddof=1) / math.sqrt(v.size)
    assert abs(lo - ref.low) < 0.1 * se and abs(hi - ref.high) < 0.1 * se  # 2000 resamples: Monte-Carlo error
    assert lo < m < hi


def test_the_paired_ratio_bootstrap_resamples_pairs_together():
    before = np.array([10.0, 20.0, 30.0, 40.0])
    assert stats.bootstrap_ratio_of_means(before, 2 * before) == (2.0, 2.0, 2.0)  # every resample: exactly 2
    r, lo, hi = stats.bootstrap_ratio_of_means(before, before + np.array([1.0, -1.0, 2.0, 0.0]))
    assert lo <= r <= hi and r == pytest.approx(102 / 100)
    assert all(math.isnan(x) for x in stats.bootstrap_ratio_of_means([1.0], [1.0, 2.0]))


def test_known_values():
    assert stats.sign_test(3, 10) == 0.09228515625 and stats.sign_test(10, 0) == 0.001953125
    assert stats.bootstrap_mean([1, 2, 3, 4], np.random.default_rng(0)) == (2.5, 1.5, 3.5)


def test_excess_kurtosis_is_scipys_of_the_finite_values():
    rng = np.random.default_rng(3)
    for v in (rng.normal(size=200), rng.standard_t(4, size=500), rng.uniform(size=50)):
        got = stats.excess_kurtosis([*v, float("nan"), float("inf")])
        assert got == pytest.approx(st.kurtosis(v, fisher=True, bias=True), rel=1e-10)
    assert math.isnan(stats.excess_kurtosis([1.0])) and math.isnan(stats.excess_kurtosis([2.0, 2.0, 2.0]))


def test_bootstrap_ratio_of_sums_pools_rows_and_shares_one_draw():
    """The point is the pooled ratio per component; every resample is a ratio of pooled sums over
    the same rows for each numerator; a constant ratio has a zero-width interval."""
    rng = np.random.default_rng(0)
    den = rng.integers(5, 20, size=(30, 3)).astype(float)
    a, b = den * 0.7, rng.uniform(size=(30, 3)) * den
    (pa, la, ha), (pb, lb, hb) = stats.bootstrap_ratio_of_sums([a, b], den, np.random.default_rng(1), resamples=500)
    assert np.allclose(pa, 0.7) and np.allclose(la, 0.7) and np.allclose(ha, 0.7)
    assert np.allclose(pb, b.sum(0) / den.sum(0))
    idx = np.random.default_rng(1).integers(0, 30, size=(500, 30))  # the same draw, by hand
    boot = np.array([b[i].sum(0) / den[i].sum(0) for i in idx])
    assert np.allclose(lb, np.percentile(boot, 2.5, axis=0)) and np.allclose(hb, np.percentile(boot, 97.5, axis=0))
    assert np.all(lb < pb) and np.all(pb < hb)


def test_wilson_cell_and_mean_sd_print_the_tables_cells():
    lo, hi = stats.wilson(7, 10)
    assert stats.wilson_cell(7, 10) == f"7/10 [{lo:.2f}-{hi:.2f}]" == "7/10 [0.40-0.89]"
    assert stats.mean_sd([9.0, 11.0]) == "10.0 +- 1.4" and stats.mean_sd([3.0]) == "-" and stats.mean_sd([]) == "-"
