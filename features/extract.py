"""Hand-crafted features of casing acceleration, vectorised over a batch of records.

One real FFT per record feeds everything: the Hann-windowed spectrum (by the exact 3-tap
convolution X_hann[k] = X[k]/2 - (X[k-1] + X[k+1])/4 of the periodic Hann window), the real
cepstrum (inverse FFT of log|X|), the envelope (the analytic signal of a band, demodulated
from the same bins) and the time-synchronous average of that band (features/synchronous.py).
Records of a batch share length and sampling rate; shaft speed and blade count are per record.

Amplitude features are log10 of m/s^2 (levels separate normal from unbalance); ratios, counts and
shape factors are dimensionless. The last feature, ``log_speed_hz``, is the record's own shaft speed
(log10 Hz): the 1X level that parts G2.5 from G6.3 depends on it (ISO 1940 grades e*Omega, and the
rotor's 1X response to e rises as Omega^2 below its critical speed and levels off above it), so the
level features are read against it. With it the protocol's hgb reads 9 of 500 held-out
normal/unbalance records wrong instead of 12 (benchmarks/results/speed_feature.md). Definitions: Randall, Vibration-based Condition Monitoring (2011)
for cepstrum and envelope; Lei et al., MSSP 2008 for the time-domain factors.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numba as nb
import numpy as np
import scipy.fft as sfft

from rubdx.features.spectral import LOG_FLOOR_M_S2, cepstrum_from_rfft, hann_spectrum
from rubdx.features.synchronous import NAMES as SYNC_NAMES
from rubdx.features.synchronous import synchronous_features



@dataclass(frozen=True)
class FeatureSettings:
    """What ``casing_features`` computes; stored with every trained model."""

    orders: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 3.0)  # shaft orders read (paper: 1X, 2X, 3X, fractional)
    order_tolerance: float = 0.02  # peak search half-band, fraction of the line frequency
    bpf_harmonics: int = 3  # BPF, 2 BPF, 3 BPF (paper: "impact frequency and its multiples")
    n_sidebands: int = 3  # BPF +- k f_r, k = 1..n (paper Figs. 14-15)
    floor_snr: float = 3.0  # a sideband "stands above the floor" beyond this ratio to the local median
    rahmonics: int = 3  # cepstral peaks at k / f_r (paper Fig. 16)
    envelope_band_hz: tuple[float, float] = (1000.0, 8000.0)  # casing modes (kHz): enveloped, and averaged (TSA)
    band_edges_hz: tuple[float, ...] = (0.0, 200.0, 1000.0, 10240.0)  # orders | blade pass | casing modes
    workers: int = 2  # scipy.fft threads
    speed: bool = True  # log10 of the shaft speed (Hz) as the last feature (module docstring)

    def __post_init__(self) -> None:
        if not self.orders or min(self.orders) <= 0:
            raise ValueError("orders must be positive")
        if not 0 < self.order_tolerance < 0.25:
            raise ValueError("order_tolerance must be in (0, 0.25)")
        if self.bpf_harmonics < 1 or self.n_sidebands < 1 or self.rahmonics < 1:
            raise ValueError("bpf_harmonics, n_sidebands and rahmonics must be >= 1")
        lo, hi = self.envelope_band_hz
        if not 0 <= lo < hi:
            raise ValueError("envelope_band_hz must be (low, high) with low < high")
        if list(self.band_edges_hz) != sorted(self.band_edges_hz) or len(self.band_edges_hz) < 2:
            raise ValueError("band_edges_hz must be increasing")

    def names(self) -> list[str]:
        n = ["log_rms", "log_peak", "crest_factor", "kurtosis", "skewness", "impulse_factor",
             "shape_factor", "clearance_factor"]
        n += [f"log_amp_{_order_tag(o)}x" for o in self.orders]
        n += [f"log_amp_bpf{h}" for h in range(1, self.bpf_harmonics + 1)]
        n += [f"log_amp_bpf{h}_rel_1x" for h in range(1, self.bpf_harmonics + 1)]
        n += ["sideband_energy_ratio", "sideband_count", "sideband_asymmetry", "log_bpf_to_floor"]
        n += [f"ceps_shaft_r{k}" for k in range(1, self.rahmonics + 1)]
        n += ["ceps_bpf"]
        n += ["env_shaft", "env_bpf", "env_shaft_2x"]
        n += list(SYNC_NAMES)
        edges = self.band_edges_hz
        n += [f"band_{int(edges[i])}_{int(edges[i + 1])}_hz" for i in range(len(edges) - 1)]
        return n + ["log_speed_hz"] if self.speed else n


def _order_tag(order: float) -> str:
    return f"{order:g}".replace(".", "p")


@nb.njit(cache=True, parallel=True)
def _time_stats(x):
    """Per row: rms, peak, crest, kurtosis, skewness, impulse, shape, clearance (mean removed)."""
    n_rec, n = x.shape
    out = np.empty((n_rec, 8))
    for r in nb.prange(n_rec):
        mean = 0.0
        for i in range(n):
            mean += x[r, i]
        mean /= n
        s2 = 0.0
        s3 = 0.0
        s4 = 0.0
        sa = 0.0
        ss = 0.0
        pk = 0.0
        for i in range(n):
            v = x[r, i] - mean
            v2 = v * v
            s2 += v2
            s3 += v2 * v
            s4 += v2 * v2
            a = abs(v)
            sa += a
            ss += math.sqrt(a)
            if a > pk:
                pk = a
        rms = math.sqrt(s2 / n)
        std = max(rms, 1e-300)
        mean_abs = max(sa / n, 1e-300)
        sq = max((ss / n) ** 2, 1e-300)
        out[r, 0] = rms
        out[r, 1] = pk
        out[r, 2] = pk / std
        out[r, 3] = (s4 / n) / std**4
        out[r, 4] = (s3 / n) / std**3
        out[r, 5] = pk / mean_abs
        out[r, 6] = rms / mean_abs
        out[r, 7] = pk / sq
    return out


def line_amplitude(spec: np.ndarray, df: float, freq_hz: np.ndarray, tol_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude and frequency of the largest line within ``freq_hz +- tol_hz`` (per row).

    The peak bin's amplitude is corrected for the Hann window's scalloping with the two-bin ratio
    estimate of the offset (Grandke, IEEE Trans. Instrum. Meas. 1983): alpha = X[k+1]/X[k],
    delta = (2 alpha - 1)/(alpha + 1), A = X[k] (1 - delta^2) / sinc(delta). Exact for a lone tone.
    """
    n_rec, n_bins = spec.shape
    tol_bins = np.maximum(np.ceil(tol_hz / df), 2).astype(int)
    width = int(tol_bins.max()) * 2 + 1
    centre = np.rint(freq_hz / df).astype(int)
    idx = centre[:, None] + np.arange(width)[None, :] - tol_bins.max()
    valid = (np.abs(idx - centre[:, None]) <= tol_bins[:, None]) & (idx >= 1) & (idx < n_bins - 1)
    idx_c = np.clip(idx, 1, n_bins - 2)
    rows = np.arange(n_rec)[:, None]
    vals = np.where(valid, spec[rows, idx_c], -np.inf)
    k = idx_c[np.arange(n_rec), np.argmax(vals, axis=1)]
    r = np.arange(n_rec)
    xk, xl, xr = spec[r, k], spec[r, k - 1], spec[r, k + 1]
    side = np.where(xr >= xl, 1, -1)
    alpha = np.where(side > 0, xr, xl) / np.maximum(xk, np.finfo(float).tiny)
    delta = np.clip((2 * alpha - 1) / (alpha + 1), 0.0, 0.5)
    amp = xk * (1 - delta**2) / np.sinc(delta)
    ok = np.isfinite(freq_hz) & (centre >= 1) & (centre < n_bins - 1)
    return np.where(ok, amp, np.nan), np.where(ok, (k + side * delta) * df, np.nan)


