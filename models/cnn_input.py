"""The CNN's signal preparation, the same in training and inference: record -> the sequence its
windows are cut from (``Preprocessing``), and where the windows start (``window_offsets``).

- ``order_tracking.enabled``: each record is resampled to ``samples_per_rev`` samples per shaft
  revolution with its speed (the known ``speed_hz``, or, where it is missing or when ``speed:
  estimated``, the one rule for a missing speed, ``rubdx.features.speed.estimate_record_speed``,
  searched in the training domain's ``speed_search_hz``, stored in the model spec), so a window
  holds the same orders at any speed. Resampling is band-limited (Fourier) on the whole record,
  which is first extended by its tapered point reflections (``fft_resample``).
- otherwise a record at another rate than the training data is resampled to the training rate.
- windows of ``window`` samples every ``eval_hop`` samples (the last one aligned to the end of the
  record; a record shorter than a window is zero-padded at the end).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.fft as sfft

RESAMPLE_PAD = 1024  # samples of tapered mirror image added at each end before an FFT resample
SPEED_MODES = ("known", "estimated")  # known: speed_hz, estimated where missing | estimated: always


@lru_cache(maxsize=4)
def _prime_factor_table(size: int) -> np.ndarray:
    """Largest prime factor of 0..size-1 (a sieve; read-only).

    Cached because a sieve of the ~1e5 entries a record needs costs ~40 ms in Python while the
    resample it serves costs ~1 ms, and every record of a dataset asks for nearly the same size;
    ``_largest_prime_factor`` rounds the size up to a power of two so a few tables serve them all."""
    lpf = np.ones(size, dtype=np.int32)
    for p in range(2, size):
        if lpf[p] == 1:  # p is prime: it is the largest so far of all its multiples
            lpf[p::p] = p
    lpf.setflags(write=False)
    return lpf


def _largest_prime_factor(upto: int) -> np.ndarray:
    """A table of the largest prime factor of at least 0..upto."""
    return _prime_factor_table(1 << max(int(upto), 1).bit_length())


def _fft_lengths(n_min: int, ratio: float) -> tuple[int, int]:
    """FFT lengths (N >= n_min, M = round(N ratio)) that are both quick (no prime factor above 47:
    pocketfft's radix passes, no Bluestein) with N ratio as close to an integer as found in
    [n_min, 2 n_min] (measured: within 0.02 for 20-50k samples)."""
    hi = 2 * n_min + 64
    lpf = _largest_prime_factor(int(hi * max(ratio, 1.0)) + 2)
    N = np.arange(n_min, hi)
    N = N[lpf[N] <= 47]
    M = np.rint(N * ratio).astype(np.int64)
    ok = (lpf[M] <= 47) & (M >= 1)
    if not ok.any():
        N0 = sfft.next_fast_len(n_min, real=True)
        return N0, max(int(round(N0 * ratio)), 1)
    frac = np.where(ok, np.abs(N * ratio - M), np.inf)
    i = int(np.argmin(frac))
    return int(N[i]), int(M[i])


def fft_resample(x: np.ndarray, ratio: float, pad: int = RESAMPLE_PAD) -> np.ndarray:
    """``x`` (1-D, rate r) resampled to rate ``ratio * r``: ``round(len(x) * ratio)`` samples, the
    first at the time of ``x[0]``.

    Band-limited (Fourier) interpolation; when ``ratio < 1`` the spectrum above the new Nyquist
    frequency is dropped (an ideal anti-alias low-pass). Before the FFT the record is extended at
    each end by ``pad`` samples of its point reflection about the end sample (value and slope
    continue) faded to zero with a half cosine, so the FFT's periodic wrap-around does not ring
    into the record. The FFT length N (zero padded beyond that) is picked so that N and
    M = round(N ratio) are quick FFT lengths and N ratio is near an integer (``_fft_lengths``):
    the output rate M / N * r is ``ratio * r`` to ~1e-6 relative (a drift of a few hundredths of
    a sample over a record); the sub-sample offset of the first output sample is applied as a
    phase ramp, so output sample k is at the time of input sample k / ratio."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    n_out = int(round(n * ratio))
    if not ratio > 0:
        raise ValueError(f"resample ratio must be > 0, got {ratio}")
    if n < 2 or n_out < 1:
        return np.full(max(n_out, 0), x.mean() if n else 0.0, dtype=np.float32)
    mean = x.mean()
    xc = x - mean
    p = min(int(pad), n - 1)
    fade = 0.5 - 0.5 * np.cos(np.pi * (np.arange(p) + 0.5) / p) if p else np.zeros(0)
    # point reflections about the end samples (value and slope continue), faded to zero outwards
    left = (2 * xc[0] - xc[1:p + 1][::-1]) * fade
    right = (2 * xc[-1] - xc[n - 1 - p:n - 1][::-1]) * fade[::-1]
    y = np.concatenate([left, xc, right])
    N, M = _fft_lengths(len(y), ratio)
    Y = sfft.rfft(y, n=N)
    # output sample m sits at input position m N / M; shift by s so that p falls on sample m0
    m0 = int(np.floor(p * M / N))
    s = p - m0 * N / M
    if s:
        Y = Y * np.exp(2j * np.pi * np.arange(len(Y)) * s / N)
    z = sfft.irfft(Y, n=M) * (M / N)
    out = z[m0:m0 + n_out]
    if len(out) < n_out:  # only for extreme ratios on tiny records
        out = np.pad(out, (0, n_out - len(out)))
    return (out + mean).astype(np.float32)


def order_length(n: int, fs_hz: float, speed_hz: float, samples_per_rev: float) -> int:
    """Length of an ``n``-sample record after order tracking."""
    return int(round(n * samples_per_rev * speed_hz / fs_hz))


def order_track(x: np.ndarray, fs_hz: float, speed_hz: float, samples_per_rev: float) -> np.ndarray:
    """``x`` (m/s^2 at ``fs_hz``) resampled to ``samples_per_rev`` samples per revolution."""
    if not (math.isfinite(speed_hz) and speed_hz > 0):
        raise ValueError(f"order tracking needs a positive speed, got {speed_hz}")
    return fft_resample(x, samples_per_rev * speed_hz / fs_hz)


def window_offsets(length: int, window: int, hop: int) -> np.ndarray:
    """Start of every window of a ``length``-sample record: every ``hop`` samples, the last one
    aligned to the record's end; [0] for a record no longer than a window (zero-padded)."""
    if length <= window:
        return np.zeros(1, dtype=np.int64)
    offs = np.arange(0, length - window + 1, int(hop), dtype=np.int64)
    if offs[-1] != length - window:
        offs = np.append(offs, length - window)
    return offs


@dataclass(frozen=True)
class OrderTracking:
    """``model.order_tracking``: resample to ``samples_per_rev`` per revolution when ``enabled``,
    with the ``known`` speed (estimated where missing) or an ``estimated`` one."""

    enabled: bool = False
    samples_per_rev: float = 512.0
    speed: str = "known"

    def __post_init__(self) -> None:
        if self.speed not in SPEED_MODES:
            raise ValueError(f"order_tracking.speed: known or estimated, got {self.speed!r}")
        if not self.samples_per_rev > 0:
            raise ValueError(f"order_tracking.samples_per_rev must be > 0, got {self.samples_per_rev}")


@dataclass(frozen=True)
class Preprocessing:
    """Signal of one record (m/s^2 at fs_hz) -> the 1-D sequence windows are cut from."""

    fs_hz: float  # training rate: raw-mode records at another rate are resampled to it
    order_tracking: bool = False
    samples_per_rev: float = 512.0
    speed: str = "known"  # known: speed_hz, estimated where missing | estimated: always estimate
    speed_search_hz: tuple[float, float] | None = None  # where a speed is estimated (training domain)

    @classmethod
    def from_spec(cls, spec: dict) -> "Preprocessing":
        ot = spec["order_tracking"]
        if ot["speed"] not in SPEED_MODES:
            raise ValueError(f"order_tracking.speed: known or estimated, got {ot['speed']!r}")
        search = ot.get("speed_search_hz")  # absent in a spec written before rubdx-cnn1d/2
        return cls(float(spec["fs_hz"]), bool(ot["enabled"]), float(ot["samples_per_rev"]), str(ot["speed"]),
                   None if search is None else (float(search[0]), float(search[1])))

    def key(self) -> dict:
        """JSON form (a stored order-tracked copy is reused only when it matches)."""
        return {"fs_hz": self.fs_hz, "order_tracking": self.order_tracking, "samples_per_rev": self.samples_per_rev,
                "speed": self.speed, "speed_search_hz": None if self.speed_search_hz is None
                else list(self.speed_search_hz)}

    def speeds(self, signals: list[np.ndarray], fs_hz: np.ndarray, speed_hz: np.ndarray) -> np.ndarray:
        """The speed used for each record: given, or estimated from the signal by the one rule
        (``estimate_record_speed``, the record as one window, in ``speed_search_hz``)."""
        speed = np.asarray(speed_hz, dtype=float).copy()
        need = ~np.isfinite(speed) | (speed <= 0) if self.speed == "known" else np.ones(len(speed), bool)
        if self.order_tracking and need.any():
            from rubdx.features.speed import estimate_record_speed

            if self.speed_search_hz is None:
                raise ValueError("this model's spec has no speed_search_hz (written before rubdx-cnn1d/2): "
                                 "give every record's speed_hz, or retrain the model")
            for i in np.flatnonzero(need):
                est = estimate_record_speed(np.asarray(signals[i], np.float32)[None], float(fs_hz[i]),
                                            self.speed_search_hz)
                if est is None:
                    lo, hi = self.speed_search_hz
                    raise ValueError(f"record {i}: no shaft speed could be estimated in {lo:.3g}-{hi:.3g} Hz; "
                                     "give its speed_hz")
                speed[i] = est
        return speed

    def _same_rate(self, fs_hz: float) -> bool:
        return abs(fs_hz / self.fs_hz - 1) <= 1e-9

    def length(self, n: int, fs_hz: float, speed_hz: float) -> int:
        if self.order_tracking:
            return order_length(n, fs_hz, speed_hz, self.samples_per_rev)
        return n if self._same_rate(fs_hz) else int(round(n * self.fs_hz / fs_hz))

    def apply(self, x: np.ndarray, fs_hz: float, speed_hz: float) -> np.ndarray:
        if self.order_tracking:
            return order_track(x, fs_hz, speed_hz, self.samples_per_rev)
        if not self._same_rate(fs_hz):
            return fft_resample(x, self.fs_hz / fs_hz)
        return np.asarray(x, dtype=np.float32)
