"""Light or severe parted by the estimated contact fraction (models.rub_split): the contract's
boundary at 0.5, a logistic fitted on out-of-fold estimates, and older models unchanged."""
from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.special import expit

from rubdx.classes import CLASS_ID
from rubdx.models.rub_split import BOUNDARY, SPLIT_FOLDS, fit_rub_split, out_of_fold, severe_given_rub, split_rubs
from rubdx.models.severity import PROFILE_SIZE, fit_severity

LIGHT, SEVERE = CLASS_ID["light_rub"], CLASS_ID["severe_rub"]
BAND = (1000.0, 8000.0)


def test_the_split_keeps_normal_unbalance_and_the_rub_probability() -> None:
    proba = np.array([[0.1, 0.2, 0.6, 0.1], [0.0, 0.0, 0.1, 0.9], [0.7, 0.3, 0.0, 0.0]])
    out = split_rubs(proba, np.array([0.9, 0.1, 0.9]), (20.0, 0.0))
    assert out[:, :2] == pytest.approx(proba[:, :2])
    assert out[:, 2:].sum(axis=1) == pytest.approx(proba[:, 2:].sum(axis=1))
    assert out[0, SEVERE] > 0.69 and out[1, LIGHT] > 0.98  # the fraction decides, not the classifier
    assert out[2] == pytest.approx(proba[2])  # no rub probability, nothing to part
    # the boundary: at f = 0.5 with no intercept the two are even; the intercept moves it
    assert severe_given_rub(np.array([BOUNDARY]), (20.0, 0.0)) == pytest.approx([0.5])
    assert severe_given_rub(np.array([0.55]), (20.0, -1.0)) == pytest.approx([0.5])
    q = severe_given_rub(np.linspace(0, 1, 11), (8.0, 0.3))
    assert np.all(np.diff(q) > 0)


def test_the_logistic_recovers_a_known_slope_and_intercept() -> None:
    rng = np.random.default_rng(3)
    f = rng.uniform(0.0, 1.0, 20000)
    severe = rng.uniform(size=f.size) < expit(12.0 * (f - BOUNDARY) + 0.7)
    slope, intercept = fit_rub_split(f, severe)
    assert slope == pytest.approx(12.0, rel=0.08)
    assert intercept == pytest.approx(0.7, abs=0.1)
    with pytest.raises(ValueError, match="both light and severe"):
        fit_rub_split(f, np.ones(f.size, bool))


def test_out_of_fold_estimates_keep_a_records_copies_together() -> None:
    """Five identical copies of each record and a target no feature predicts: a 1-nearest-neighbour
    regressor given a copy of the record it estimates would return its target exactly; grouped by
    record, it never sees one."""
    from sklearn.neighbors import KNeighborsRegressor

    rng = np.random.default_rng(0)
    n, copies = 60, 5
    X = np.tile(rng.standard_normal((n, 3)), (copies, 1))
    y = np.tile(rng.uniform(size=n), copies)
    groups = np.tile(np.arange(n), copies)
    strata = np.tile(np.arange(n) % 2 == 0, copies)
    oof = out_of_fold(lambda: KNeighborsRegressor(1), X, y, groups, strata, seed=0)
    assert np.mean(np.isclose(oof, y)) < 0.05
    ungrouped = out_of_fold(lambda: KNeighborsRegressor(1), X, y, np.arange(n * copies), strata, seed=0)
    assert np.mean(np.isclose(ungrouped, y)) > 0.95  # what leaking copies would look like


def _rubs(n_records: int, copies: int, seed: int):
    """Rub rows whose profile's first value is the contact fraction (plus noise) and whose features
    say nothing; light below 0.5, severe above."""
    rng = np.random.default_rng(seed)
    fraction = np.tile(rng.uniform(0.02, 1.0, n_records), copies)
    P = np.column_stack([fraction + rng.normal(0, 0.05, fraction.size),
                         rng.standard_normal((fraction.size, PROFILE_SIZE - 1))])
    F = rng.standard_normal((fraction.size, 2))
    labels = np.where(fraction > BOUNDARY, SEVERE, LIGHT)
    groups = np.tile(np.arange(n_records), copies)
    return F, P, labels, fraction, groups


def test_a_model_whose_classifier_cannot_part_light_from_severe_is_parted_by_its_fraction() -> None:
    from sklearn.dummy import DummyClassifier

    F, P, labels, fraction, groups = _rubs(200, 3, 1)
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0, P, BAND, groups)
    slope, intercept = model.rub_split
    assert slope > 10.0 and abs(intercept) < 1.0  # a sharp split near the contract's 0.5
    probe = np.zeros((2, PROFILE_SIZE))
    probe[:, 0] = [0.2, 0.8]
    f_est, _ = model.severity(np.zeros((2, 2)), 12, probe)
    undecided = np.tile([0.1, 0.1, 0.4, 0.4], (2, 1))  # a classifier's even light/severe
    proba = model.split_proba(undecided, f_est)
    assert np.argmax(proba, axis=1).tolist() == [LIGHT, SEVERE]
    assert np.all(proba[:, 2:].max(axis=1) > 0.75)
    assert proba.sum(axis=1) == pytest.approx([1.0, 1.0])
    older = copy.deepcopy(model)
    del older.rub_split  # a model saved before the split: the classifier's probabilities as they were
    assert older.split_proba(undecided, f_est) == pytest.approx(undecided)


def test_without_enough_records_of_each_rub_class_there_is_no_split() -> None:
    from sklearn.dummy import DummyClassifier

    F, P, labels, fraction, groups = _rubs(40, 2, 2)
    keep = (labels == LIGHT) | (groups < 40)
    severe_records = np.unique(groups[labels == SEVERE])
    few = keep & ~((labels == SEVERE) & ~np.isin(groups, severe_records[: SPLIT_FOLDS - 1]))
    model = fit_severity(DummyClassifier().fit(F[few], labels[few]), F[few], labels[few], fraction[few], 0, P[few],
                         BAND, groups[few])
    assert model.rub_split is None
    no_groups = fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0, P, BAND)
    assert no_groups.rub_split is None


def test_the_count_rule_holds_the_out_of_fold_fractions_of_the_split() -> None:
    """fit_severity's count rule (models.blade_count) holds the regressor's out-of-fold estimate of
    every rub row (rub_split.out_of_fold on the split's folds and seed, the regressor's own settings)
    and its error; the fitted regressor's own in-sample estimates would be closer to the truth."""
    from sklearn.base import clone
    from sklearn.dummy import DummyClassifier

    F, P, labels, fraction, groups = _rubs(200, 3, 1)
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0, P, BAND, groups)
    X = np.column_stack([F, P])
    oof = out_of_fold(lambda: clone(model.fraction_regressor), X, fraction, groups, labels == SEVERE, 0)
    np.testing.assert_array_equal(model.count_rule.estimates, oof)
    np.testing.assert_allclose(model.count_rule.errors, fraction - oof)
    in_sample = model.fraction_regressor.predict(X)
    assert np.mean(np.abs(fraction - in_sample)) < 0.8 * np.mean(np.abs(model.count_rule.errors))