def _cepstral_peak(ceps: np.ndarray, fs: float, quefrency_s: np.ndarray, floor: np.ndarray,
                   scale: np.ndarray, tol: float = 0.02) -> np.ndarray:
    """(max of the cepstrum within quefrency +- tol*quefrency - floor) / scale, per row."""
    n_rec, n = ceps.shape
    q = quefrency_s * fs
    half = np.maximum(np.ceil(q * tol), 2).astype(int)
    width = int(half.max()) * 2 + 1
    idx = np.rint(q).astype(int)[:, None] + np.arange(width)[None, :] - half.max()
    valid = (np.abs(idx - np.rint(q)[:, None]) <= half[:, None]) & (idx >= 1) & (idx < n // 2)
    vals = np.where(valid, ceps[np.arange(n_rec)[:, None], np.clip(idx, 1, n // 2 - 1)], -np.inf)
    peak = vals.max(axis=1)
    # a rahmonic beyond half the record cannot be read: no evidence either way (0)
    return np.where(np.isfinite(peak), (peak - floor) / scale, 0.0)


def casing_features(signals: np.ndarray, fs_hz: float, speed_hz: np.ndarray, n_blades: np.ndarray,
                    settings: FeatureSettings = FeatureSettings()) -> np.ndarray:
    """Feature matrix (n_records, n_features) in the order of ``settings.names()``.

    signals: (n_records, n_samples) casing acceleration in m/s^2 at ``fs_hz``.
    speed_hz, n_blades: per record shaft frequency (Hz) and blade count.
    """
    x = np.ascontiguousarray(signals, dtype=np.float32)
    if x.ndim != 2 or x.shape[1] < 256:
        raise ValueError(f"signals must be (n_records, n_samples >= 256), got {x.shape}")
    n_rec, n = x.shape
    speed = np.broadcast_to(np.asarray(speed_hz, dtype=np.float64), (n_rec,))
    blades = np.broadcast_to(np.asarray(n_blades, dtype=np.float64), (n_rec,))
    if not (np.all(speed > 0) and np.all(blades >= 1)):
        raise ValueError("speed_hz must be > 0 and n_blades >= 1 for every record")
    s = settings
    feats: list[np.ndarray] = []
    tiny = np.finfo(float).tiny
    # --- time domain ---------------------------------------------------------------------------
    stats = _time_stats(x)
    feats += [np.log10(np.maximum(stats[:, 0], LOG_FLOOR_M_S2)), np.log10(np.maximum(stats[:, 1], LOG_FLOOR_M_S2))]
    feats += [stats[:, i] for i in range(2, 8)]
    # --- spectrum: orders, BPF, sidebands ------------------------------------------------------
    X = sfft.rfft(x, axis=1, workers=s.workers)
    X[:, 0] = 0.0  # the mean
    df = fs_hz / n
    bpf = blades * speed
    # lines are read up to the last BPF harmonic's upper sidebands and floor band
    f_top = float(np.max((s.bpf_harmonics * bpf + (s.n_sidebands + 2) * speed) * (1 + s.order_tolerance)))
    spec = hann_spectrum(X, n, int(f_top / df) + 4)

    def amp(freq: np.ndarray) -> np.ndarray:
        return line_amplitude(spec, df, freq, np.maximum(freq * s.order_tolerance, 1.5 * df))[0]

    def log_amp(a: np.ndarray) -> np.ndarray:
        return np.log10(np.maximum(np.nan_to_num(a, nan=0.0), LOG_FLOOR_M_S2))

    one_x = amp(speed)
    feats += [log_amp(amp(o * speed)) if o != 1.0 else log_amp(one_x) for o in s.orders]
    bpf_amps = [amp(h * bpf) for h in range(1, s.bpf_harmonics + 1)]
    feats += [log_amp(a) for a in bpf_amps]
    feats += [log_amp(a) - log_amp(one_x) for a in bpf_amps]
    lower = np.stack([amp(bpf - k * speed) for k in range(1, s.n_sidebands + 1)], axis=1)
    upper = np.stack([amp(bpf + k * speed) for k in range(1, s.n_sidebands + 1)], axis=1)
    lower, upper = np.nan_to_num(lower), np.nan_to_num(upper)
    floor = _local_median(spec, df, bpf - (s.n_sidebands + 1) * speed, bpf + (s.n_sidebands + 1) * speed)
    b1 = np.maximum(np.nan_to_num(bpf_amps[0]), tiny)
    feats += [(lower.sum(axis=1) + upper.sum(axis=1)) / b1,
              ((lower > s.floor_snr * floor[:, None]).sum(axis=1)
               + (upper > s.floor_snr * floor[:, None]).sum(axis=1)).astype(float),
              (upper.sum(axis=1) - lower.sum(axis=1)) / np.maximum(upper.sum(axis=1) + lower.sum(axis=1), tiny),
              np.log10(b1 / np.maximum(floor, tiny))]
    # --- real cepstrum -------------------------------------------------------------------------
    mag = np.abs(X)
    ceps = cepstrum_from_rfft(X, n, workers=s.workers)
    # cepstral floor: mean and std over 2 ms .. T/2, above the region of the impulse shape
    region = ceps[:, int(0.002 * fs_hz): n // 2]
    c_mean = region.mean(axis=1)
    c_std = np.maximum(region.std(axis=1), tiny)
    feats += [_cepstral_peak(ceps, fs_hz, k / speed, c_mean, c_std) for k in range(1, s.rahmonics + 1)]
    feats += [_cepstral_peak(ceps, fs_hz, 1 / bpf, c_mean, c_std)]
    # --- envelope spectrum of the casing-mode band ---------------------------------------------
    feats += list(_envelope_features(X, fs_hz, n, speed, bpf, s))
    # --- time-synchronous average of the same band -------------------------------------------
    feats += list(synchronous_features(X, n, fs_hz, speed, blades, s.envelope_band_hz, s.workers).T)
    # --- band energies relative to the total ---------------------------------------------------
    power = np.cumsum(np.square(mag, dtype=np.float64), axis=1)
    total = np.maximum(power[:, -1], tiny)
    edges = np.clip(np.floor(np.asarray(s.band_edges_hz) / df).astype(int), 0, power.shape[1] - 1)
    for i in range(len(edges) - 1):
        feats.append((power[:, edges[i + 1]] - power[:, edges[i]]) / total)
    if s.speed:
        feats.append(np.log10(speed))
    return np.column_stack(feats)


def _local_median(spec: np.ndarray, df: float, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Median of each row of ``spec`` between its own ``low`` and ``high`` (Hz)."""
    lo = np.clip(np.floor(low / df).astype(int), 1, spec.shape[1] - 1)
    hi = np.clip(np.ceil(high / df).astype(int), 2, spec.shape[1])
    width = int((hi - lo).max())
    idx = lo[:, None] + np.arange(width)[None, :]
    vals = np.where(idx < hi[:, None], spec[np.arange(spec.shape[0])[:, None], np.clip(idx, 0, spec.shape[1] - 1)], np.nan)
    return np.nanmedian(vals, axis=1)


def _envelope_features(X: np.ndarray, fs: float, n: int, speed: np.ndarray, bpf: np.ndarray,
                       s: FeatureSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Envelope-spectrum lines at f_r, BPF and 2 f_r relative to the mean envelope.

    The band's bins of X are moved to base band and inverse transformed at a reduced length: the
    magnitude of that complex signal is the envelope of the band (Randall 2011, Sec. 5.5)."""
    df = fs / n
    lo = max(1, int(np.ceil(s.envelope_band_hz[0] / df)))
    hi = min(X.shape[1] - 1, int(np.floor(s.envelope_band_hz[1] / df)))
    m = sfft.next_fast_len(max(2 * (hi - lo), 256))
    z = np.zeros((X.shape[0], m), dtype=X.dtype)
    z[:, : hi - lo] = X[:, lo:hi]
    env = np.abs(sfft.ifft(z, axis=1, workers=s.workers))
    env_fft = sfft.rfft(env - env.mean(axis=1, keepdims=True), axis=1, workers=s.workers)
    f_top = float(np.max(np.maximum(bpf, 2 * speed))) * (1 + 2 * s.order_tolerance)
    env_spec = hann_spectrum(env_fft, m, int(f_top / df) + 4)
    env_df = df  # the envelope spans the same duration, so the same resolution
    mean_env = np.maximum(env.mean(axis=1), np.finfo(float).tiny)
    env_rate = m * df

    def line(freq: np.ndarray) -> np.ndarray:
        ok = freq < env_rate / 2 - 2 * env_df
        a = line_amplitude(env_spec, env_df, np.where(ok, freq, env_df * 4),
                           np.maximum(freq * s.order_tolerance, 1.5 * env_df))[0]
        return np.where(ok, np.nan_to_num(a), 0.0) / mean_env

    return line(speed), line(bpf), line(2 * speed)
