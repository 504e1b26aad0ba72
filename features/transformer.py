"""``CasingFeatures``: the scikit-learn transformer over records of casing acceleration.

Input: a pandas DataFrame with one row per record and the columns ``signal`` (a 1-D float array
in m/s^2), ``fs_hz``, ``speed_hz`` and ``n_blades`` (``rubdx.records_frame`` builds it from a
DATASET or from recordings). Output: the features of ``features.extract.casing_features`` in the
order of ``get_feature_names_out()``. Records are processed in chunks of equal length and rate.

``level="relative"`` expresses every absolute level (log RMS, log peak, the shaft-order and
blade-pass amplitudes) against the machine's healthy 1X at the record's speed, in decades: the
frame's ``healthy_1x_m_s2`` column where it has one (simulated records know theirs), else the
``baseline`` curve measured on the machine's healthy recordings (``rubdx adapt``): log10 of the
healthy 1X (m/s^2) at the knots ``speed_hz``, interpolated linearly in log10 speed and held
constant beyond the end knots. "Unbalance" then means
1X grown past this machine's healthy level, as vibration practice judges it (ISO 20816-1: changes
from a baseline), not past one rig's absolute level.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from rubdx.features.extract import FeatureSettings, casing_features

REQUIRED_COLUMNS = ("signal", "fs_hz", "speed_hz", "n_blades")
HEALTHY_1X_COLUMN = "healthy_1x_m_s2"
LEVELS = ("absolute", "relative")
BASELINE_KEYS = ("speed_hz", "log10_1x")


def is_absolute_level(name: str) -> bool:
    """Features that are log10 of a level in m/s^2 (the rest are ratios or shapes)."""
    return name in ("log_rms", "log_peak") or (name.startswith("log_amp_") and "_rel_" not in name)


def healthy_1x_law(baseline: dict, speed_hz: np.ndarray) -> np.ndarray:
    """The healthy 1X (m/s^2) at ``speed_hz`` of a ``baseline`` curve (see the module docstring)."""
    knots = np.log10(np.asarray(baseline["speed_hz"], float))
    return 10.0 ** np.interp(np.log10(np.asarray(speed_hz, float)), knots, np.asarray(baseline["log10_1x"], float))


class CasingFeatures(TransformerMixin, BaseEstimator):
    """Time-domain, order, blade-pass, sideband, cepstral, envelope, band and time-synchronous
    average features.

    Parameters mirror ``features.extract.FeatureSettings``; ``chunk_size`` records are computed at
    once (32-128 keeps the working set in cache; see benchmarks/bench_features.py).
    """

    def __init__(self, orders=(0.5, 1.0, 1.5, 2.0, 3.0), order_tolerance=0.02, bpf_harmonics=3,
                 n_sidebands=3, floor_snr=3.0, rahmonics=3, envelope_band_hz=(1000.0, 8000.0),
                 band_edges_hz=(0.0, 200.0, 1000.0, 10240.0), chunk_size=64, workers=2, level="absolute",
                 baseline=None, speed=True):
        self.orders = orders
        self.order_tolerance = order_tolerance
        self.bpf_harmonics = bpf_harmonics
        self.n_sidebands = n_sidebands
        self.floor_snr = floor_snr
        self.rahmonics = rahmonics
        self.envelope_band_hz = envelope_band_hz
        self.band_edges_hz = band_edges_hz
        self.chunk_size = chunk_size
        self.workers = workers
        self.level = level
        self.baseline = baseline
        self.speed = speed

    def __setstate__(self, state: dict) -> None:
        # a model saved before the speed feature (features.extract) reads the features it was fitted on
        super().__setstate__({"speed": False, **state})

    def settings(self) -> FeatureSettings:
        return FeatureSettings(tuple(self.orders), float(self.order_tolerance), int(self.bpf_harmonics),
                               int(self.n_sidebands), float(self.floor_snr), int(self.rahmonics),
                               tuple(self.envelope_band_hz), tuple(self.band_edges_hz), int(self.workers),
                               bool(self.speed))

    def fit(self, X: pd.DataFrame, y=None) -> "CasingFeatures":
        _check_frame(X)
        if int(self.chunk_size) < 1:
            raise ValueError(f"chunk_size must be >= 1, got {self.chunk_size}")
        if self.level not in LEVELS:
            raise ValueError(f"level must be one of {LEVELS}, got {self.level!r}")
        if self.baseline is not None and sorted(self.baseline) != sorted(BASELINE_KEYS):
            raise ValueError(f"baseline must have the keys {BASELINE_KEYS}, got {sorted(self.baseline)}")
        names = self.settings().names()
        if self.level == "relative":
            names = [f"{n}_re_healthy_1x" if is_absolute_level(n) else n for n in names]
        self.feature_names_out_ = np.asarray(names, dtype=object)
        self.n_features_in_ = len(REQUIRED_COLUMNS)
        self.feature_names_in_ = np.asarray(REQUIRED_COLUMNS, dtype=object)
        return self

    def transform(self, X: pd.DataFrame) -> np.ndarray:
        check_is_fitted(self, "feature_names_out_")
        _check_frame(X)
        settings = self.settings()
        out = np.empty((len(X), len(self.feature_names_out_)))
        lengths = np.array([len(s) for s in X["signal"]])
        fs = X["fs_hz"].to_numpy(dtype=float)
        speed = X["speed_hz"].to_numpy(dtype=float)
        blades = X["n_blades"].to_numpy(dtype=float)
        keys = pd.DataFrame({"n": lengths, "fs": fs})
        for (n, rate), idx in keys.groupby(["n", "fs"]).indices.items():
            for start in range(0, len(idx), int(self.chunk_size)):
                rows = idx[start: start + int(self.chunk_size)]
                batch = np.stack([np.asarray(X["signal"].iloc[i], dtype=np.float32) for i in rows])
                out[rows] = casing_features(batch, float(rate), speed[rows], blades[rows], settings)
        if self.level == "relative":
            ref = np.log10(self._healthy_1x(X, speed))
            absolute = [i for i, n in enumerate(settings.names()) if is_absolute_level(n)]
            out[:, absolute] -= ref[:, None]
        return out

    def _healthy_1x(self, X: pd.DataFrame, speed: np.ndarray) -> np.ndarray:
        if HEALTHY_1X_COLUMN in X.columns:
            ref = X[HEALTHY_1X_COLUMN].to_numpy(dtype=float)
        elif self.baseline is not None:
            ref = healthy_1x_law(self.baseline, speed)
        else:
            raise ValueError(f"CasingFeatures(level='relative') needs the column {HEALTHY_1X_COLUMN!r} or a "
                             "baseline (rubdx adapt measures one from healthy recordings)")
        if not np.all(np.isfinite(ref) & (ref > 0)):
            raise ValueError(f"CasingFeatures: {HEALTHY_1X_COLUMN} must be finite and > 0")
        return ref

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        check_is_fitted(self, "feature_names_out_")
        return self.feature_names_out_.copy()


def _check_frame(X) -> None:
    if not isinstance(X, pd.DataFrame):
        raise TypeError(f"CasingFeatures takes a DataFrame with columns {list(REQUIRED_COLUMNS)}, "
                        f"got {type(X).__name__}")
    missing = [c for c in REQUIRED_COLUMNS if c not in X.columns]
    if missing:
        raise ValueError(f"CasingFeatures: missing column(s) {missing}")
    if len(X) == 0:
        raise ValueError("CasingFeatures: no records")
    for col in ("fs_hz", "speed_hz", "n_blades"):
        v = X[col].to_numpy(dtype=float)
        if not np.all(np.isfinite(v) & (v > 0)):
            raise ValueError(f"CasingFeatures: {col} must be finite and > 0 for every record")
