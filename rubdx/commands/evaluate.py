"""``rubdx evaluate model=URI data=DIR`` (conf/apply/evaluate.yaml): metrics per class, macro-F1
and the confusion matrix, printed and logged to MLflow."""
from __future__ import annotations

import sys

from rubdx.classes import CLASSES
from rubdx.dataset import Dataset
from rubdx.errors import ConfigError


def one_model(value, command: str) -> str:
    """``model=``'s one URI or path for ``command``; a list (an ensemble, which ``rubdx predict``
    alone classifies) refused."""
    if isinstance(value, (list, tuple)):
        raise ConfigError(f"model: {command} reads one model; a list (an ensemble) is for rubdx predict "
                          f"(got {len(value)} models)")
    return str(value)


def speed_margin(cfg: dict) -> float:
    """``speed_margin`` of conf/apply/evaluate.yaml, a share >= 0."""
    try:
        margin = float(cfg.get("speed_margin", 0.0))
    except (TypeError, ValueError):
        margin = -1.0
    if not margin >= 0.0:
        raise ConfigError(f"speed_margin: a share >= 0 of the training speed range, got {cfg.get('speed_margin')!r}")
    return margin


def evaluate(cfg: dict) -> dict:
    """Run ``rubdx evaluate``; return the metrics."""
    for key in ("model", "data"):
        if cfg.get(key) in (None, "", "???"):
            raise ConfigError(f"{key}: required, e.g. model=runs:/RUN_ID/model data=data/rig_seed1")
    one_model(cfg["model"], "rubdx evaluate")
    margin = speed_margin(cfg)
    data = Dataset(cfg["data"])  # a missing dataset fails before the model is loaded (and imported: ~2.5 s)
    from rubdx.models.loading import load_model
    from rubdx.models.train import evaluate_model

    model = load_model(str(cfg["model"]), cfg.get("tracking_uri"))
    gaps = model.domain.dataset_gaps(data.fs_hz, data.n_samples, data.records["speed_hz"].to_numpy(),
                                     data.records["n_blades"].to_numpy(), margin)
    if gaps:
        print(f"rubdx evaluate: warning: {data.root} lies outside the model's training domain: {'; '.join(gaps)}. "
              "The scores below are not the model's on what it was trained for (rubdx predict resamples, cuts "
              "windows and flags each record). The run carries them as its tag out_of_domain.", file=sys.stderr)
    m = evaluate_model(model, data, cfg.get("tracking_uri"), str(cfg["experiment"]), cfg.get("run_name"),
                       str(cfg["model"]), gaps)
    print(f"{'class':<12} {'precision':>9} {'recall':>7} {'f1':>7} {'n':>6}")
    for c in CLASSES:
        print(f"{c:<12} {m['precision_' + c]:9.4f} {m['recall_' + c]:7.4f} {m['f1_' + c]:7.4f} {m['support_' + c]:6d}")
    print(f"macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  log-loss {m['log_loss']:.4f}")
    print("confusion matrix (rows true, columns predicted, order " + ", ".join(CLASSES) + "):")
    for row in m["confusion_matrix"]:
        print("  " + " ".join(f"{v:5d}" for v in row))
    return m
