"""`rubdx train` / `rubdx evaluate` for the baselines, tracked in a real MLflow store."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import mlflow
import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from rubdx.models.loading import ModelError, load_model
from rubdx.commands.evaluate import evaluate
from rubdx.commands.train import settings, train
from rubdx.models.train import predict_dataset
from rubdx.classes import CLASSES
from rubdx.commands.cli import compose
from rubdx.dataset import Dataset
from rubdx.models.splits import split_records

RUBDX = [sys.executable, "-m", "rubdx"]


NO_COPIES = ["augment.noise_copies=0", "augment.severity_copies=0"]  # for tests of the plumbing, not the fit


def _cfg(data: Path, store: str, model: str = "logreg", *extra: str) -> dict:
    return compose("train", [f"data={data}", f"model={model}", f"tracking_uri={store}", *extra])


@pytest.fixture(scope="module")
def store(logreg_model) -> str:
    """The store of the session's logistic regression (conftest ``logreg_model``), which these tests
    read as a training run: the runs they add are found by their model URI, never counted."""
    return logreg_model[1]


@pytest.fixture(scope="module")
def logreg_uri(logreg_model) -> str:
    """``rubdx train data=<train_dataset> model=logreg``: the session's one logistic regression."""
    return logreg_model[0]


@pytest.mark.parametrize("model", ["svm", "rf", "hgb"])
def test_every_baseline_trains_and_beats_chance_on_held_out_records(train_dataset, store, model) -> None:
    uri = train(_cfg(train_dataset, store, model))
    run = MlflowClient(store).get_run(uri.split("/")[1])
    # 12 records per class, 2 of them held out per class: a working model separates most
    assert run.data.metrics["test_macro_f1"] >= 0.6
    assert run.data.metrics["test_accuracy"] >= 0.6


def test_a_run_logs_config_dataset_metrics_figures_and_model(logreg_uri: str, store: str, train_dataset) -> None:
    client = MlflowClient(store)
    run = client.get_run(logreg_uri.split("/")[1])
    m = run.data.metrics
    for key in ["val_macro_f1", "test_macro_f1", "test_accuracy", "test_log_loss"] + [
            f"test_{k}_{c}" for c in CLASSES for k in ("precision", "recall", "f1")]:
        assert key in m, key
    # logistic regression on these features separates the classes beyond the level alone (0.48-0.52
    # on such records, tests/test_cnn.py); on this 48-record set's 8 test records it measured 1.00
    # without noisy training copies, 0.87 with 2 at -5..20 dB and 0.67 with the default 4 at -10..20 dB
    assert m["test_macro_f1"] >= 0.6
    assert run.data.params["model.name"] == "logreg"
    manifest_hash = Dataset(train_dataset).identity()["manifest_sha256"]
    assert run.data.params["training.dataset.manifest_sha256"] == manifest_hash
    assert run.inputs.dataset_inputs and run.inputs.dataset_inputs[0].dataset.digest == manifest_hash[:16]
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"test_confusion_matrix.png", "val_confusion_matrix.png", "feature_importances.json",
            "test_metrics.json"} <= artifacts
    cm = json.loads(Path(mlflow.artifacts.download_artifacts(f"{logreg_uri.rsplit('/', 1)[0]}/test_metrics.json",
                                                           tracking_uri=store)).read_text())["confusion_matrix"]
    assert np.asarray(cm).sum() == 8  # ceil(15 % of 48 records), 2 per class
    model = load_model(logreg_uri, store)
    assert model.metadata["classes"] == list(CLASSES) and model.metadata["kind"] == "sklearn"
    assert model.metadata["domain"]["fs_hz"] == 20480.0


def test_held_out_test_records_never_touch_training(logreg_uri: str, store: str, train_dataset) -> None:
    run_id = logreg_uri.split("/")[1]
    text = Path(mlflow.artifacts.download_artifacts(f"runs:/{run_id}/test_record_ids.txt", tracking_uri=store)).read_text()
    test_ids = set(text.split())
    assert len(test_ids) == 8
    run = MlflowClient(store).get_run(run_id)
    assert (int(run.data.params["n_train"]), int(run.data.params["n_val"])) == (32, 8)  # 48 = 32 + 8 + 8
    # the run held out its settings' seeded split, which every call draws again: a second run holds
    # out the same records, and neither its training nor its validation records are among them
    s = settings(_cfg(train_dataset, store))
    records = Dataset(train_dataset).records
    for _ in range(2):
        parts = split_records(records, s.val_fraction, s.test_fraction, s.seed)
        assert set(parts["test"]["record_id"]) == test_ids
        assert not test_ids & (set(parts["train"]["record_id"]) | set(parts["val"]["record_id"]))
        assert len(parts["train"]) == 32 and len(parts["val"]) == 8


