"""The accelerometer and data-acquisition chain of CONTRACT.md.

The casing x-acceleration computed at the integration rate is anti-alias filtered and decimated
to ``fs_hz`` (polyphase FIR, Kaiser window, as ``scipy.signal.resample_poly``: a delta-sigma DAQ's
digital anti-alias filter in spirit), scaled by the sensor's sensitivity ratio (actual over nominal)
and given a white sensor noise floor (RMS over the band 0..fs/2, m/s^2).
"""
from __future__ import annotations

import numpy as np
from scipy.signal import resample_poly


def decimate(signal: np.ndarray, factor: int, axis: int = -1) -> np.ndarray:
    """Anti-alias filter and keep every ``factor``-th sample along ``axis``."""
    if factor < 1:
        raise ValueError(f"decimation factor must be >= 1, got {factor}")
    if factor == 1:
        return np.asarray(signal, dtype=np.float64)
    return resample_poly(signal, 1, factor, axis=axis)


def fir_half_length(factor: int) -> int:
    """Output samples at each edge disturbed by the zero padding of ``resample_poly``'s filter
    (its default filter has 10*factor taps each side at the input rate, i.e. 10 output samples)."""
    return 10 if factor > 1 else 0


def add_sensor(signal: np.ndarray, gain: float, noise_rms: float, rng: np.random.Generator) -> np.ndarray:
    """Sensitivity ratio times the true acceleration plus white noise of RMS ``noise_rms``."""
    return gain * signal + noise_rms * rng.standard_normal(signal.shape)


def add_noise_at_snr(signals: np.ndarray, snr_db: float | np.ndarray, rng: np.random.Generator,
                     axis: int = -1) -> np.ndarray:
    """``signals`` plus white Gaussian noise ``snr_db`` dB below each record's own power along
    ``axis`` (mean removed): noise RMS = RMS(x - mean x) * 10^(-snr_db / 20). ``snr_db`` may be
    one value or one per record. Returns float32."""
    x = np.asarray(signals, dtype=np.float64)
    rms = np.sqrt(np.mean((x - x.mean(axis=axis, keepdims=True)) ** 2, axis=axis, keepdims=True))
    snr = np.asarray(snr_db, dtype=np.float64)
    if snr.ndim:
        snr = np.expand_dims(snr, axis)
    return (x + rng.standard_normal(x.shape) * rms * 10 ** (-snr / 20)).astype(np.float32)
