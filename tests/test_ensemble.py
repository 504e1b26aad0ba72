"""``rubdx predict model=[A,B]``: two models read as one (``rubdx.models.ensemble``), and where they
disagree (issues 15 and 17)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rubdx.classes import CLASSES
from rubdx.commands.cli import compose
from rubdx.commands.predict import predict
from rubdx.commands.train import train
from rubdx.errors import ConfigError, ModelError
from rubdx.models.domain import TrainingDomain
from rubdx.models.ensemble import EnsembleModel, combine
from rubdx.models.predict import _record_proba

P = [f"p_{c}" for c in CLASSES]


@pytest.fixture(scope="module")
def store(logreg_model) -> str:
    return logreg_model[1]


@pytest.fixture(scope="module")
def members(train_dataset: Path, logreg_model, store: str, tmp_path_factory) -> tuple[str, str]:
    """A baseline and the CNN (two epochs) trained on the same data."""
    runs = tmp_path_factory.mktemp("cnn_runs")
    logreg = logreg_model[0]
    cnn = train(compose("train", [f"data={train_dataset}", "model=cnn1d", f"tracking_uri={store}",
                                  "model.training.epochs=2", f"model.checkpoint_dir={runs}"]))
    return logreg, cnn


def _table(model, data: Path, store: str, out: Path) -> pd.DataFrame:
    assert predict(compose("predict", [f"model={model}", f"input={data}", f"out={out}",
                                       f"tracking_uri={store}"])) == 0
    return pd.read_csv(out, keep_default_na=False)


def test_the_ensemble_is_the_normalised_product_of_its_members(members, store, other_seed_dataset, tmp_path) -> None:
    """Per record: the ensemble's probabilities are ``combine`` of the members' own (the mean of
    log-probabilities commutes with the windows' mean), each member's label is what it says alone,
    ``models_disagree`` is true exactly where those labels differ, and the severity estimates come
    from the baseline (the CNN has none)."""
    logreg, cnn = members
    alone = [_table(u, other_seed_dataset, store, tmp_path / f"m{k}.csv") for k, u in enumerate(members)]
    both = _table(f"[{logreg},{cnn}]", other_seed_dataset, store, tmp_path / "both.csv")
    assert list(both["file"]) == list(alone[0]["file"]) == list(alone[1]["file"])
    expected = combine([t[P].to_numpy(float) for t in alone])
    np.testing.assert_allclose(both[P].to_numpy(float), expected, atol=1e-6)
    assert list(both["label"]) == [CLASSES[i] for i in expected.argmax(axis=1)]
    assert list(both["member_labels"]) == [f"logreg: {a}; cnn1d: {b}" for a, b in
                                           zip(alone[0]["label"], alone[1]["label"])]
    differ = (alone[0]["label"] != alone[1]["label"]).to_numpy()
    assert both["models_disagree"].astype(str).eq("True").to_numpy().tolist() == differ.tolist()
    same = (both["label"] == alone[0]["label"]).to_numpy()
    assert same.any()
    np.testing.assert_allclose(both.loc[same, "est_contact_fraction"].astype(float),
                               alone[0].loc[same, "est_contact_fraction"].astype(float), atol=1e-9)
    assert both["evidence"].str.contains("BPF").all()  # the baseline's evidence
    assert "member_labels" not in alone[0].columns  # a single model's table keeps the contract's columns


def test_combine_is_the_windows_rule_on_numbers() -> None:
    a = np.array([[0.7, 0.1, 0.1, 0.1], [0.25, 0.25, 0.25, 0.25]])
    b = np.array([[0.1, 0.7, 0.1, 0.1], [0.97, 0.01, 0.01, 0.01]])
    c = combine([a, b])
    np.testing.assert_allclose(c.sum(axis=1), 1.0)
    g = np.sqrt(a * b)
    np.testing.assert_allclose(c, g / g.sum(axis=1, keepdims=True))
    assert c[0, 0] == pytest.approx(c[0, 1])  # each member sure of another class: a tie
    for r in range(2):  # two models of a recording pool as two windows of it do
        np.testing.assert_allclose(_record_proba(np.stack([a[r], b[r]])), c[r], rtol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        combine([a, b[:1]])


@dataclass
class _Member:
    uri: str
    domain: TrainingDomain
    metadata: dict


def _domain(fs: float, n: int, min_samples: int) -> TrainingDomain:
    return TrainingDomain.of_records(np.array([30.0, 40.0]), np.array([12, 12]), np.array([-1.0, 0.0]), fs, n,
                                     min_samples=min_samples)


def test_members_of_another_rate_or_record_length_are_refused() -> None:
    a = _Member("a", _domain(20480.0, 20480, 4096), {"model": "hgb"})
    with pytest.raises(ModelError, match="share the rate and record length"):
        EnsembleModel([a, _Member("b", _domain(25600.0, 25600, 2048), {"model": "cnn1d"})])
    with pytest.raises(ModelError, match="two or more"):
        EnsembleModel([a])
    ens = EnsembleModel([a, _Member("c", _domain(20480.0, 20480, 2048), {"model": "cnn1d"})])
    assert ens.domain.min_samples == 4096 and ens.metadata["model"] == "hgb+cnn1d" and ens.uri == "a,c"


def test_a_list_of_one_or_a_repeated_model_is_refused(tmp_path) -> None:
    np.save(tmp_path / "r.npy", np.zeros(20480))
    for spec in ("[runs:/a/model]", "[runs:/a/model,runs:/a/model]"):
        with pytest.raises(ConfigError, match="two or more different"):
            predict(compose("predict", [f"model={spec}", f"input={tmp_path}", f"out={tmp_path / 'o.csv'}"]))


def test_members_with_the_same_feature_step_compute_it_once(members, store, other_seed_dataset, monkeypatch) -> None:
    """An ensemble's members read one frame's features and severity profiles once when their feature
    steps hold the same state (``loading._inputs``): a copy reuses them, the same numbers; a step
    with another setting computes its own; a model read with the shared inputs says what it says
    alone."""
    import copy

    from rubdx.dataset import Dataset
    from rubdx.models.loading import _inputs, load_model
    from rubdx.models.signatures import SLOTS_RINGING

    model = load_model(members[0], store)
    features, regressors = model.severity_steps()
    data = Dataset(other_seed_dataset)
    frame = data.frame(data.records.iloc[:6])
    alone = model.predict_proba(frame)
    calls: list[int] = []
    transform = type(features).transform
    monkeypatch.setattr(type(features), "transform", lambda self, X: calls.append(1) or transform(self, X))
    shared: dict = {}
    F, profiles, slots = _inputs(frame, features, regressors, shared)
    F_twin, profiles_twin, slots_twin = _inputs(frame, copy.deepcopy(features), regressors, shared)
    assert len(calls) == 1 and F_twin is F and profiles_twin is profiles and slots_twin is slots
    assert len(slots) == len(frame)  # the per-slot networks' inputs, computed once too
    other = copy.deepcopy(features)
    other.floor_snr = 2.0 * features.floor_snr  # the sideband count's threshold
    F_other, profiles_other, slots_other = _inputs(frame, other, regressors, shared)
    assert len(calls) == 2 and F_other is not F and profiles_other is profiles and slots_other is slots
    np.testing.assert_array_equal(F, transform(features, frame))
    np.testing.assert_allclose(model.predict_proba(frame, shared), alone, rtol=0, atol=0)
    with pytest.raises(ValueError, match="one frame"):
        _inputs(frame.iloc[:3], features, regressors, shared)
    # through the ensemble: a second load of the model, made to part light from severe by the
    # fraction (a tiny dataset gives too few rubs to fit that split) so that its probabilities
    # read the features too, takes them from the first member
    twin = load_model(members[0], store)
    twin.severity_steps()[1].rub_split = (10.0, 0.0)
    calls.clear()
    probas, named, _ = EnsembleModel([model, twin]).predict_members(frame)
    assert len(calls) == 1
    np.testing.assert_array_equal(probas[0], alone)
    np.testing.assert_array_equal(named.drop(columns=SLOTS_RINGING).to_numpy(), F)
    assert not np.array_equal(probas[1], alone)  # the twin's own split, read from the shared features
