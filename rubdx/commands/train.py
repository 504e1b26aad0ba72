"""``rubdx train data=DIR model=M`` (conf/train.yaml): parse the config (``settings``, and for
the CNN ``cnn_settings``), pick the trainer by the model's kind (``sklearn`` baselines or the
``torch`` CNN), print the model URI last."""
from __future__ import annotations

import copy
import math
from pathlib import Path

from rubdx.dataset import Dataset
from rubdx.errors import ConfigError
from rubdx.models.train_settings import TrainSettings

KINDS = ("sklearn", "torch")
FEATURE_RUNTIME = ("workers", "chunk_size")  # how the features run, not what they compute: not in a run's hash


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
    snr = _snr_range(augment, "noise_snr_db")
    sev_copies = augment.get("severity_copies", 0)
    if isinstance(sev_copies, bool) or not isinstance(sev_copies, int) or sev_copies < 0:
        raise ConfigError(f"augment.severity_copies: a whole number >= 0, got {sev_copies!r}")
    sev_snr = _snr_range(augment, "severity_snr_db")
    return TrainSettings(data=Path(str(data)), seed=seed, val_fraction=_number(cfg, "split.val_fraction"),
                         test_fraction=_number(cfg, "split.test_fraction"), model=dict(model),
                         features=dict(cfg.get("features") or {}), noise_copies=copies,
                         noise_snr_db=snr, tracking_uri=cfg.get("tracking_uri"),
                         experiment=str(cfg["experiment"]), run_name=cfg.get("run_name"), params=cfg,
                         severity_copies=sev_copies, severity_snr_db=sev_snr)


def _snr_range(augment: dict, key: str) -> tuple[float, float]:
    """``augment[key]`` as (low, high) dB, low <= high ([0, 0] where it is missing)."""
    snr = augment.get(key, [0.0, 0.0])
    try:
        low, high = (float(v) for v in snr) if isinstance(snr, (list, tuple)) else (1.0, 0.0)
    except (TypeError, ValueError):
        low, high = 1.0, 0.0  # not two numbers: refused below
    if low > high:
        raise ConfigError(f"augment.{key}: [low, high] in dB with low <= high, got {snr!r}")
    return low, high


def _get(cfg: dict, key: str):
    """``cfg`` at the dotted ``key``; None where it is missing."""
    v = cfg
    for part in key.split("."):
        v = v.get(part) if isinstance(v, dict) else None
    return v


def _positive_int(cfg: dict, key: str, value=None) -> int:
    v = _get(cfg, key) if value is None else value
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ConfigError(f"{key}: a positive integer, got {v!r}")
    return v


def _float(cfg: dict, key: str, default: float) -> float:
    """The number at ``key``, ``default`` where it is missing or null."""
    return float(default) if _get(cfg, key) is None else _number(cfg, key)


def _snr_list(cfg: dict, key: str) -> tuple[float, ...]:
    """A list of SNRs in dB at ``key`` (missing or null: none), each a finite number."""
    v = _get(cfg, key)
    v = [] if v is None else v
    if not (isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                 and math.isfinite(x) for x in v)):
        raise ConfigError(f"{key}: a list of SNRs in dB, e.g. [-5.0, 0.0] ([] for clean validation only), got {v!r}")
    return tuple(float(x) for x in v)