def test_probabilities_sum_to_one_in_class_order(logreg_uri, store, other_seed_dataset) -> None:
    model = load_model(logreg_uri, store)
    proba = predict_dataset(model, Dataset(other_seed_dataset))
    assert proba.shape == (24, 4)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-9)


def test_evaluate_scores_another_seed_and_logs_a_run(logreg_uri, store, other_seed_dataset, capsys) -> None:
    m = evaluate(compose("evaluate", [f"model={logreg_uri}", f"data={other_seed_dataset}", f"tracking_uri={store}"]))
    captured = capsys.readouterr()
    assert f"macro-F1 {m['macro_f1']:.4f}" in captured.out
    assert "outside the model's training domain" not in captured.err  # the same rig, another seed
    assert np.asarray(m["confusion_matrix"]).sum() == 24
    runs = MlflowClient(store).search_runs([MlflowClient(store).get_experiment_by_name("rubdx").experiment_id],
                                           filter_string="params.model_uri = '%s'" % logreg_uri)
    assert runs and runs[0].data.metrics["eval_macro_f1"] == pytest.approx(m["macro_f1"])
    assert "out_of_domain" not in runs[0].data.tags


def test_evaluate_gives_the_speed_range_the_margin_predict_gives() -> None:
    """A record at 49.95 Hz of a generator drawing 20-50 Hz is inside a model trained up to 49.9 Hz
    with the 5 % margin ``rubdx predict`` allows (conf/apply/evaluate.yaml speed_margin); 60 Hz is not."""
    from rubdx.errors import ConfigError
    from rubdx.models.domain import TrainingDomain

    d = TrainingDomain(20480.0, 20480, (20.0, 49.9), (12,), (-1.0, 0.0))
    gaps = lambda speeds, margin: d.dataset_gaps(20480.0, 20480, np.array(speeds), np.full(len(speeds), 12), margin)
    assert gaps([49.946, 30.0], 0.05) == []
    assert gaps([49.946, 30.0], 0.0) == ["1 record at speeds outside 20-49.9 Hz"]
    assert gaps([60.0, 61.0, 30.0], 0.05) == ["2 records at speeds outside 20-49.9 Hz (+-5%)"]
    with pytest.raises(ConfigError, match="speed_margin"):  # refused before the dataset or the model is read
        evaluate(compose("evaluate", ["model=runs:/none/model", "data=/nonexistent", "speed_margin=-1"]))


def test_evaluate_warns_of_a_dataset_outside_the_models_domain(logreg_uri, store, tmp_path, capsys) -> None:
    """Another machine's records, fed as stored: every gap named with its count, the scores still given."""
    from rubdx.commands.generate import generate

    other = generate(compose("generate", [f"out={tmp_path / 'nine'}", "n_per_class=1", "n_blades=9",
                                          "duration_s=0.5", "seed=3", "workers=1"]), log=lambda _m: None)
    m = evaluate(compose("evaluate", [f"model={logreg_uri}", f"data={other}", f"tracking_uri={store}"]))
    err = capsys.readouterr().err
    assert "lies outside the model's training domain" in err
    assert "4 records with n_blades [9] not in [12]" in err and "10240 samples a record, the model's 20480" in err
    assert np.asarray(m["confusion_matrix"]).sum() == 4
    runs = MlflowClient(store).search_runs([MlflowClient(store).get_experiment_by_name("rubdx").experiment_id],
                                           filter_string=f"params.data = '{other}'")
    assert "4 records with n_blades [9] not in [12]" in runs[0].data.tags["out_of_domain"]


