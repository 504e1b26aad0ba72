"""``rubdx train`` and ``rubdx evaluate`` for the scikit-learn baselines (conf/train.yaml)."""
from __future__ import annotations

from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from features.transformer import CasingFeatures
from models import tracking
from models.baselines import classifier_pipeline, full_pipeline, trusted_types
from models.loading import MODEL_FORMAT, load_model
from models.metrics import classification_metrics
from models.splits import split_records
from rubdx.classes import CLASSES
from rubdx.dataset import Dataset


def training_domain(records: pd.DataFrame, features: np.ndarray, names: list[str], fs_hz: float,
                    n_samples: int) -> dict:
    """What the model saw: rate, length, speed range, blade counts, signal level range (log10 rms)."""
    level = features[:, names.index("log_rms")]
    return {"fs_hz": fs_hz, "n_samples": n_samples,
            "speed_hz": [float(records["speed_hz"].min()), float(records["speed_hz"].max())],
            "n_blades": sorted(int(b) for b in records["n_blades"].unique()),
            "log_rms": [float(np.quantile(level, 0.005)), float(np.quantile(level, 0.995))]}


def train(cfg: dict) -> str:
    """Fit the baseline of ``cfg['model']`` on ``cfg['data']``; return (and print last) its URI."""
    model_cfg = cfg["model"]
    if model_cfg.get("kind") == "torch":
        from models.cnn_train import train_cnn  # noqa: PLC0415 - torch only when asked for

        return train_cnn(cfg)
    data = Dataset(cfg["data"])
    seed = int(cfg["seed"])
    splits = split_records(data.records, cfg["split"]["val_fraction"], cfg["split"]["test_fraction"], seed)
    clf = classifier_pipeline(model_cfg, seed)  # validates the model config before any work
    feats = CasingFeatures(**cfg["features"]).fit(data.frame(splits["train"].iloc[:1]))
    names = list(feats.get_feature_names_out())
    F = {k: feats.transform(data.frame(rows)) for k, rows in splits.items() if len(rows)}
    y = {k: rows["label_id"].to_numpy() for k, rows in splits.items()}
    F_fit, y_fit = _augmented(feats, data, splits["train"], F["train"], y["train"], cfg.get("augment") or {}, seed)
    clf.fit(F_fit, y_fit)
    pipe = full_pipeline(feats, clf)

    tracking.start(cfg.get("tracking_uri"), cfg["experiment"])
    run_name = cfg.get("run_name") or f"{model_cfg['name']} on {Path(cfg['data']).name}"
    with mlflow.start_run(run_name=run_name) as run:
        mlflow.log_params(tracking.flatten({k: v for k, v in cfg.items() if k != "data"}))
        mlflow.log_params({"data": str(cfg["data"]), **{f"n_{k}": len(v) for k, v in splits.items()}})
        tracking.log_dataset(data, "training")
        for part in ("val", "test"):
            if part in F:
                m = classification_metrics(y[part], clf.predict_proba(F[part]))
                tracking.log_evaluation(m, f"{part}_", f"{model_cfg['name']}: {part} split")
                print(f"{part}: macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  (n={m['n']})")
        _log_importances(clf, F.get("val", F["train"]), y["val"] if "val" in F else y["train"], names, seed)
        mlflow.log_text("\n".join(splits["test"]["record_id"]), "test_record_ids.txt")
        metadata = {"rubdx_model_format": MODEL_FORMAT, "kind": "sklearn", "classes": list(CLASSES),
                    "model": model_cfg["name"], "feature_settings": dict(cfg["features"]),
                    "domain": training_domain(splits["train"], F["train"], names, data.fs_hz, data.n_samples)}
        example = data.frame(splits["train"].iloc[:1])
        example["signal"] = [np.asarray(s, dtype=np.float64) for s in example["signal"]]
        signature = mlflow.models.infer_signature(example, pipe.predict_proba(example))
        mlflow.sklearn.log_model(pipe, name="model", signature=signature, input_example=example,
                                 serialization_format="skops", skops_trusted_types=trusted_types(pipe),
                                 metadata=metadata, pip_requirements=runtime_requirements())
        uri = f"runs:/{run.info.run_id}/model"
    print(uri)
    return uri


