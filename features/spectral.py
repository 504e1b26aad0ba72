"""Small spectral functions over arrays, in the style of ``scipy.signal`` (an ``axis`` argument).

Amplitudes are single-sided peak amplitudes in the signal's unit: a sine of amplitude A at a bin
frequency reads A (Hann window, corrected by its coherent gain).
"""
from __future__ import annotations

import numpy as np
import scipy.fft as sfft
from scipy.signal import get_window

LOG_FLOOR_M_S2 = 1e-6  # floor of log amplitudes: three decades below the quietest sensor noise drawn
CEPSTRUM_FLOOR = 1e-6  # log|X| is floored at this share of the largest |X| (and 1e-30 absolute)


def log_rms(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """log10 of the RMS about the mean (m/s^2), floored at LOG_FLOOR_M_S2: the signal level that
    training records as the ``log_rms`` feature and the training domain checks."""
    x = np.asarray(x, dtype=np.float64)
    rms = np.sqrt(np.mean(np.square(x - x.mean(axis=axis, keepdims=True)), axis=axis))
    return np.log10(np.maximum(rms, LOG_FLOOR_M_S2))


def hann_spectrum(x_fft: np.ndarray, n: int, n_bins: int | None = None) -> np.ndarray:
    """Single-sided peak amplitude spectrum of the Hann-windowed signal from its plain rfft
    (rows along the last axis), for the first ``n_bins`` bins (default all); the window is applied
    in the frequency domain (X_k/2 - (X_{k-1} + X_{k+1})/4). Bin 0 and the last bin are left at 0."""
    n_bins = x_fft.shape[1] if n_bins is None else min(n_bins, x_fft.shape[1])
    xh = np.zeros((x_fft.shape[0], n_bins), dtype=x_fft.dtype)
    stop = min(n_bins, x_fft.shape[1] - 1)
    xh[:, 1:stop] = 0.5 * x_fft[:, 1:stop] - 0.25 * (x_fft[:, : stop - 1] + x_fft[:, 2: stop + 1])
    out = np.abs(xh)
    out *= 2.0 / (0.5 * n)  # 2 / sum(window); the periodic Hann window sums to n / 2
    return out


def cepstrum_from_rfft(x_fft: np.ndarray, n: int, workers: int | None = None) -> np.ndarray:
    """Real cepstrum irfft(log|X|) (rows along the last axis) from the rfft ``x_fft`` of ``n``
    samples; log|X| floored at CEPSTRUM_FLOOR of each row's largest |X| (Randall, Vibration-based
    Condition Monitoring, 2011, Sec. 3.7). The one cepstrum of rubdx: features, speed, report."""
    mag = np.abs(x_fft)
    log_mag = np.log(mag + (CEPSTRUM_FLOOR * mag.max(axis=-1, keepdims=True) + 1e-30))
    return sfft.irfft(log_mag, n=n, axis=-1, workers=workers)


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
    x = np.moveaxis(np.asarray(x, dtype=np.float64), axis, -1)
    n = x.shape[-1]
    X = sfft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1)
    return np.arange(n) / fs, np.moveaxis(cepstrum_from_rfft(X, n), -1, axis)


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