def test_the_per_slot_networks_move_the_severity_never_the_label(logreg_uri, store, other_seed_dataset) -> None:
    """A trained baseline carries a per-slot network per fold and their guard (models.slot_net); read
    with and without them, its probabilities and labels are the same (the regressor's own fraction
    parts light from severe) and its fraction is the regressor's, or its mean with the networks'
    where the two agree within the guard."""
    import copy

    from rubdx.models.rub_split import SPLIT_FOLDS
    from rubdx.models.severity import slots_ringing
    from rubdx.models.slot_net import mean_estimate

    model = load_model(logreg_uri, store)
    sev = model.severity_steps()[1]
    assert len(sev.slot_nets) == SPLIT_FOLDS and 0.0 < sev.slot_limit < 1.0
    frame = Dataset(other_seed_dataset).frame(Dataset(other_seed_dataset).records)
    alone = copy.deepcopy(model)
    alone.severity_steps()[1].slot_nets = None
    p_with, _, s_with = model.predict_explained(frame)
    p_alone, _, s_alone = alone.predict_explained(frame)
    np.testing.assert_array_equal(p_with, p_alone)
    profiles, slots, ringing = sev.inputs_of(frame)  # one pass: the same profiles as profiles_of's own ...
    np.testing.assert_array_equal(profiles, sev.profiles_of(frame))
    np.testing.assert_array_equal(ringing, slots_ringing(frame, tuple(sev.onset_band_hz)))  # ... and ring count
    nets = mean_estimate(sev.slot_nets, [a for a, _ in slots], np.stack([r for _, r in slots]))[0]
    near = np.abs(nets - s_alone[:, 0]) <= sev.slot_limit
    np.testing.assert_allclose(s_with[near, 0], 0.5 * (s_alone[near, 0] + nets[near]), atol=1e-12)
    np.testing.assert_array_equal(s_with[~near, 0], s_alone[~near, 0])
    assert near.sum() > len(near) // 2  # the guard lets most records through
    n = frame["n_blades"].to_numpy(float)
    np.testing.assert_array_equal(s_with[:, 1], sev.count_rule.count(s_with[:, 0], n))  # the count's rule
    older = copy.deepcopy(model)
    older.severity_steps()[1].count_rule = None  # a model from before session 19
    np.testing.assert_allclose(older.predict_explained(frame)[2][:, 1], s_with[:, 0] * n)  # the fraction's worth


def test_the_count_rule_is_fitted_on_the_training_rows_out_of_fold_fractions(logreg_uri, store,
                                                                              train_dataset) -> None:
    """The model's count rule (models.blade_count) holds one out-of-fold estimate and error per
    training rub row (the split's rub records, each clean and with its noise_copies + severity_copies
    noisy copies), errors within [-1, 1], its bandwidth Silverman's of those estimates."""
    from rubdx.models.blade_count import kernel_bandwidth

    rule = load_model(logreg_uri, store).severity_steps()[1].count_rule
    s = settings(_cfg(train_dataset, store))
    train = split_records(Dataset(train_dataset).records, s.val_fraction, s.test_fraction, s.seed)["train"]
    rubs = int(train["label"].isin(["light_rub", "severe_rub"]).sum())
    assert len(rule.estimates) == rubs * (1 + s.noise_copies + s.severity_copies) == len(rule.errors)
    assert np.all(np.abs(rule.errors) <= 1.0) and np.ptp(rule.errors) > 0
    assert rule.bandwidth == pytest.approx(kernel_bandwidth(rule.estimates))


def test_evaluate_and_report_refuse_a_list_of_models_naming_predict(train_dataset, tmp_path) -> None:
    from rubdx.commands.report import report
    from rubdx.errors import ConfigError

    with pytest.raises(ConfigError, match="a list \\(an ensemble\\) is for rubdx predict"):
        evaluate(compose("evaluate", ["model=[runs:/a/model,runs:/b/model]", f"data={train_dataset}"]))
    with pytest.raises(ConfigError, match="rubdx report reads one model"):
        report(compose("report", [f"input={train_dataset}", "model=[runs:/a/model,runs:/b/model]",
                                  f"out={tmp_path / 'r'}"]))
    assert not (tmp_path / "r").exists()


