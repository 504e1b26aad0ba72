"""Training and scoring of the scikit-learn baselines (``rubdx train``, ``rubdx evaluate``).

The command layer (``rubdx.commands.train``) parses conf/train.yaml into ``TrainSettings`` and
calls ``train_baseline``; the CNN has its own trainer (``rubdx.models.cnn_train``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from rubdx.classes import CLASSES
from rubdx.dataset import Dataset
from rubdx.errors import DatasetError
from rubdx.features.envelope_slots import READINGS_PROFILE_SIZE
from rubdx.features.transformer import CasingFeatures
from rubdx.models import tracking
from rubdx.models.baselines import classifier_pipeline, full_pipeline
from rubdx.models.domain import TrainingDomain
from rubdx.models.explain import FEATURE_REFERENCE, feature_reference
from rubdx.models.loading import MODEL_FORMAT, LoadedModel
from rubdx.models.metrics import classification_metrics, severity_metrics, work_metrics
from rubdx.models.severity import RUB_IDS, SeverityRegressors, fit_regressors, fit_severity, profiles_and_slots
from rubdx.models.splits import split_records
from rubdx.models.train_settings import TrainSettings

SEVERITY_STREAM = 8  # the random stream of the regressors' own noisy copies (_augmented's default: 7)
WORK_COLUMN = "rub_work_j_per_rev"  # the dataset's friction work per revolution (J), the work regressor's target


def baseline_domain(records: pd.DataFrame, features: np.ndarray, names: list[str], fs_hz: float,
                    n_samples: int, healthy_1x: pd.Series | None = None) -> TrainingDomain:
    """The training domain of the baselines' training records; level: their ``log_rms`` feature
    (with relative levels, ``log_rms_re_healthy_1x`` plus the records' ``healthy_1x``)."""
    if healthy_1x is None:
        level = features[:, names.index("log_rms")]
    else:
        level = features[:, names.index("log_rms_re_healthy_1x")] + np.log10(healthy_1x.loc[records.index].to_numpy())
    return TrainingDomain.of_records(records["speed_hz"].to_numpy(), records["n_blades"].to_numpy(),
                                     level, fs_hz, n_samples)


def train_baseline(s: TrainSettings) -> str:
    """Fit the baseline ``s.model`` on ``s.data``, log one MLflow run; return the model URI."""
    model_cfg = s.model
    data = Dataset(s.data)
    require_severity_columns(data)
    splits = split_records(data.records, s.val_fraction, s.test_fraction, s.seed)
    clf = classifier_pipeline(model_cfg, s.seed)  # validates the model config before any work
    t0 = time.perf_counter()
    print(f"features of {len(data.records)} records and their noisy copies ...", flush=True)
    tf = training_features(data, splits, s.features, s.noise_copies, s.noise_snr_db, s.seed,
                           severity_copies=s.severity_copies, severity_snr_db=s.severity_snr_db)
    feats, names, F, y = tf.feats, tf.names, tf.F, tf.y
    print(f"  {time.perf_counter() - t0:.0f} s; fitting {model_cfg['name']} on {len(tf.y_fit)} rows, then the "
          "severity regressors and per-slot networks ...", flush=True)
    clf.fit(tf.F_fit, tf.y_fit)
    model = fit_beside(tf, splits["train"], s.seed, clf)
    print(f"  fitted; {time.perf_counter() - t0:.0f} s in all", flush=True)
    pipe = full_pipeline(feats, model)

    tracking.start(s.tracking_uri, s.experiment)
    run_name = s.run_name or f"{model_cfg['name']} on {Path(s.data).name}"
    with mlflow.start_run(run_name=run_name) as run:
        mlflow.log_params(tracking.flatten({k: v for k, v in s.params.items() if k != "data"}))
        mlflow.log_params({"data": str(s.data), **{f"n_{k}": len(v) for k, v in splits.items()}})
        tracking.log_dataset(data, "training")
        for part in ("val", "test"):
            if part in F:
                proba = model.split_proba(clf.predict_proba(F[part]), raw_fraction(model, tf, splits[part], part))
                m = classification_metrics(y[part], proba)
                tracking.log_evaluation(m, f"{part}_", f"{model_cfg['name']}: {part} split")
                print(f"{part}: macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  (n={m['n']})")
        _log_importances(clf, F.get("val", F["train"]), y["val"] if "val" in F else y["train"], names, s.seed)
        log_severity(model, F["test"], splits["test"], tf.profiles["test"], tf.slots["test"])
        mlflow.log_text("\n".join(splits["test"]["record_id"]), "test_record_ids.txt")
        domain = baseline_domain(splits["train"], F["train"], names, data.fs_hz, data.n_samples, tf.healthy_1x)
        if s.level_log_rms is not None:
            domain = domain.widened(s.level_log_rms)
        for name, text in s.artifacts.items():
            mlflow.log_text(text, name)
        metadata = {"rubdx_model_format": MODEL_FORMAT, "kind": "sklearn", "classes": list(CLASSES),
                    "model": model_cfg["name"], "feature_settings": dict(s.features), "domain": domain.to_dict(),
                    FEATURE_REFERENCE: feature_reference(names, F["train"]), **s.extra_metadata}
        _log_pipeline(pipe, data.frame(splits["train"].iloc[:1]), metadata)  # what predict hands the model
        uri = f"runs:/{run.info.run_id}/model"
    return uri


@dataclass
class TrainingFeatures:
    """A dataset's features as the baselines and the severity regressors are fitted on them.

    ``F``/``y``: features and class ids per split; ``profiles``: the rows' ``severity.severity_profiles``
    in the features' casing band ``band`` (Hz), for every part in ``F`` (the training split's and its
    copies' for rub rows only, NaN for the others); ``F_fit``/``P_fit``/
    ``y_fit``: the training rows followed by ``copies - 1`` noisy copies of them (``_augmented``);
    ``F_sev``/``P_sev``/``y_sev``: the regressors' further noisy copies of training rows, the
    position of each one's record in the training split in ``at_sev``. ``slots``/``S_fit``/``S_sev``:
    the same rows' per-slot networks' inputs (``severity.profiles_and_slots``; None off the rows that
    have profiles)."""

    feats: CasingFeatures
    names: list[str]
    F: dict[str, np.ndarray]
    y: dict[str, np.ndarray]
    profiles: dict[str, np.ndarray]
    band: tuple[float, float]
    F_fit: np.ndarray
    P_fit: np.ndarray
    y_fit: np.ndarray
    copies: int
    healthy_1x: pd.Series | None
    F_sev: np.ndarray
    P_sev: np.ndarray
    y_sev: np.ndarray
    at_sev: np.ndarray
    slots: dict[str, list]
    S_fit: list
    S_sev: list


def training_features(data: Dataset, splits: dict[str, pd.DataFrame], feature_settings: dict, noise_copies: int,
                      noise_snr_db: tuple[float, float], seed: int,
                      parts: tuple[str, ...] = ("train", "val", "test"), severity_copies: int = 0,
                      severity_snr_db: tuple[float, float] = (0.0, 0.0)) -> TrainingFeatures:
    """``CasingFeatures(**feature_settings)`` of ``parts`` of ``splits`` (each record's healthy 1X
    beside it for relative levels), their severity profiles (with the readings), and the training
    rows with ``noise_copies`` noisy copies at an SNR in ``noise_snr_db`` (dB re. the record's RMS);
    the regressors' ``severity_copies`` further copies of the training rub rows at an SNR in
    ``severity_snr_db`` (another noise stream)."""
    feats = CasingFeatures(**feature_settings)
    healthy_1x = healthy_reference(data) if feats.level == "relative" else None
    frame = model_frame_reader(data, healthy_1x)
    feats.fit(frame(splits["train"].iloc[:1]))
    names = list(feats.get_feature_names_out())
    F = {k: feats.transform(frame(splits[k])) for k in parts if len(splits[k])}
    y = {k: rows["label_id"].to_numpy() for k, rows in splits.items()}
    band = tuple(feats.envelope_band_hz)  # the regressors' profiles: the features' casing band
    rub = np.isin(y["train"], RUB_IDS)  # the regressor fits on rub rows alone: only theirs need profiles
    inputs = {k: _rub_inputs(frame(splits[k]), band, rub if k == "train" else None) for k in F}
    profiles, slots = {k: v[0] for k, v in inputs.items()}, {k: v[1] for k, v in inputs.items()}
    copies = _WithProfiles(feats, band, rub)
    F_fit, y_fit = _augmented(copies, frame, splits["train"], np.column_stack([F["train"], profiles["train"]]),
                              y["train"], noise_copies, noise_snr_db, seed)
    at = np.flatnonzero(rub)
    sev_copies = _WithProfiles(feats, band, rub[at])
    F_sev, y_sev = _augmented(sev_copies, frame, splits["train"].iloc[at], F_fit[at],
                              y["train"][at], severity_copies, severity_snr_db, seed, stream=SEVERITY_STREAM)
    F_sev, y_sev = F_sev[at.size:], y_sev[at.size:]  # the copies alone
    return TrainingFeatures(feats, names, F, y, profiles, band, F_fit[:, : len(names)], F_fit[:, len(names):], y_fit,
                            len(y_fit) // len(y["train"]), healthy_1x, F_sev[:, : len(names)], F_sev[:, len(names):],
                            y_sev, np.tile(at, max(severity_copies, 0)), slots, slots["train"] + copies.slots,
                            sev_copies.slots)


def fit_beside(tf: TrainingFeatures, train_rows: pd.DataFrame, seed: int, classifier=None):
    """Severity regressors and the light/severe split on ``tf``'s training rows and their noisy
    copies, grouped by record (``severity.fit_regressors``), beside the fitted ``classifier`` when
    given (``severity.fit_severity``: a baseline's last step); the CNN keeps them on their own."""
    at = np.concatenate([np.tile(np.arange(len(train_rows)), tf.copies), tf.at_sev])  # each row's record

    def tiled(column: str) -> np.ndarray:
        return train_rows[column].to_numpy()[at]

    work = tiled(WORK_COLUMN) if WORK_COLUMN in train_rows.columns else None  # datasets since issue 13 have it
    args = (np.vstack([tf.F_fit, tf.F_sev]), np.concatenate([tf.y_fit, tf.y_sev]), tiled("contact_fraction"), seed,
            np.vstack([tf.P_fit, tf.P_sev]), tf.band, at, tf.names, work, tf.S_fit + tf.S_sev,
            tiled("blades_in_contact"))
    return fit_regressors(*args) if classifier is None else fit_severity(classifier, *args)


def raw_fraction(model: SeverityRegressors, tf: TrainingFeatures, rows: pd.DataFrame, part: str) -> np.ndarray:
    """The raw contact-fraction estimates of ``model`` for the ``part`` rows of ``tf``."""
    return model.severity(tf.F[part], rows["n_blades"].to_numpy(), tf.profiles[part])[0]


def severity_pipeline(data: Dataset, splits: dict[str, pd.DataFrame], s: TrainSettings, seed: int):
    """The features and ``severity.SeverityRegressors`` a model without features of its own carries
    (the CNN), fitted as a baseline's (``training_features``, ``fit_beside``) and scored on the
    test split's rub records into the active MLflow run (``log_severity``); with the raw fraction
    estimates of the val and test rows (part -> (rows,)), which part light from severe. ``s``: the
    run's settings, read for ``features``, ``noise_copies``, ``noise_snr_db``, ``severity_copies``
    and ``severity_snr_db`` (a ``TrainSettings``)."""
    parts = ("train",) + tuple(k for k in ("val", "test") if len(splits[k]))
    tf = training_features(data, splits, s.features, s.noise_copies, s.noise_snr_db, seed, parts,
                           s.severity_copies, s.severity_snr_db)
    regressors = fit_beside(tf, splits["train"], seed)
    if "test" in tf.F:
        log_severity(regressors, tf.F["test"], splits["test"], tf.profiles["test"], tf.slots["test"])
    fractions = {k: raw_fraction(regressors, tf, splits[k], k) for k in parts if k != "train"}
    return full_pipeline(tf.feats, regressors), fractions


def require_severity_columns(data: Dataset) -> None:
    """Refuse a dataset without the severity columns the regressors are fitted on."""
    missing = [c for c in ("contact_fraction", "blades_in_contact") if c not in data.records.columns]
    if missing:
        raise DatasetError(f"{data.root}: records lack {missing} (written by rubdx generate since issue 13); "
                           "generate the dataset again")


def healthy_reference(data: Dataset) -> pd.Series:
    """Each simulated record's own healthy 1X (m/s^2; ``datagen.reference``: the record's rig at the
    reference grade), indexed like ``data.records``."""
    from rubdx.datagen.reference import healthy_1x_of_records

    return pd.Series(healthy_1x_of_records(data.records), index=data.records.index)


def model_frame_reader(data: Dataset, healthy_1x: pd.Series | None):
    """``rows -> model input frame`` of ``data``, with each record's ``healthy_1x`` as the column
    relative-level features read (``features.transformer.HEALTHY_1X_COLUMN``) when given."""
    if healthy_1x is None:
        return data.frame
    from rubdx.features.transformer import HEALTHY_1X_COLUMN

    def frame(rows: pd.DataFrame) -> pd.DataFrame:
        out = data.frame(rows)
        out[HEALTHY_1X_COLUMN] = healthy_1x.loc[rows.index].to_numpy()
        return out

    return frame


def _rub_inputs(frame: pd.DataFrame, band: tuple[float, float], rub: np.ndarray | None) -> tuple[np.ndarray, list]:
    """The rows' ``severity.profiles_and_slots`` in ``band`` (Hz): the severity profiles with the
    readings and the per-slot networks' inputs, from one pass over each record; with ``rub`` (a mask
    of the rows), those of the rub rows only, NaN profiles and None slots for the others (never read:
    the regressors fit on rub rows, and the profile costs 4.6x the features;
    benchmarks/bench_severity_profile.py)."""
    if rub is None:
        return profiles_and_slots(frame, band)[:2]
    profiles, slots = np.full((len(frame), READINGS_PROFILE_SIZE), np.nan), [None] * len(frame)
    if rub.any():
        at = np.flatnonzero(rub)
        profiles[at], got, _ = profiles_and_slots(frame.iloc[at], band)
        for i, one in zip(at, got):
            slots[i] = one
    return profiles, slots


class _WithProfiles:
    """``feats``' features followed by the rows' profiles (``_rub_inputs`` of the rows ``rub``) in
    ``band`` (Hz): what ``_augmented`` computes for the noisy copies, so that both see the same noise;
    the same rows' per-slot inputs gathered in ``slots``, one copy after another."""

    def __init__(self, feats: CasingFeatures, band: tuple[float, float], rub: np.ndarray) -> None:
        self.feats, self.band, self.rub = feats, band, rub
        self.slots: list = []

    def transform(self, frame: pd.DataFrame) -> np.ndarray:
        profiles, slots = _rub_inputs(frame, self.band, self.rub)
        self.slots += slots
        return np.column_stack([self.feats.transform(frame), profiles])


def _augmented(feats: CasingFeatures | _WithProfiles, frame, rows: pd.DataFrame, F: np.ndarray, y: np.ndarray,
               copies: int, snr_db: tuple[float, float], seed: int,
               stream: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """The training features plus ``copies`` noisy copies of every training record, each with
    white noise at an SNR drawn uniformly from ``snr_db`` (dB re. the record's RMS), drawn from the
    random stream (``seed``, ``stream``). Training side only: validation and test records are never
    augmented."""
    from rubdx.datagen.sensor import add_noise_at_snr

    if copies <= 0:
        return F, y
    lo, hi = snr_db
    rng = np.random.default_rng([seed, stream])
    out_F, out_y = [F], [y]
    for _ in range(copies):
        noisy = frame(rows)
        snr = rng.uniform(lo, hi, len(noisy))
        noisy["signal"] = list(add_noise_at_snr(np.stack(noisy["signal"].to_numpy()), snr, rng))
        out_F.append(feats.transform(noisy))
        out_y.append(y)
    return np.vstack(out_F), np.concatenate(out_y)


def _log_pipeline(pipe, example: pd.DataFrame, metadata: dict) -> None:
    """The fitted pipeline as a skops file (``loading.load_pipeline`` decides which of its types
    it trusts) inside rubdx's pyfunc (``tracking.log_model``)."""
    import tempfile

    import skops.io as sio

    with tempfile.TemporaryDirectory(prefix="rubdx-pipeline-") as tmp:
        file = Path(tmp) / "pipeline.skops"
        sio.dump(pipe, file)
        tracking.log_model({"pipeline": str(file)}, example, metadata, tracking.requirements())


def log_severity(model: SeverityRegressors, F: np.ndarray, rows: pd.DataFrame, profiles: np.ndarray,
                 slots: list | None = None) -> None:
    """Severity metrics on the test split's rub records (true labels: the regressors' own quality),
    read as ``rubdx predict`` reads them (with the per-slot networks, given the rows' ``slots``)."""
    rub = np.isin(rows["label_id"].to_numpy(), RUB_IDS)
    if rub.sum() < 3:
        return
    n_blades = rows["n_blades"].to_numpy()[rub]
    fraction, blades = model.severity(F[rub], n_blades, profiles[rub])
    fraction, blades = model.final_estimates(fraction, blades, n_blades,
                                             None if slots is None else [slots[i] for i in np.flatnonzero(rub)])
    m = severity_metrics(rows["contact_fraction"].to_numpy()[rub], fraction,
                         rows["blades_in_contact"].to_numpy()[rub], blades)
    work = model.rub_work(F[rub], profiles[rub])
    if work is not None and WORK_COLUMN in rows.columns:
        m.update(work_metrics(rows[WORK_COLUMN].to_numpy()[rub], work))
    mlflow.log_metrics({f"test_severity_{k}": v for k, v in m.items()})
    print(f"test severity: contact fraction MAE {m['fraction_mae']:.3f}, rank correlation "
          f"{m['fraction_spearman']:.3f}; blades within one {m['blades_within_one']:.0%}"
          + ("" if "work_spearman" not in m else f"; rub work rank correlation {m['work_spearman']:.3f}, median error "
             f"x{m['work_median_factor']:.2f}") + f" (n={int(rub.sum())})")


def _log_importances(clf, F: np.ndarray, y: np.ndarray, names: list[str], seed: int) -> None:
    est = clf.steps[-1][1]
    if hasattr(est, "feature_importances_"):
        tracking.log_importances(names, np.asarray(est.feature_importances_), "impurity importance")
        return
    from rubdx.models.importance import permutation_importance

    # the permuted copies are read in a few large batches, a small one on one OpenMP thread (models.importance)
    tracking.log_importances(names, permutation_importance(clf, F, y, n_repeats=5, random_state=seed),
                             "permutation importance (macro-F1 drop, val)")


def evaluate_model(model: LoadedModel, data: Dataset, tracking_uri: str | None, experiment: str,
                   run_name: str | None, model_uri: str, out_of_domain: list[str] = ()) -> dict:
    """Score ``model`` on every record of ``data``; log an MLflow run (with ``out_of_domain``, the
    dataset's ``TrainingDomain.dataset_gaps``, as its tag of that name when there are any); return
    the metrics."""
    proba = predict_dataset(model, data)
    m = classification_metrics(data.records["label_id"].to_numpy(), proba)
    tracking.start(tracking_uri, experiment)
    name = f"{model.metadata.get('model')} on {Path(data.root).name}"
    with mlflow.start_run(run_name=run_name or f"evaluate {name}"):
        mlflow.log_params({"model_uri": model_uri, "data": str(data.root)})
        if out_of_domain:
            mlflow.set_tag("out_of_domain", "; ".join(out_of_domain))
        tracking.log_dataset(data, "evaluation")
        tracking.log_evaluation(m, "eval_", name)
    return m


def predict_dataset(model, data: Dataset, chunk: int = 256) -> np.ndarray:
    """Probabilities (n_records, 4) for every record of ``data``, a chunk of records at a time."""
    out = []
    for start in range(0, len(data.records), chunk):
        out.append(model.predict_proba(data.frame(data.records.iloc[start: start + chunk])))
    return np.vstack(out)
