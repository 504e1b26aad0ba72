"""``models.importance.permutation_importance``: scikit-learn's permutation importance, read in
batches."""
from __future__ import annotations

import numpy as np
import pytest
from sklearn.inspection import permutation_importance as sklearn_importance
from sklearn.linear_model import LogisticRegression

from rubdx.models import importance
from rubdx.models.baselines import classifier_pipeline
from rubdx.models.importance import permutation_importance
from tests.conftest import load_conf


def _data(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 7))
    y = (X[:, 0] > 0).astype(int) + 2 * (X[:, 3] > 0.3)  # four classes read off columns 0 and 3
    return X, y


@pytest.mark.parametrize("name", ["logreg", "svm", "hgb"])
@pytest.mark.parametrize("batch_values", [2 * 60 * 5 * 7, 20 * 7])
def test_the_importances_are_scikit_learns(name, batch_values, monkeypatch) -> None:
    """``rubdx train``'s own pipelines (conf/model: the scaled logistic regression, the calibrated
    SVC, hgb): the same permutations and scores as sklearn.inspection.permutation_importance, read
    two columns' copies a call, or (a set too large for one column's copies) one copy at a time in
    chunks of 20 rows; the two columns the labels come from weigh most."""
    X, y = _data()
    model = classifier_pipeline(load_conf("model", name), seed=0).fit(X, y)
    want = sklearn_importance(model, X, y, scoring="f1_macro", n_repeats=5, random_state=7, n_jobs=1).importances_mean
    monkeypatch.setattr(importance, "BATCH_VALUES", batch_values)
    calls = []
    real = importance._predict
    monkeypatch.setattr(importance, "_predict", lambda m, x: calls.append(len(x)) or real(m, x))
    got = permutation_importance(model, X, y, n_repeats=5, random_state=7)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert set(np.argsort(got)[-2:]) == {0, 3} and got[0] > 0.1 and got[3] > 0.1
    # after the baseline's call on X: 7 columns as 2 + 2 + 2 + 1 columns' copies, or 7 x 5 copies in 3 chunks each
    assert calls[0] == 60 and calls[1:] == ([600, 600, 600, 300] if batch_values > 1000 else [20] * 105)


def test_each_repeat_shuffles_the_last_one_again() -> None:
    cols = importance.permuted_columns(np.arange(10.0), seed=3, n_repeats=3)
    rs, idx = np.random.RandomState(3), np.arange(10)
    rs.shuffle(idx)
    first = idx.copy()
    rs.shuffle(idx)
    np.testing.assert_array_equal(cols[0], np.arange(10.0)[first])
    np.testing.assert_array_equal(cols[1], cols[0][idx])
    assert all(sorted(c) == list(range(10)) for c in cols)


def test_no_rows_are_refused() -> None:
    with pytest.raises(ValueError, match="needs rows"):
        permutation_importance(LogisticRegression(), np.empty((0, 3)), np.empty(0))


def test_macro_f1_is_scikit_learns_for_every_copy() -> None:
    """Labels only in the truth, only in a copy's predictions, or in neither copy: f1_score's
    macro-F1 over the labels of y and that copy."""
    from sklearn.metrics import f1_score

    rng = np.random.default_rng(1)
    y = rng.integers(0, 3, 40)  # label 3 never true
    pred = rng.integers(0, 4, (6, 40))
    pred[0] = 1  # one label predicted only
    pred[1] = y  # perfect
    got = importance.macro_f1(y, pred)
    want = [f1_score(y, p, average="macro") for p in pred]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert got[1] == 1.0
    names = np.array(["normal", "unbalance"])[rng.integers(0, 2, 40)]
    flip = np.where(rng.random(40) < 0.3, "light_rub", names)
    assert importance.macro_f1(names, flip[None])[0] == pytest.approx(f1_score(names, flip, average="macro"), abs=1e-15)