def _augmented(feats: CasingFeatures, data: Dataset, rows: pd.DataFrame, F: np.ndarray, y: np.ndarray,
               augment: dict, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The training features plus ``augment.noise_copies`` noisy copies of every training record,
    each with white noise at an SNR drawn uniformly from ``augment.noise_snr_db`` (dB re. the
    record's RMS). Training side only: validation and test records are never augmented."""
    from datagen.sensor import add_noise_at_snr

    copies = int(augment.get("noise_copies", 0))
    if copies <= 0:
        return F, y
    lo, hi = augment["noise_snr_db"]
    rng = np.random.default_rng([seed, 7])
    out_F, out_y = [F], [y]
    for _ in range(copies):
        frame = data.frame(rows)
        snr = rng.uniform(lo, hi, len(frame))
        frame["signal"] = list(add_noise_at_snr(np.stack(frame["signal"].to_numpy()), snr, rng))
        out_F.append(feats.transform(frame))
        out_y.append(y)
    return np.vstack(out_F), np.concatenate(out_y)


def runtime_requirements() -> list[str]:
    """The packages a logged baseline needs, pinned to the versions that trained it (given, so
    MLflow does not infer them by re-loading the model in a subprocess)."""
    from importlib.metadata import version

    return [f"{p}=={version(p)}" for p in ("numpy", "scipy", "numba", "pandas", "scikit-learn", "skops")]


def _log_importances(clf, F: np.ndarray, y: np.ndarray, names: list[str], seed: int) -> None:
    est = clf.steps[-1][1]
    if hasattr(est, "feature_importances_"):
        tracking.log_importances(names, np.asarray(est.feature_importances_), "impurity importance")
        return
    from sklearn.inspection import permutation_importance

    res = permutation_importance(clf, F, y, scoring="f1_macro", n_repeats=5, random_state=seed, n_jobs=1)
    tracking.log_importances(names, res.importances_mean, "permutation importance (macro-F1 drop, val)")


def evaluate(cfg: dict) -> dict:
    """Score ``cfg['model']`` on every record of ``cfg['data']`` and log an MLflow run."""
    model = load_model(str(cfg["model"]), cfg.get("tracking_uri"))
    data = Dataset(cfg["data"])
    proba = predict_dataset(model, data)
    m = classification_metrics(data.records["label_id"].to_numpy(), proba)
    tracking.start(cfg.get("tracking_uri"), cfg["experiment"])
    run_name = cfg.get("run_name") or f"evaluate {model.metadata.get('model')} on {Path(cfg['data']).name}"
    with mlflow.start_run(run_name=run_name):
        mlflow.log_params({"model_uri": str(cfg["model"]), "data": str(cfg["data"])})
        tracking.log_dataset(data, "evaluation")
        tracking.log_evaluation(m, "eval_", f"{model.metadata.get('model')} on {Path(cfg['data']).name}")
    print(f"{'class':<12} {'precision':>9} {'recall':>7} {'f1':>7} {'n':>6}")
    for c in CLASSES:
        print(f"{c:<12} {m['precision_' + c]:9.4f} {m['recall_' + c]:7.4f} {m['f1_' + c]:7.4f} {m['support_' + c]:6d}")
    print(f"macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  log-loss {m['log_loss']:.4f}")
    print("confusion matrix (rows true, columns predicted, order " + ", ".join(CLASSES) + "):")
    for row in m["confusion_matrix"]:
        print("  " + " ".join(f"{v:5d}" for v in row))
    return m


def predict_dataset(model, data: Dataset, chunk: int = 256) -> np.ndarray:
    """Probabilities (n_records, 4) for every record of ``data``, a chunk of records at a time."""
    out = []
    for start in range(0, len(data.records), chunk):
        out.append(model.predict_proba(data.frame(data.records.iloc[start: start + chunk])))
    return np.vstack(out)
