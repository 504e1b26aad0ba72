"""The validation records a CNN's epochs are chosen on: clean, and with white noise.

Chosen on clean validation records alone, the CNN's best epoch is often one that noise throws:
over one run's epochs the validation macro-F1 at -5 dB swung between 0.75 and 0.92 while the
clean one stayed within 0.96-0.97 (benchmarks/results/cnn_val_noise.md). ``ValidationSets`` adds
noisy copies of the same records at the SNRs of ``model.training.val_noise_snr_db`` (dB re. each
record's RMS, ``datagen.sensor.add_noise_at_snr``), drawn once, seeded, so that every epoch is
scored on the same records; an epoch's score is the mean macro-F1 over the sets (ties: the lower
mean log-loss).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from rubdx.classes import CLASSES
from rubdx.dataset import Dataset
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.models.metrics import classification_metrics

CHUNK = 256  # records per predict_proba call


def predict_rows(predictor, data: Dataset, rows: pd.DataFrame, frame: pd.DataFrame | None = None) -> np.ndarray:
    """(n, 4) probabilities of ``predictor`` (``cnn_inference.CNNPredictor``) for ``rows`` of ``data``
    (or for ``frame``, a model-input frame of those rows), CHUNK records at a time."""
    out = [np.zeros((0, len(CLASSES)))]
    for a in range(0, len(rows), CHUNK):
        part = data.frame(rows.iloc[a:a + CHUNK]) if frame is None else frame.iloc[a:a + CHUNK]
        out.append(predictor.predict_proba(part))
    return np.vstack(out)


class ValidationSets:
    """``rows`` of ``data`` clean and once per SNR in ``snr_db`` with white noise (seeded by ``seed``)."""

    def __init__(self, data: Dataset, rows: pd.DataFrame, snr_db: tuple[float, ...], seed: int) -> None:
        self.data, self.rows, self.snr_db = data, rows, tuple(float(s) for s in snr_db)
        self.labels = rows["label_id"].to_numpy()
        self.noisy = []
        for k, snr in enumerate(self.snr_db):
            frame = data.frame(rows)
            rng = np.random.default_rng([seed, 99, k])
            signals = np.stack(frame["signal"].to_numpy())
            noisy = add_noise_at_snr(signals, np.full(len(frame), snr), rng)
            frame["signal"] = list(noisy.astype(np.float32))  # what CNNPredictor reads: half the memory
            self.noisy.append(frame)

    def score(self, predictor) -> tuple[list[float], dict[str, float]]:
        """(the epoch's score [mean macro-F1, -mean log-loss], metrics: the clean set's ``val_*``
        and each noisy set's ``val_macro_f1_snr<dB>``)."""
        clean = classification_metrics(self.labels, predict_rows(predictor, self.data, self.rows))
        f1s, losses = [clean["macro_f1"]], [clean["log_loss"]]
        metrics = {"val_loss": clean["log_loss"], "val_accuracy": clean["accuracy"], "val_macro_f1": clean["macro_f1"]}
        for snr, frame in zip(self.snr_db, self.noisy):
            m = classification_metrics(self.labels, predict_rows(predictor, self.data, self.rows, frame))
            f1s.append(m["macro_f1"])
            losses.append(m["log_loss"])
            metrics[f"val_macro_f1_snr{snr:g}"] = m["macro_f1"]
        return [float(np.mean(f1s)), -float(np.mean(losses))], metrics
