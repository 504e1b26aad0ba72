"""Small spectral functions over arrays, in the style of ``scipy.signal`` (an ``axis`` argument).

Amplitudes are single-sided peak amplitudes in the signal's unit: a sine of amplitude A at a bin
frequency reads A (Hann window, corrected by its coherent gain).
"""
from __future__ import annotations

import numpy as np
from scipy.signal import get_window


def amplitude_spectrum(x: np.ndarray, fs: float, axis: int = -1, window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and single-sided peak amplitude spectrum of ``x`` along ``axis``."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[axis]
    w = get_window(window, n, fftbins=True)
    shape = [1] * x.ndim
    shape[axis] = n
    xw = (x - x.mean(axis=axis, keepdims=True)) * w.reshape(shape)
    spec = np.abs(np.fft.rfft(xw, axis=axis)) * (2.0 / w.sum())
    return np.fft.rfftfreq(n, 1.0 / fs), spec


def real_cepstrum(x: np.ndarray, fs: float, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Quefrencies (s) and real cepstrum ifft(log|fft(x)|) of ``x`` along ``axis``
    (Randall, Vibration-based Condition Monitoring, 2011, Sec. 3.7)."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[axis]
    mag = np.abs(np.fft.fft(x - x.mean(axis=axis, keepdims=True), axis=axis))
    floor = np.finfo(np.float64).tiny + 1e-12 * mag.max(axis=axis, keepdims=True)
    ceps = np.fft.ifft(np.log(mag + floor), axis=axis).real
    return np.arange(n) / fs, ceps


def band_max(freqs: np.ndarray, spec: np.ndarray, center: float, half_width: float, axis: int = -1) -> np.ndarray:
    """Largest value of ``spec`` within ``|f - center| <= half_width`` along ``axis``."""
    sel = np.abs(freqs - center) <= half_width
    if not sel.any():
        raise ValueError(f"no frequency bin within {half_width} of {center}")
    return np.take(spec, np.flatnonzero(sel), axis=axis).max(axis=axis)


def band_median(freqs: np.ndarray, spec: np.ndarray, low: float, high: float, axis: int = -1) -> np.ndarray:
    """Median of ``spec`` over ``low <= f <= high`` along ``axis`` (a robust local floor)."""
    sel = (freqs >= low) & (freqs <= high)
    if not sel.any():
        raise ValueError(f"no frequency bin within [{low}, {high}]")
    return np.median(np.take(spec, np.flatnonzero(sel), axis=axis), axis=axis)