def _pair(cfg: dict, key: str, default=None) -> tuple[float, float]:
    v = _get(cfg, key)
    v = default if v is None else v
    if not (isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
        raise ConfigError(f"{key}: [low, high], got {v!r}")
    return float(v[0]), float(v[1])


def _cnn_augment(cfg: dict):
    """``model.training.augment`` as an ``Augment``, or None when it is off."""
    from rubdx.models.cnn_data import Augment

    a = _get(cfg, "model.training.augment")
    if not a or not a.get("enabled", True):
        return None
    key = "model.training.augment"
    values = (_number(cfg, f"{key}.gain"), _number(cfg, f"{key}.noise_prob"), _pair(cfg, f"{key}.snr_db"),
              bool(a.get("jitter")), _float(cfg, f"{key}.stretch_prob", 0.0), _pair(cfg, f"{key}.stretch", (1.0, 1.0)),
              _float(cfg, f"{key}.eq_prob", Augment.eq_prob), _float(cfg, f"{key}.eq_db", Augment.eq_db),
              _pair(cfg, f"{key}.eq_band_hz", Augment.eq_band_hz),
              _positive_int(cfg, f"{key}.eq_bumps", _get(cfg, f"{key}.eq_bumps") or Augment.eq_bumps),
              _float(cfg, f"{key}.eq_width_oct", Augment.eq_width_oct))
    try:
        return Augment(*values)
    except ValueError as exc:  # Augment's own check of the stretch
        raise ConfigError(f"model.training.{exc}") from None


def cnn_settings(cfg: dict, base: TrainSettings | None = None):
    """``CNNTrainSettings`` from the resolved conf/train.yaml with a torch model (conf/model/cnn1d.yaml):
    every key checked before any work, a ``ConfigError`` naming the key otherwise."""
    from rubdx.models.cnn_input import OrderTracking
    from rubdx.models.cnn_net import SCALES, Architecture, resolve_device
    from rubdx.models.cnn_train import VOLATILE, CNNTrainSettings, TrainingParams
    from rubdx.models.tracking import flatten

    base = base or settings(cfg)
    m = base.model
    for k in ("window", "training.epochs", "training.batch_size", "training.train_hop", "training.eval_hop"):
        _positive_int(cfg, f"model.{k}")
    t = m["training"]
    if t.get("schedule") not in ("onecycle", "cosine"):
        raise ConfigError(f"model.training.schedule: onecycle or cosine, got {t.get('schedule')!r}")
    if t.get("optimizer", "adamw") != "adamw":
        raise ConfigError(f"model.training.optimizer: adamw, got {t.get('optimizer')!r}")
    if _get(cfg, "model.input.scale") not in SCALES:
        raise ConfigError(f"model.input.scale: signed_log or linear, got {_get(cfg, 'model.input.scale')!r}")
    if not _number(cfg, "model.input.a0_m_s2") > 0:
        raise ConfigError(f"model.input.a0_m_s2: must be > 0, got {_get(cfg, 'model.input.a0_m_s2')!r}")
    ot = (bool(_get(cfg, "model.order_tracking.enabled")), _number(cfg, "model.order_tracking.samples_per_rev"),
          str(_get(cfg, "model.order_tracking.speed")))
    try:
        order = OrderTracking(*ot)
    except ValueError as exc:  # its own check of speed and samples_per_rev
        raise ConfigError(f"model.{exc}") from None
    channels = _get(cfg, "model.architecture.channels")
    if not isinstance(channels, (list, tuple)) or len(channels) < 2:
        raise ConfigError(f"model.architecture.channels: at least two convolutions' filters, got {channels!r}")
    arch = Architecture(*(_positive_int(cfg, f"model.architecture.{k}") for k in ("first_kernel", "first_stride")),
                        tuple(_positive_int(cfg, "model.architecture.channels", c) for c in channels),
                        _positive_int(cfg, "model.architecture.kernel"), _positive_int(cfg, "model.architecture.fc"),
                        _number(cfg, "model.architecture.dropout"))
    if not 0 <= arch.dropout <= 1:
        raise ConfigError(f"model.architecture.dropout: in [0, 1], got {arch.dropout}")
    epochs = t["epochs"]
    training = TrainingParams(
        epochs=epochs, patience=_positive_int(cfg, "model.training.patience", t.get("patience") or epochs),
        batch_size=t["batch_size"], train_hop=t["train_hop"], eval_hop=t["eval_hop"],
        lr=_number(cfg, "model.training.lr"), weight_decay=_number(cfg, "model.training.weight_decay"),
        schedule=t["schedule"], pct_start=_float(cfg, "model.training.pct_start", 0.3),
        label_smoothing=_float(cfg, "model.training.label_smoothing", 0.0),
        val_noise_snr_db=_snr_list(cfg, "model.training.val_noise_snr_db"))
    device = str(m.get("device") or "auto")
    try:
        resolve_device(device)  # cuda without a GPU is refused before any work
    except ValueError as exc:
        raise ConfigError(f"model.{exc}") from None
    halt = m.get("halt_after_epoch")
    head = m.get("record_head")
    if not isinstance(head, dict) or not {"enabled", "C"} <= set(head) <= {"enabled", "C", "speed_knots"}:
        raise ConfigError(f"model.record_head: a mapping of enabled, C and speed_knots, got {head!r}")
    knots = head.get("speed_knots", 0)
    if isinstance(knots, bool) or not isinstance(knots, int) or knots < 0 or knots == 1:
        raise ConfigError(f"model.record_head.speed_knots: 0 (no speed) or an integer >= 2, got {knots!r}")
    if not isinstance(head["enabled"], bool):
        raise ConfigError(f"model.record_head.enabled: true or false, got {head['enabled']!r}")
    cs = list(head["C"]) if isinstance(head["C"], (list, tuple)) else [head["C"]]
    if not cs or any(isinstance(c, bool) or not isinstance(c, (int, float)) or not 0 < c < math.inf for c in cs):
        raise ConfigError(f"model.record_head.C: a finite number > 0 or a list of them, got {head['C']!r}")
    record_head_cs = tuple(float(c) for c in cs) if head["enabled"] else None
    model = {k: v for k, v in m.items() if k not in VOLATILE}
    # the baselines' features and noisy copies (features, augment) are what the severity
    # regressors beside the network are fitted on; the network's own augmentation is model.training.augment
    top = {k: v for k, v in cfg.items() if k not in ("data", "model")}
    return CNNTrainSettings(
        data=base.data, seed=base.seed, val_fraction=base.val_fraction, test_fraction=base.test_fraction,
        name=str(m["name"]), window=m["window"], scale=str(m["input"]["scale"]),
        a0_m_s2=float(m["input"]["a0_m_s2"]), architecture=arch, order_tracking=order, training=training,
        augment=_cnn_augment(cfg), threads=_positive_int(cfg, "model.threads", m.get("threads") or 1),
        deterministic=bool(m.get("deterministic", True)), device=device, checkpoint_dir=Path(m.get("checkpoint_dir") or "cnn_runs"),
        run_dir=Path(m["run_dir"]) if m.get("run_dir") else None, resume=bool(m.get("resume")),
        halt_after_epoch=None if halt is None else _positive_int(cfg, "model.halt_after_epoch"),
        tracking_uri=base.tracking_uri, experiment=base.experiment, run_name=base.run_name,
        identity=copy.deepcopy({"seed": cfg["seed"], "split": cfg["split"], "model": model,
                                "features": {k: v for k, v in base.features.items() if k not in FEATURE_RUNTIME},
                                "augment": cfg.get("augment") or {}}),
        params={**flatten(top), **flatten(model, "model.")}, baseline=base, record_head_cs=record_head_cs,
        record_head_speed_knots=int(knots))


def train(cfg: dict) -> str:
    """Run ``rubdx train``; return (and print last) the model URI."""
    s = settings(cfg)
    Dataset(s.data)  # a missing or incomplete DATASET is refused before the trainers are imported (~3 s)
    if s.model["kind"] == "torch":
        from rubdx.models.cnn_train import train_cnn  # torch only when asked for

        uri = train_cnn(cnn_settings(cfg, s))
    else:
        from rubdx.models.train import train_baseline

        uri = train_baseline(s)
    print(uri)
    return uri
