"""The CNN's inference: the model spec (everything besides the weights) and ``CNNPredictor``.

A record's prediction aggregates its windows, as the spec's ``aggregation`` says:

- ``mean_log_proba`` (the network's own window head): the mean of the windows' log-probabilities,
  renormalised (the normalised geometric mean of their probabilities). Treating the windows as
  independent looks at the same record, their evidence adds in log space; a class that some
  windows find nearly impossible loses more than under an arithmetic mean.
- ``record_head`` (models trained since the record head, ``cnn_record_head``): the record head,
  a linear layer refitted on noisy and augmented training records, on the mean of the windows'
  embeddings and, in a spec with a ``speed_basis`` (models since the speed input), the record's
  shaft speed (``cnn_net.speed_basis``); a window alone is read as a record of one window.

For a linear last layer the two are the same rule (the normalised mean of log-softmaxes is the
softmax of the mean logits, and the mean logit is the layer applied to the mean embedding): what
differs is the layer, fitted to single windows or to records. Either is a mean over the windows,
so the result does not depend on how many windows the record has. ``predict_log_proba`` returns it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import torch

from rubdx.classes import CLASSES
from rubdx.models.cnn_input import OrderTracking, Preprocessing, window_offsets
from rubdx.models.cnn_net import MEAN_LOG_PROBA, RECORD_HEAD, WDCNN, Architecture, build_network, speed_basis
from rubdx.models.pooling import normalise_log_proba

# version of the JSON spec written beside the weights (2: order_tracking.speed_search_hz;
# 3: aggregation may be record_head; 4: the record head may read the speed, speed_basis)
FORMAT = "rubdx-cnn1d/4"
AGGREGATIONS = (MEAN_LOG_PROBA, RECORD_HEAD)


def model_spec(window: int, eval_hop: int, fs_hz: float, scale: str, a0_m_s2: float, architecture: Architecture,
               order_tracking: OrderTracking, speed_search_hz: tuple[float, float] | None = None,
               aggregation: str = MEAN_LOG_PROBA) -> dict:
    """Everything besides the weights that inference needs (written as JSON beside them):
    ``window`` and ``eval_hop`` in samples, the training rate ``fs_hz``, the input scaling
    (``cnn_net.SignedLog``), the network's sizes, the preprocessing (``cnn_input``) with
    where a missing speed is searched (the training domain's ``speed_search_hz``), and how a
    record's windows are pooled (``AGGREGATIONS``)."""
    if aggregation not in AGGREGATIONS:
        raise ValueError(f"aggregation: one of {AGGREGATIONS}, got {aggregation!r}")
    ot = order_tracking
    return {"format": FORMAT, "classes": list(CLASSES), "window": int(window),
            "fs_hz": float(fs_hz), "eval_hop": int(eval_hop),
            "input": {"scale": str(scale), "a0_m_s2": float(a0_m_s2)},
            "order_tracking": {"enabled": bool(ot.enabled), "samples_per_rev": float(ot.samples_per_rev),
                               "speed": str(ot.speed),
                               "speed_search_hz": None if speed_search_hz is None
                               else [float(v) for v in speed_search_hz]},
            "architecture": architecture.to_dict(),
            "aggregation": aggregation}


@dataclass
class CNNPredictor:
    """A trained network with its spec: model-input frame -> (n, 4) probabilities per record."""

    net: WDCNN
    spec: dict
    batch: int = 256
    prep: Preprocessing = field(init=False)

    def __post_init__(self):
        aggregation = self.spec.get("aggregation", MEAN_LOG_PROBA)
        if aggregation not in AGGREGATIONS:
            raise ValueError(f"CNN spec: aggregation must be one of {AGGREGATIONS}, got {aggregation!r}")
        if (getattr(self.net, "record_head", None) is not None) != (aggregation == RECORD_HEAD):
            raise ValueError(f"CNN spec: aggregation {aggregation!r} does not match the network, which "
                             f"{'has' if getattr(self.net, 'record_head', None) is not None else 'has no'} record head")
        self.prep = Preprocessing.from_spec(self.spec)
        self.net.eval()

    @classmethod
    def load(cls, weights_path, spec: dict) -> "CNNPredictor":
        net = build_network(spec)
        net.load_state_dict(torch.load(weights_path, map_location="cpu", weights_only=True))
        return cls(net, spec)

    def windows(self, frame: pd.DataFrame, offsets: bool = False,
                speeds: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """All windows (n_windows, window) of the frame's records and each record's window count;
        with ``offsets``, also where each window starts in its record, in samples of the record as
        given (before order tracking resamples it)."""
        signals = [np.asarray(s, dtype=np.float32) for s in frame["signal"]]
        fs = frame["fs_hz"].to_numpy(float)
        speed = self.record_speeds(frame) if speeds is None else speeds  # ``record_speeds``, once
        W, hop = int(self.spec["window"]), int(self.spec["eval_hop"])
        chunks, counts, starts = [], [], []
        for x, f, s in zip(signals, fs, speed):
            n_given = len(x)
            x = self.prep.apply(x, f, s)
            offs = window_offsets(len(x), W, hop)
            starts.append(offs * (n_given / max(len(x), 1)))
            if len(x) < W:
                x = np.pad(x, (0, W - len(x)))
            view = np.lib.stride_tricks.sliding_window_view(x, W)
            chunks.append(view[offs])
            counts.append(len(offs))
        if not chunks:
            out = (np.zeros((0, W), np.float32), np.zeros(0, np.int64))
            return (*out, np.zeros(0)) if offsets else out
        out = (np.concatenate(chunks), np.asarray(counts, dtype=np.int64))
        return (*out, np.concatenate(starts)) if offsets else out

    def record_speeds(self, frame: pd.DataFrame) -> np.ndarray:
        """The shaft speed (Hz) each record is read at: its ``speed_hz``, or under order tracking
        the preprocessing's (``cnn_input.Preprocessing.speeds``: estimated where missing)."""
        speed = frame["speed_hz"].to_numpy(float)
        if not self.prep.order_tracking:
            return speed
        return self.prep.speeds([np.asarray(s, dtype=np.float32) for s in frame["signal"]],
                                frame["fs_hz"].to_numpy(float), speed)

    @property
    def pools_embeddings(self) -> bool:
        """Whether records are read by the record head (``aggregation: record_head``)."""
        return self.spec.get("aggregation") == RECORD_HEAD

    @torch.inference_mode()
    def _batched(self, fn, x: np.ndarray, width: int) -> np.ndarray:
        """``fn`` over ``x`` (rows) ``batch`` rows at a time on the network's device: (len(x), width) float64."""
        out = np.empty((len(x), width), dtype=np.float64)
        device = next(self.net.parameters()).device  # the CPU, or a GPU during training
        for a in range(0, len(x), self.batch):
            xb = torch.from_numpy(np.ascontiguousarray(x[a:a + self.batch], dtype=np.float32)).to(device)
            out[a:a + self.batch] = fn(xb).double().cpu().numpy()
        return out

    def window_embeddings(self, windows: np.ndarray) -> np.ndarray:
        """(n_windows, fc) embeddings of the windows (``WDCNN.embed``)."""
        return self._batched(self.net.embed, windows, int(self.spec["architecture"]["fc"]))

    def head_inputs(self, embeddings: np.ndarray, speed_hz: np.ndarray | None) -> np.ndarray:
        """What the record head reads: ``embeddings`` (n, fc), then the ``speed_basis`` of each
        row's shaft speed (Hz) when the spec has one (``speed_hz`` is then required)."""
        basis = self.spec.get("speed_basis")
        if not basis:
            return embeddings
        if speed_hz is None:
            raise ValueError("this CNN's record head reads the shaft speed: give each window's speed_hz")
        return np.column_stack([embeddings, speed_basis(speed_hz, basis)])

    def window_log_proba(self, windows: np.ndarray, speed_hz: np.ndarray | None = None) -> np.ndarray:
        """(n_windows, 4) log-probabilities of each window read alone (by the record head when the
        model has one: a record of one window, at its ``speed_hz``, one per window, which a head
        with a ``speed_basis`` needs)."""
        n = len(self.spec["classes"])
        if self.pools_embeddings:
            z = self.head_inputs(self.window_embeddings(windows), speed_hz)
            return self._batched(lambda zb: torch.log_softmax(self.net.record_head(zb), dim=1), z, n)
        return self._batched(lambda xb: torch.log_softmax(self.net(xb), dim=1), windows, n)

    def record_embeddings(self, frame: pd.DataFrame, speeds: np.ndarray | None = None) -> np.ndarray:
        """(n, fc): the mean embedding of each record's windows (what the record head reads);
        ``speeds``: the frame's ``record_speeds`` when already found."""
        win, counts = self.windows(frame, speeds=speeds)
        if len(counts) == 0:
            return np.zeros((0, int(self.spec["architecture"]["fc"])))
        return _record_means(self.window_embeddings(win), counts)

    def predict_log_proba(self, frame: pd.DataFrame) -> np.ndarray:
        """(n, 4) normalised log-probabilities of the records (the module docstring's aggregation)."""
        if self.pools_embeddings:
            speed = self.record_speeds(frame) if self.spec.get("speed_basis") else None
            z = self.head_inputs(self.record_embeddings(frame, speed), speed)
            logits = self._batched(self.net.record_head, z, len(self.spec["classes"]))
            return normalise_log_proba(logits)  # in float64: the probabilities sum to 1 to its precision
        win, counts = self.windows(frame)
        if len(counts) == 0:
            return np.zeros((0, len(self.spec["classes"])))
        return normalise_log_proba(_record_means(self.window_log_proba(win), counts))

    def predict_proba(self, frame: pd.DataFrame) -> np.ndarray:
        return np.exp(self.predict_log_proba(frame))


def _record_means(rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The mean of each record's rows, records given as consecutive ``counts`` rows."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return np.add.reduceat(rows, starts, axis=0) / counts[:, None]
