"""``rubdx train data=DIR model=M`` (conf/train.yaml): parse the config, pick the trainer by the
model's kind (``sklearn`` baselines or the ``torch`` CNN), print the model URI last."""
from __future__ import annotations

from pathlib import Path

from rubdx.errors import ConfigError
from rubdx.models.train import TrainSettings, train_baseline

KINDS = ("sklearn", "torch")


def _number(cfg: dict, key: str) -> float:
    v = cfg
    for part in key.split("."):
        v = (v or {}).get(part) if isinstance(v, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{key}: must be a number, got {v!r}")
    return float(v)


def settings(cfg: dict) -> TrainSettings:
    """``TrainSettings`` from the resolved conf/train.yaml; every key checked before any work."""
    data = cfg.get("data")
    if data in (None, "", "???"):
        raise ConfigError("data: give the DATASET directory, e.g. data=data/smoke")
    model = cfg.get("model")
    if not isinstance(model, dict) or model.get("kind") not in KINDS:
        raise ConfigError(f"model: a conf/model config (logreg, svm, rf, hgb, cnn1d) of kind {KINDS}, got {model!r}")
    seed = cfg.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed: a whole number >= 0, got {seed!r}")
    augment = cfg.get("augment") or {}
    copies = augment.get("noise_copies", 0)
    if isinstance(copies, bool) or not isinstance(copies, int) or copies < 0:
        raise ConfigError(f"augment.noise_copies: a whole number >= 0, got {copies!r}")
    snr = augment.get("noise_snr_db", [0.0, 0.0])
    if not (isinstance(snr, (list, tuple)) and len(snr) == 2 and float(snr[0]) <= float(snr[1])):
        raise ConfigError(f"augment.noise_snr_db: [low, high] in dB with low <= high, got {snr!r}")
    return TrainSettings(data=Path(str(data)), seed=seed, val_fraction=_number(cfg, "split.val_fraction"),
                         test_fraction=_number(cfg, "split.test_fraction"), model=dict(model),
                         features=dict(cfg.get("features") or {}), noise_copies=copies,
                         noise_snr_db=(float(snr[0]), float(snr[1])), tracking_uri=cfg.get("tracking_uri"),
                         experiment=str(cfg["experiment"]), run_name=cfg.get("run_name"), params=cfg)


def train(cfg: dict) -> str:
    """Run ``rubdx train``; return (and print last) the model URI."""
    s = settings(cfg)
    if s.model["kind"] == "torch":
        from rubdx.models.cnn_train import train_cnn  # torch only when asked for

        uri = train_cnn(cfg)
    else:
        uri = train_baseline(s)
    print(uri)
    return uri
