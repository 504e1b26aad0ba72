"""The CNN's record head: its last layer refitted to records, on the mean of their window embeddings.

The network is trained on windows (2048 samples, 3.5 revolutions at 35 Hz); a record is 10 of
them. Its last layer was fitted to single windows, clean or noisy at random. The record head is a
new last layer, fitted to records as the protocol's tests see them: the mean of a record's
window embeddings (``WDCNN.embed``: the hidden layer, 100 values) for the training records clean
and in noisy copies, each record given one transfer path, gain and time stretch of
``model.training.augment`` and one SNR. A linear layer on the mean embedding is the normalised
mean of its windows' log-probabilities (``cnn_inference``), so the gain is the refit, not the
pooling: the window head applied to the mean embedding reads as before to the third decimal. On
another seed's 1000 records, with the same two networks: -5 dB 0.901 -> 0.920 and 0.920 -> 0.933,
clean within +0.004 (``benchmarks/results/cnn_record_head.md``). Without the per-record transfer
path and stretch the head lost 0.06 on an unseen casing; with them it moves -0.010 to +0.030.

With ``speed_knots`` the head also reads the record's shaft speed (``cnn_net.speed_basis``, hat
functions of log speed over the training records' range): the network sees a window's level and
spectrum, not the speed the level must be judged at (normal is G2.5 or less, unbalance G6.3 or
more, and the 1X those grades give rises with speed to the critical and falls after it). A
stretched copy keeps the speed it was drawn at: its level is that speed's, and a head given the
stretched speed learned nothing (normal/unbalance errors 11 -> 11 of 500 on another seed, against
11 -> 10 with the drawn one; 0 dB 12 -> 8, -5 dB 12 -> 8, 16 blades 4 -> 1, speeds below the
trained range 12 -> 8: benchmarks/results/speed_feature.md).

The fit: scikit-learn's ``LogisticRegression`` (multinomial, L2 with ``C``) on the standardised
embeddings, C chosen from ``model.record_head.C`` by cross-validation whose folds keep each
record's copies together (``chosen_c``); the scaler is folded into one ``torch.nn.Linear``:
``W' = W / sigma``, ``b' = b - W' mu``, so inference is one matrix product
(``cnn_inference.CNNPredictor``).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import torch
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import log_loss
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.preprocessing import StandardScaler

from rubdx.dataset import Dataset
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.models.cnn_data import Augment
from rubdx.models.cnn_inference import CNNPredictor
from rubdx.models.cnn_net import RECORD_HEAD, build_network, speed_basis

CHUNK = 256  # records per batch of augmentation and embedding
CV_FOLDS = 5  # folds of the choice of C


def stretch_record(x: np.ndarray, a: float) -> np.ndarray:
    """``x(a t)`` of one record (every frequency times ``a``), linearly interpolated, as the
    training windows' stretch (``cnn_data.WindowDataset``); a > 1 shortens the record to
    ``floor((n - 1) / a) + 1`` samples."""
    t = np.arange(int(np.floor((len(x) - 1) / a)) + 1) * a
    return np.interp(t, np.arange(len(x)), x).astype(np.float32)


def augmented_records(frame: pd.DataFrame, augment: Augment | None, snr_db: np.ndarray | None,
                      g: torch.Generator, rng: np.random.Generator) -> pd.DataFrame:
    """A copy of the model-input ``frame`` whose records were each given one draw of ``augment``'s
    transfer path and gain (over the whole record) and its time stretch, then white noise at
    ``snr_db`` (dB re. the record's RMS, one per record; None: none). ``augment`` None: noise only.
    The speed column is left as it was: the training windows are stretched after order tracking
    (when it is on), so a stretched record moves every order, as here."""
    out = frame.copy()
    signals = [np.asarray(s, dtype=np.float32) for s in frame["signal"]]
    if augment is not None:
        shape = dataclasses.replace(augment, noise_prob=0.0)  # the noise is drawn per record below
        fs = frame["fs_hz"].to_numpy(float)
        for k, x in enumerate(signals):
            signals[k] = shape(torch.from_numpy(x)[None], g, float(fs[k]))[0].numpy()
        a = augment.stretch_factors(len(signals), g) if augment.stretch_prob > 0 else np.ones(len(signals))
        for k in np.flatnonzero(a != 1.0):
            signals[k] = stretch_record(signals[k], float(a[k]))
    if snr_db is not None:
        signals = [add_noise_at_snr(x.astype(np.float64)[None], float(s), rng)[0] for x, s in zip(signals, snr_db)]
    out["signal"] = signals
    return out


def training_embeddings(predictor: CNNPredictor, data: Dataset, rows: pd.DataFrame, augment: Augment | None,
                        noise_copies: int, noise_snr_db: tuple[float, float],
                        seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(embeddings, labels, record index into ``rows``, the record's speed_hz) of ``rows`` of
    ``data``: each record once clean (``augment``'s shape, no noise) and ``noise_copies`` times
    with noise at an SNR uniform in ``noise_snr_db``."""
    g = torch.Generator().manual_seed(int(seed) + 7919)
    rng = np.random.default_rng([int(seed), 7919])
    E, y, groups, speed = [], [], [], []
    for a in range(0, len(rows), CHUNK):
        part = rows.iloc[a:a + CHUNK]
        frame = data.frame(part)
        for copy in range(noise_copies + 1):
            snr = None if copy == 0 else rng.uniform(noise_snr_db[0], noise_snr_db[1], len(part))
            E.append(predictor.record_embeddings(augmented_records(frame, augment, snr, g, rng)))
            y.append(part["label_id"].to_numpy())
            groups.append(np.arange(a, a + len(part)))
            speed.append(part["speed_hz"].to_numpy(float))
    return np.concatenate(E), np.concatenate(y), np.concatenate(groups), np.concatenate(speed)


def chosen_c(Z: np.ndarray, y: np.ndarray, groups: np.ndarray, Cs: tuple[float, ...]) -> float:
    """The C of ``Cs`` with the lowest log-loss over ``CV_FOLDS`` class-stratified folds that keep
    each record's copies together (``groups``: copies of one record on both sides would favour the
    weakest regularisation). One value is taken as it is; with fewer than two records of some
    class there are no folds, and the C nearest scikit-learn's default of 1 is taken."""
    if len(Cs) == 1:
        return float(Cs[0])
    record_labels = pd.Series(y).groupby(groups).first()
    n_splits = min(CV_FOLDS, int(record_labels.value_counts().min()))
    if n_splits < 2:
        return float(Cs[int(np.argmin(np.abs(np.log(Cs))))])
    classes = np.unique(y)
    loss = np.zeros(len(Cs))
    for fit, held in StratifiedGroupKFold(n_splits=n_splits).split(Z, y, groups):
        for k, C in enumerate(Cs):
            lr = LogisticRegression(C=C, max_iter=5000).fit(Z[fit], y[fit])
            proba = np.zeros((len(held), len(classes)))  # a class missing from a fold's fit part: p = 0
            proba[:, np.searchsorted(classes, lr.classes_)] = lr.predict_proba(Z[held])
            loss[k] += log_loss(y[held], proba, labels=classes) * len(held)
    return float(Cs[int(np.argmin(loss))])


def folded_linear(scaler: StandardScaler, lr: LogisticRegression) -> tuple[np.ndarray, np.ndarray]:
    """(W', b') of ``lr`` applied after ``scaler``, as one linear map of the raw embeddings:
    ``W' = W / sigma``, ``b' = b - W' mu`` (a multinomial model: its softmax gives the same
    probabilities as the two steps)."""
    w = lr.coef_ / scaler.scale_[None, :]
    return w, lr.intercept_ - w @ scaler.mean_


def fit_record_head(predictor: CNNPredictor, data: Dataset, rows: pd.DataFrame, augment: Augment | None,
                    noise_copies: int, noise_snr_db: tuple[float, float], Cs: tuple[float, ...],
                    seed: int, speed_knots: int = 0) -> tuple[CNNPredictor, float]:
    """(a predictor of the same network with a record head fitted on ``rows``
    (``training_embeddings``) and the spec's ``aggregation: record_head``, the C used: ``chosen_c``
    of ``Cs``); ``predictor`` itself is left as it was. ``speed_knots`` >= 2: the head also reads
    the ``speed_basis`` of that many knots over the rows' speed range (the spec's ``speed_basis``);
    0: the embeddings only."""
    Cs = tuple(float(c) for c in np.atleast_1d(Cs))
    if not Cs or not all(c > 0 for c in Cs):
        raise ValueError(f"record_head.C must be > 0, got {Cs}")
    if not np.isin(np.arange(len(predictor.spec["classes"])), rows["label_id"].to_numpy()).all():
        raise ValueError("record head: the training records lack a class")
    if isinstance(speed_knots, bool) or not isinstance(speed_knots, int) or speed_knots < 0 or speed_knots == 1:
        raise ValueError(f"record_head.speed_knots must be 0 (no speed) or >= 2, got {speed_knots}")
    E, y, groups, speed = training_embeddings(predictor, data, rows, augment, noise_copies, noise_snr_db, seed)
    spec = {**predictor.spec, "aggregation": RECORD_HEAD}
    spec.pop("speed_basis", None)
    if speed_knots:
        lo, hi = float(rows["speed_hz"].min()), float(rows["speed_hz"].max())
        if not lo < hi:
            raise ValueError(f"record head: the training records' speeds span nothing ({lo:g} Hz) to read speed by")
        spec["speed_basis"] = {"knots": int(speed_knots), "speed_hz": [lo, hi]}
        E = np.column_stack([E, speed_basis(speed, spec["speed_basis"])])
    scaler = StandardScaler().fit(E)
    Z = scaler.transform(E)
    C = chosen_c(Z, y, groups, Cs)
    w, b = folded_linear(scaler, LogisticRegression(C=C, max_iter=5000).fit(Z, y))
    net = build_network(spec)
    state = {k: v.detach().clone() for k, v in predictor.net.state_dict().items()}
    state["record_head.weight"] = torch.from_numpy(w.astype(np.float32))
    state["record_head.bias"] = torch.from_numpy(b.astype(np.float32))
    net.load_state_dict(state)
    return CNNPredictor(net.to(next(predictor.net.parameters()).device), spec), C