def test_cli_train_prints_the_model_uri_last(train_dataset, tmp_path) -> None:
    # what it judges is the command line's output: no noisy copies to fit (a fifth of the rows)
    res = subprocess.run([*RUBDX, "train", f"data={train_dataset}", "model=logreg", *NO_COPIES,
                          f"hydra.run.dir={tmp_path / 'h'}"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    last = res.stdout.strip().splitlines()[-1]
    assert last.startswith("runs:/") and last.endswith("/model")
    assert (tmp_path / "mlflow.db").is_file()  # the default store: mlflow.db where rubdx started
    assert "Warning" not in res.stderr, res.stderr  # issue 16: a clean run prints no library warnings
    assert " INFO mlflow" not in res.stderr, res.stderr  # nor MLflow's narration (a new store, the example)
    assert "\x1b[" not in res.stderr  # nor raw terminal codes into a captured stream
    # the run folder holds the resolved config, and no log file that is empty (rubdx prints; the
    # log opens only on a library's first log message)
    assert (tmp_path / "h" / ".hydra" / "config.yaml").is_file()
    assert [p.name for p in (tmp_path / "h").glob("*.log") if p.stat().st_size == 0] == []


def test_missing_model_fails_at_once(store, tmp_path, train_dataset) -> None:
    with pytest.raises(ModelError, match="no such"):
        load_model(str(tmp_path / "nope"), store)
    res = subprocess.run([*RUBDX, "evaluate", "model=runs:/0123456789abcdef/model", f"data={train_dataset}",
                          f"tracking_uri={store}", f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "cannot be found" in res.stderr
    # a directory that is no DATASET is refused before any model is looked up
    res = subprocess.run([*RUBDX, "evaluate", "model=runs:/0123456789abcdef/model", f"data={tmp_path}",
                          f"tracking_uri={store}", f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "no manifest.json" in res.stderr and "cannot be found" not in res.stderr
    res = subprocess.run([*RUBDX, "train", f"data={tmp_path / 'nope'}", f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "nope: does not exist" in res.stderr, res.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def mlflow_server(tmp_path):
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
         "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
         "--artifacts-destination", str(tmp_path / "artifacts"), "--workers", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2) as r:
                if r.status == 200:
                    break
        except OSError:
            time.sleep(0.5)
    else:
        proc.kill()
        pytest.fail("mlflow server did not come up in 90 s")
    yield url
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_training_against_a_real_mlflow_server(train_dataset, mlflow_server) -> None:
    uri = train(_cfg(train_dataset, mlflow_server, "logreg", "experiment=server-test", *NO_COPIES))
    client = MlflowClient(mlflow_server)  # over HTTP
    run = client.get_run(uri.split("/")[1])
    assert run.info.status == "FINISHED"
    assert client.get_experiment(run.info.experiment_id).name == "server-test"
    assert "test_macro_f1" in run.data.metrics
    model = load_model(uri, mlflow_server)  # the artifacts come back through the server
    proba = model.predict_proba(Dataset(train_dataset).frame(Dataset(train_dataset).records.iloc[:3]))
    assert proba.shape == (3, 4)


def test_noise_augmentation_adds_noisy_copies_of_training_records_only(train_dataset) -> None:
    from rubdx.features.transformer import CasingFeatures
    from rubdx.models.train import _augmented

    data = Dataset(train_dataset)
    rows = data.records.iloc[:8]
    feats = CasingFeatures().fit(data.frame(rows))
    F = feats.transform(data.frame(rows))
    y = rows["label_id"].to_numpy()
    F2, y2 = _augmented(feats, data.frame, rows, F, y, 2, (0.0, 0.0), seed=0)
    assert F2.shape == (24, F.shape[1]) and list(y2) == list(y) * 3
    np.testing.assert_array_equal(F2[:8], F)
    names = list(feats.get_feature_names_out())
    rms = names.index("log_rms")
    # noise at 0 dB doubles the power: log10 rms rises by log10(sqrt(2)) = 0.15
    np.testing.assert_allclose(F2[8:16, rms] - F[:, rms], np.log10(np.sqrt(2)), atol=0.03)
    assert _augmented(feats, data.frame, rows, F, y, 0, (0.0, 0.0), seed=0)[0] is F


def test_a_model_of_another_rubdx_format_is_refused(store, tmp_path) -> None:
    from sklearn.dummy import DummyClassifier

    mlflow.set_tracking_uri(store)
    with mlflow.start_run():
        info = mlflow.sklearn.log_model(DummyClassifier().fit([[0.0], [1.0]], [0, 1]), name="model",
                                        serialization_format="skops",
                                        metadata={"rubdx_model_format": 0, "kind": "sklearn",
                                                  "classes": list(CLASSES)})
    with pytest.raises(ModelError, match="format 0"):
        load_model(info.model_uri, store)


def test_splits_that_leave_a_class_out_are_refused_before_training(train_dataset, tmp_path) -> None:
    """issue 16: a dataset without one class, or fractions that empty a class of training records,
    are refused (exit 2, the key named) before any feature is computed."""
    from rubdx.errors import ConfigError
    from rubdx.models.splits import split_records

    records = Dataset(train_dataset).records
    with pytest.raises(ConfigError, match="no record of class"):
        split_records(records[records["label"] != "severe_rub"], 0.15, 0.15, 0)
    few = records.groupby("label").head(3)  # 3 per class: 0.34 + 0.34 leaves none to train on
    with pytest.raises(ConfigError, match="leave a class without training records"):
        split_records(few, 0.34, 0.34, 0)
    res = subprocess.run([*RUBDX, "train", f"data={train_dataset}", "model=logreg", "split.val_fraction=0.45",
                          "split.test_fraction=0.5", f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 2 and "split" in res.stderr, res.stderr


def test_a_copied_model_directory_loads_anywhere_and_its_pyfunc_gives_probabilities(logreg_uri, store, train_dataset,
                                                                                    tmp_path, monkeypatch) -> None:
    """issue 16: a model directory copied elsewhere loads with predict's loader and with
    mlflow.pyfunc from a folder without any tracking store, and its pyfunc returns the four class
    probabilities (as the CNN's does), not class indices."""
    import shutil

    from rubdx.models.loading import resolve_model_dir

    copy = tmp_path / "copied_model"
    shutil.copytree(resolve_model_dir(logreg_uri, store), copy)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    model = load_model(str(copy))
    frame = Dataset(train_dataset).frame(Dataset(train_dataset).records.iloc[:3])
    out = mlflow.pyfunc.load_model(str(copy)).predict(frame)  # issue 16: the four probabilities and the label
    p = out[[f"p_{c}" for c in CLASSES]].to_numpy()
    assert list(out.columns) == [f"p_{c}" for c in CLASSES] + ["label"]
    assert p.shape == (3, len(CLASSES)) and np.allclose(p.sum(axis=1), 1.0)
    assert np.allclose(p, model.predict_proba(frame))
    assert not (elsewhere / "mlflow.db").exists()  # nothing looked up, nothing created
    with pytest.raises(ModelError, match="does not exist"):
        load_model(logreg_uri)  # runs:/ from a folder without a store: refused, the store named
    assert not (elsewhere / "mlflow.db").exists()


def test_registering_a_run_model_is_clean_and_its_version_loads(logreg_uri, store, train_dataset) -> None:
    """issue 16: the model lies in the run's own artifacts at ``model``, so registering
    ``runs:/ID/model`` logs no "has no artifacts at artifact path" warning (MLflow logs it with
    ``logging``, on its own "mlflow" logger), and ``models:/NAME/1`` loads with rubdx's loader."""
    import logging
    import warnings

    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append
    logger = logging.getLogger("mlflow")
    logger.addHandler(handler)
    mlflow.set_tracking_uri(store)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            version = mlflow.register_model(logreg_uri, "rubdx-logreg")
    finally:
        logger.removeHandler(handler)
    assert not [r.getMessage() for r in records], [r.getMessage() for r in records]
    assert not [w for w in caught if "artifact" in str(w.message)], [str(w.message) for w in caught]
    model = load_model(f"models:/rubdx-logreg/{version.version}", store)
    frame = Dataset(train_dataset).frame(Dataset(train_dataset).records.iloc[:2])
    assert np.allclose(model.predict_proba(frame), load_model(logreg_uri, store).predict_proba(frame))


def test_light_and_severe_are_parted_by_the_estimated_fraction_and_the_run_logs_that_reading(logreg_uri, store,
                                                                                              train_dataset) -> None:
    """models.rub_split: the model keeps its classifier's rub probability and parts it by the
    regressors' raw contact-fraction estimate; the run's test metrics are of that reading."""
    from rubdx.models.metrics import classification_metrics
    from rubdx.models.rub_split import split_rubs

    model = load_model(logreg_uri, store)
    features, last = model.severity_steps()
    slope, _ = last.rub_split
    assert slope > 0  # severe grows with the estimated fraction
    run_id = logreg_uri.split("/")[1]
    ids = Path(mlflow.artifacts.download_artifacts(f"runs:/{run_id}/test_record_ids.txt", tracking_uri=store)).read_text()
    data = Dataset(train_dataset)
    rows = data.records[data.records["record_id"].isin(ids.split())]
    frame = data.frame(rows)
    F = features.transform(frame)
    raw = last.severity(F, rows["n_blades"].to_numpy(), last.profiles_of(frame))[0]
    classifier = last.classifier.predict_proba(F)
    got = model.predict_proba(frame)
    assert got == pytest.approx(split_rubs(classifier, raw, last.rub_split))
    assert got[:, :2] == pytest.approx(classifier[:, :2])
    assert not np.allclose(got, classifier)  # the split moved light and severe
    logged = MlflowClient(store).get_run(run_id).data.metrics["test_log_loss"]
    assert logged == pytest.approx(classification_metrics(rows["label_id"].to_numpy(), got)["log_loss"], rel=1e-9)
    at = np.flatnonzero(data.records["record_id"].isin(ids.split()))
    assert np.allclose(predict_dataset(model, data)[at], got)


@pytest.mark.parametrize("name", ["logreg", "svm"])
def test_linear_and_kernel_baselines_hold_a_feature_to_its_training_range(name) -> None:
    """A record past the training speeds reads as one at the nearest trained speed, as a tree and
    the CNN's speed basis read it: a logistic model would otherwise carry its slope on past 28 Hz."""
    from omegaconf import OmegaConf

    from rubdx.models.baselines import classifier_pipeline

    cfg = OmegaConf.to_container(OmegaConf.load(Path(__file__).parents[1] / "conf" / "model" / f"{name}.yaml"))
    rng = np.random.default_rng(0)
    log_speed = rng.uniform(np.log10(28.0), np.log10(42.0), 300)
    level = rng.normal(0.0, 1.0, 300)
    F = np.column_stack([log_speed, level])
    y = (level + 8.0 * (log_speed - np.log10(35.0)) > 0).astype(int)  # the class boundary moves with speed
    pipe = classifier_pipeline(cfg, 0).fit(F, y)
    lo, hi = F[:, 0].min(), F[:, 0].max()
    probe = np.array([[np.log10(20.0), 0.3], [lo, 0.3], [np.log10(50.0), -0.3], [hi, -0.3]])
    p = pipe.predict_proba(probe)
    np.testing.assert_allclose(p[0], p[1], atol=1e-12)  # 20 Hz reads as the lowest trained speed
    np.testing.assert_allclose(p[2], p[3], atol=1e-12)
    inside = np.array([[np.log10(35.0), 0.3]])
    bare = classifier_pipeline(cfg, 0)[1:].fit(F, y)  # standardisation alone, as before the hold
    np.testing.assert_allclose(pipe.predict_proba(inside), bare.predict_proba(inside), atol=1e-6)


def test_the_severity_regressors_get_their_own_noisy_copies_of_the_training_rubs(train_dataset) -> None:
    """augment.severity_copies: further noisy copies of the training rub records only, each at an SNR
    inside augment.severity_snr_db, apart from the classifier's copies (another noise stream)."""
    from rubdx.models.severity import RUB_IDS
    from rubdx.models.splits import split_records
    from rubdx.models.train import fit_beside, training_features

    data = Dataset(train_dataset)
    splits = split_records(data.records, 0.15, 0.15, 0)
    tf = training_features(data, splits, {"workers": 1}, 1, (-10.0, 20.0), 0, ("train",), 2, (-10.0, 0.0))
    train_rows = splits["train"]
    rubs = np.flatnonzero(np.isin(train_rows["label_id"].to_numpy(), RUB_IDS))
    assert tf.at_sev.tolist() == rubs.tolist() * 2
    assert tf.F_sev.shape == (2 * rubs.size, tf.F_fit.shape[1]) and tf.P_sev.shape[0] == 2 * rubs.size
    assert np.all(tf.y_sev == train_rows["label_id"].to_numpy()[tf.at_sev])
    # profiles only where the regressor reads them: the rub rows of the split and of every copy
    rub_fit = np.isin(tf.y_fit, RUB_IDS)
    assert np.isfinite(tf.P_fit[rub_fit]).all() and np.isnan(tf.P_fit[~rub_fit]).all()
    assert np.isfinite(tf.P_sev).all() and np.isfinite(tf.profiles["train"][rubs]).all()
    # each copy is its record with white noise 0-10 dB above it (add_noise_at_snr): its RMS rises 3-10.4 dB
    level = tf.names.index("log_rms")
    rise_db = 20 * (tf.F_sev[:, level] - tf.F_fit[tf.at_sev, level])
    assert np.all(rise_db > 20 * np.log10(np.sqrt(1 + 10 ** (0.0 / 10))) - 0.5)
    assert np.all(rise_db < 20 * np.log10(np.sqrt(1 + 10 ** (10.0 / 10))) + 0.5)
    classifier_copy = tf.F_fit[len(train_rows):, level][tf.at_sev[: rubs.size]]
    assert not np.allclose(classifier_copy, tf.F_sev[: rubs.size, level])  # another draw
    regressors = fit_beside(tf, train_rows, 0)
    assert regressors.readings and regressors.profile
    assert regressors.fraction_regressor.n_features_in_ == len(tf.names) - 1 + tf.P_fit.shape[1]  # no speed
