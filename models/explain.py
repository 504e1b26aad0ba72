"""What weighed most in one reading (issue 15): per-recording attributions behind a label.

All three are occlusions: a part of the input is replaced by a neutral value and the drop in the
label's log-probability (for the features: its log-odds) is that part's weight (Zeiler & Fergus,
ECCV 2014, for images; for features, the single-feature case of Strumbelj & Kononenko, JMLR 2010).
A positive weight pushed the reading towards its label, a negative one away from it. Interactions
between parts are not split out: the weights do not add up to the prediction, they rank what it
leaned on.

- ``feature_contributions`` (the baselines): each feature set to its training median
  (``feature_reference``, logged with the model) in every window, one at a time, read by the
  classifier. The drop is in the label's log-odds against the other classes: a confident reading
  (p = 0.995) moves its log-probability by thousandths where its log-odds move by the feature's
  share, so the ranking is the features', not the rounding's. Where the model parts light from
  severe by the estimated contact fraction (``models.rub_split``: the severity the report shows),
  a rub label's features weigh the rub, light plus severe, against normal and unbalance.
- ``cnn_window_weights`` (the CNN): the label's log-probability in each of the network's windows
  against their mean; the recording's reading is their mean (``models.pooling``).
- ``revolution_weights`` (any model, drawn for the CNN): each sector of the shaft revolution set
  to zero in the whole recording, angles from its first sample as the blade slots' are
  (``rubdx.report.blades``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from rubdx.models.loading import CNNModel, LoadedModel, small_batch_threads
from rubdx.models.pooling import log_proba
from rubdx.models.severity import RUB_IDS

REVOLUTION_SECTORS = 36  # 10 deg of shaft angle per occluded sector: a third of a 12-blade pitch
FEATURE_REFERENCE = "feature_reference"  # the model metadata's training medians, per feature name


def window_frame(windows: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int) -> pd.DataFrame:
    """A model input frame of one recording's windows (rows of m/s^2 at the model's ``fs_hz``)."""
    k = len(windows)
    return pd.DataFrame({"signal": list(windows), "fs_hz": [float(fs_hz)] * k, "speed_hz": [float(speed_hz)] * k,
                         "n_blades": [int(n_blades)] * k})


def _log_label(proba: np.ndarray, label_id: int) -> np.ndarray:
    return log_proba(np.asarray(proba, float)[..., label_id])


def _row_starts(frame: pd.DataFrame) -> np.ndarray:
    """Where each row's signal starts in the recording they cut (samples)."""
    return np.concatenate([[0], np.cumsum([len(s) for s in frame["signal"]])[:-1]]).astype(np.int64)


@dataclass(frozen=True)
class FeatureContribution:
    """One feature's part in a reading: its value (median over the windows), the training
    median it is set to, and the mean drop of the label's log-odds when it is."""

    name: str
    value: float
    reference: float
    weight: float


def feature_reference(names: list[str], F: np.ndarray) -> dict[str, float]:
    """The training medians of the features ``F`` (rows x ``names``), logged with a baseline."""
    return {n: float(v) for n, v in zip(names, np.median(np.asarray(F, float), axis=0))}


def feature_contributions(model: LoadedModel, frame: pd.DataFrame, label_id: int) -> list[FeatureContribution] | None:
    """Every feature of a baseline's reading of ``frame`` (one recording's windows), largest
    |weight| first; None for a model without named features or without a ``feature_reference``
    (the CNN; a baseline logged before it)."""
    reference = model.metadata.get(FEATURE_REFERENCE)
    parts = model.severity_steps()
    if not reference or parts is None or not hasattr(parts[1], "predict_proba"):  # the CNN reads no features
        return None
    features, classifier = parts
    names = list(features.get_feature_names_out())
    if set(names) - set(reference):
        return None
    F = np.asarray(features.transform(frame), float)
    w, f = F.shape
    ref = np.array([reference[n] for n in names])
    occluded = np.repeat(F[:, None, :], f, axis=1)  # (window, occluded feature, feature)
    occluded[:, np.arange(f), np.arange(f)] = ref
    both = np.vstack([F, occluded.reshape(w * f, f)])
    # light and severe are parted by the estimated fraction (models.rub_split, the report's severity):
    # for a rub label read so, the features weigh the rub, light plus severe, against the rest
    split = getattr(classifier, "rub_split", None) is not None and label_id in RUB_IDS
    with small_batch_threads(len(both)):
        proba = classifier.predict_proba(both)
    p = proba[:, list(RUB_IDS)].sum(axis=1) if split else proba[:, label_id]
    lp = log_proba(p) - log_proba(1.0 - p)  # log-odds
    weight = (lp[:w, None] - lp[w:].reshape(w, f)).mean(axis=0)
    value = np.median(F, axis=0)
    out = [FeatureContribution(n, float(v), float(r), float(d)) for n, v, r, d in zip(names, value, ref, weight)]
    return sorted(out, key=lambda c: -abs(c.weight))


def cnn_window_weights(model: LoadedModel, frame: pd.DataFrame, label_id: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(start of each of the network's windows in s from the recording's start, the label's
    log-probability in it minus the mean over the windows) for a CNN's reading of ``frame`` (one
    recording's consecutive windows); None for another model."""
    if not isinstance(model.estimator, CNNModel):
        return None
    predictor = model.estimator.predictor
    windows, counts, starts = predictor.windows(frame, offsets=True)
    lp = predictor.window_log_proba(windows, np.repeat(predictor.record_speeds(frame), counts))[:, label_id]
    t = (np.repeat(_row_starts(frame), counts) + starts) / frame["fs_hz"].to_numpy(float)[0]
    return t, lp - lp.mean()


def revolution_weights(model: LoadedModel, frame: pd.DataFrame, label_id: int,
                       sectors: int = REVOLUTION_SECTORS) -> np.ndarray:
    """(sectors,) the mean drop of the label's log-probability over ``frame``'s windows (one
    recording's, consecutive, at one rate and speed) when the samples of that sector of the shaft
    revolution are set to zero; sector k spans k * 360 / sectors deg from the recording's first
    sample in the direction of rotation."""
    fs, speed = float(frame["fs_hz"].iloc[0]), float(frame["speed_hz"].iloc[0])
    signals = [np.asarray(s, np.float64) for s in frame["signal"]]
    sector = [np.floor(((o + np.arange(len(s))) / fs * speed % 1.0) * sectors).astype(int) % sectors
              for o, s in zip(_row_starts(frame), signals)]
    base = _log_label(model.predict_proba(frame), label_id)
    drop = np.empty(sectors)
    for k in range(sectors):  # one silenced copy of the recording at a time (a long one is large)
        silenced = frame.copy()
        silenced["signal"] = [np.where(sec == k, 0.0, s) for s, sec in zip(signals, sector)]
        drop[k] = np.mean(base - _log_label(model.predict_proba(silenced), label_id))
    return drop
