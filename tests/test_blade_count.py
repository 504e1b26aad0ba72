"""The blade count read from the fraction (models.blade_count): the count whose window of three holds
the most of the training errors' weight, the fraction's worth where the errors are nil, any blade
count, and Silverman's bandwidth."""
from __future__ import annotations

import numpy as np
import pytest

from rubdx.models.blade_count import CHUNK_RECORDS, CountRule, fit_count_rule, kernel_bandwidth


def _brute_force(rule: CountRule, f: float, n: int) -> int:
    """The count c in 1..n with the most kernel weight on training errors read within one of c (ties:
    the most weight on c itself, then the nearest to f n)."""
    w = np.exp(-0.5 * ((rule.estimates - f) / rule.bandwidth) ** 2)
    k = np.maximum(np.rint(np.clip(f + rule.errors, 0.0, 1.0) * n), 1)
    keys = [(round((w * (np.abs(k - c) <= 1)).sum(), 9), round(w[k == c].sum(), 9), -abs(c - f * n))
            for c in range(1, n + 1)]
    return 1 + max(range(n), key=lambda i: keys[i])


def test_silvermans_bandwidth() -> None:
    """0.9 min(sd, IQR / 1.34) n^-1/5: 0.9 x 10000^-0.2 = 0.1427 for a unit normal; a few far
    outliers widen the sd, not the IQR, so the rule keeps the IQR's."""
    x = np.random.default_rng(0).normal(0.0, 1.0, 10000)
    assert kernel_bandwidth(x) == pytest.approx(0.9 * 10000 ** -0.2, rel=0.03)  # the sample's sd and IQR: 1.4 %
    wide = np.concatenate([x, [1e3, -1e3]])
    assert np.std(wide) > 10 and kernel_bandwidth(wide) == pytest.approx(kernel_bandwidth(x), rel=0.03)


def test_with_no_errors_the_count_is_the_fractions_worth() -> None:
    estimates = np.linspace(0.0, 1.0, 400)
    rule = fit_count_rule(estimates, estimates)
    assert np.all(rule.errors == 0.0)
    for n in (8, 12, 20):
        f = np.random.default_rng(n).uniform(0.02, 1.0, 200)
        np.testing.assert_array_equal(rule.count(f, n), np.clip(np.rint(f * n), 1, n))


def test_a_skewed_error_reads_the_window_with_the_most_truth() -> None:
    """Estimates spread over 0.45-0.55 on 12 blades whose truth lies 0, 2 and 3 blades' worth above
    them for 40, 30 and 30 % of the rows (interleaved): read at 0.5, the window 6-8 holds 70 % of
    the weight, so the count is 7, where the fraction's worth reads 6 (40 % within one) and the
    rounded mean truth 8 (60 %). One and two blades: their ties."""
    estimates = np.random.default_rng(1).uniform(0.45, 0.55, 1000)
    offset = np.select([np.arange(1000) % 10 < 4, np.arange(1000) % 10 < 7], [0.0, 2 / 12], 3 / 12)
    rule = fit_count_rule(estimates, estimates + offset)
    assert 0.001 < rule.bandwidth < 0.05
    assert rule.count(np.array([0.5]), 12)[0] == 7
    # on 2 blades the truth reads 1, 1 and 2 (rint of 1.0, 1.33, 1.5): every window holds it all, and
    # the tie goes to the count that holds the most itself, 1 (70 %)
    assert rule.count(np.array([0.5, 0.5]), np.array([1, 2])).tolist() == [1.0, 1.0]


def test_the_batched_count_is_the_brute_force_one_on_any_blade_count() -> None:
    """More records than a chunk, 6-24 blades each, from a training set of noisy estimates."""
    rng = np.random.default_rng(3)
    truth = rng.uniform(0.0, 1.0, 600)
    estimates = np.clip(truth + rng.normal(0.0, 0.08, 600) + 0.05 * (truth > 0.5), 0.0, 1.0)
    rule = fit_count_rule(estimates, truth)
    f = rng.uniform(0.0, 1.0, CHUNK_RECORDS + 37)
    n = rng.choice([6, 12, 16, 20, 24], len(f))
    f[[5, CHUNK_RECORDS + 3]] = np.nan  # a record with no estimate keeps none
    got = rule.count(f, n)
    read = np.isfinite(f)
    assert got.shape == f.shape and np.all(np.isnan(got[~read])) and np.all((got[read] >= 1) & (got[read] <= n[read]))
    np.testing.assert_array_equal(got[read], [_brute_force(rule, fi, ni) for fi, ni in zip(f[read], n[read])])


def test_a_fraction_far_from_every_training_estimate_reads_the_fractions_worth() -> None:
    """Training estimates all near 0.1 with a narrow kernel: at 0.9 no row weighs anything."""
    estimates = np.random.default_rng(4).normal(0.1, 0.001, 200)
    rule = fit_count_rule(estimates, estimates + 0.2)
    assert rule.count(np.array([0.9]), 12)[0] == 11  # rint(10.8), not the empty window's first count
    assert rule.count(np.array([0.1]), 12)[0] == 4  # near the rows: their +0.2 error, 0.3 x 12 = 3.6
