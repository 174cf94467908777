"""Statistics of the reports, one place: Wilson intervals, value-seeded bootstraps, the ratio of
pooled sums over resampled rows, the sign test, Wilcoxon signed-rank, t intervals
(tests/python/test_stats.py holds them to scipy), and the excess kurtosis the run's calibration
metrics use (the library's own, through _core)."""
import math


def wilson(k, n, z=1.959964):
    """95 % Wilson score interval of k successes in n trials."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def wilson_cell(k, n):
    """'k/n [lo-hi]': k successes in n with their 95 % Wilson interval, as the closed-loop tables print it."""
    lo, hi = wilson(k, n)
    return f"{k}/{n} [{lo:.2f}-{hi:.2f}]"


def mean_sd(values):
    """'mean +- sd' (the sample sd) of the values to one decimal; '-' for fewer than two."""
    import numpy as np

    v = np.asarray(values, float)
    return f"{v.mean():.1f} +- {v.std(ddof=1):.1f}" if v.size > 1 else "-"


def bootstrap_mean(values, rng=None, resamples=2000):
    """Mean of values and its 95 % percentile-bootstrap interval (nan when empty).

    rng None: the resamples are drawn from a generator seeded by the values themselves (SHA-256 of
    their bytes), so the same values always give the same interval, whatever the report computed
    before them; a shared generator makes every later interval move when one earlier count does.
    """
    import hashlib
    import numpy as np

    v = np.asarray(values, float)
    if v.size == 0:
        return (float("nan"), float("nan"), float("nan"))
    if rng is None:
        rng = np.random.default_rng(int.from_bytes(hashlib.sha256(v.tobytes()).digest()[:8], "little"))
    idx = rng.integers(0, v.size, size=(resamples, v.size))
    m = v[idx].mean(axis=1)
    return (float(v.mean()), float(np.percentile(m, 2.5)), float(np.percentile(m, 97.5)))


def bootstrap_ratio_of_sums(numerators, denominator, rng, resamples=2000):
    """For each numerator, sum(num) / sum(den) over the rows (axis 0; vector-valued rows give one
    ratio per component) and its 95 % percentile-bootstrap interval, the rows resampled with
    replacement: one draw of row indices from `rng`, shared by every numerator. Returns a list
    of (point, lo, hi), arrays of the rows' shape."""
    import numpy as np

    den = np.asarray(denominator, float)
    nums = [np.asarray(n, float) for n in numerators]
    idx = rng.integers(0, len(den), size=(resamples, len(den)))
    out = []
    for num in nums:
        boot = np.array([num[i].sum(0) / den[i].sum(0) for i in idx])
        out.append((num.sum(0) / den.sum(0), np.percentile(boot, 2.5, axis=0), np.percentile(boot, 97.5, axis=0)))
    return out


def excess_kurtosis(values):
    """m4 / m2^2 - 3 of the finite values, moments about their mean; nan for fewer than 2 or a zero
    m2 (control/calibration.hpp's excess_kurtosis, which metrics.json's z_kurtosis uses)."""
    from . import _core

    return _core.excess_kurtosis([float(v) for v in values])


def sign_test(pos, neg):
    """Exact two-sided sign test (binomial, p = 1/2) of pos against neg (ties left out)."""
    n = pos + neg
    if n == 0:
        return 1.0
    k = min(pos, neg)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def bootstrap_ratio_of_means(before, after, resamples=2000):
    """mean(after) / mean(before) over paired values, and its 95 % paired percentile-bootstrap
    interval (the pairs resampled together), drawn from a generator seeded by the values."""
    import hashlib
    import numpy as np

    a, b = np.asarray(before, float), np.asarray(after, float)
    if a.size == 0 or a.size != b.size:
        return (float("nan"), float("nan"), float("nan"))
    seed = int.from_bytes(hashlib.sha256(a.tobytes() + b.tobytes()).digest()[:8], "little")
    idx = np.random.default_rng(seed).integers(0, a.size, size=(resamples, a.size))
    r = b[idx].mean(axis=1) / a[idx].mean(axis=1)
    return (float(b.mean() / a.mean()), float(np.percentile(r, 2.5)), float(np.percentile(r, 97.5)))


def t_interval(values, level=0.95):
    """Mean of values and its Student-t interval over them (n - 1 degrees of freedom): the spread
    over seeds of a figure measured once per seed. nan bounds for fewer than 2 values."""
    import numpy as np
    from scipy import stats as st

    v = np.asarray(values, float)
    if v.size == 0:
        return (float("nan"), float("nan"), float("nan"))
    m = float(v.mean())
    if v.size < 2:
        return (m, float("nan"), float("nan"))
    h = float(st.t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return (m, m - h, m + h)


def wilcoxon(a, b):
    """Two-sided Wilcoxon signed-rank p-value of paired a - b (zero differences left out;
    scipy's exact distribution for small n without ties, its normal approximation otherwise).
    1.0 when every difference is 0."""
    import numpy as np
    from scipy import stats as st

    d = np.asarray(a, float) - np.asarray(b, float)
    d = d[d != 0]
    if d.size == 0:
        return 1.0
    return float(st.wilcoxon(d).pvalue)
