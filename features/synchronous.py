"""Time-synchronous average (TSA) of the casing-mode band and what it says about the blades.

A rub is locked to the shaft: the blades that touch, touch at the same angle every revolution,
while sensor and process noise are not. Resampling the band-passed signal onto a grid of shaft
angle and averaging over the revolutions of a record keeps the impacts and divides the noise
power by the number of revolutions (Randall, Vibration-based Condition Monitoring, 2011, Sec. 3.6;
McFadden, MSSP 1987). With the 34 whole revolutions of a 1 s record at 35 Hz that is 15 dB: an
impact pattern buried 5 dB under white noise stands 10 dB above it in the TSA. (The last
revolution is dropped when speed x duration is a whole number: the interpolation stops one
sample short of the record's end.)

Per record, from the TSA of the band (``band_hz``, the casing modes the impacts ring):
- ``tsa_crest_factor``, ``tsa_kurtosis``: impulsiveness of the averaged revolution (a few touching
  blades give sharp, sparse bursts; most blades touching give a denser, less kurtic pattern);
- ``tsa_sync_fraction``: share of the band's power that repeats every revolution, the noise left
  in the average removed (residual power / (revolutions - 1)); 0 with fewer than 2 revolutions;
- ``tsa_blade_participation``: the revolution cut into one slot per blade, the slot energies
  above the quietest slot, e_k; (sum e)^2 / (N sum e^2), from 1/N (one blade rings) to at most
  (N-1)/N (the quietest slot is 0 by construction): the participation ratio (Bell & Dean,
  Discuss. Faraday Soc. 1970). When every blade rings alike the excesses are only the noise's,
  so a full ring reads like noise here; the other features tell it apart;
- ``tsa_blades_above_half``, ``tsa_blades_above_tenth``: the share of slots with e_k above 1/2 and
  1/10 of the largest. A revolution with no contrast at all (all slots equal, e.g. a silent
  record) gives 1 for all three.

Fewer than two whole revolutions: sync fraction 0 (nothing can be shown to repeat); below one,
the average holds the record's last sample to fill the revolution. Both stay finite.

The slots start at the offset (a quarter slot at a time) that gives the slot energies their
largest spread, since the blades' phase to the sampling is unknown.

Since the drive's speed wander (0.05-0.3 %, docs/contract.md) shifts a revolution by up to
~1 ms, a casing mode of a few kHz loses its phase over a 1 s record and most light rubs repeat
weakly in this average (median synchronous share 4 % on the paper rig). Which blade slots ring is
therefore read off the envelope, not this average (``features.ring_slots.ringing_onsets``,
since session 20: on seed 9 the band's average rang 2.5 of a severe rub's 9.7 blades on average, and
none in 41 % of them). The classifier's ``tsa_blades_above_*`` shares are features, not that rule,
and stay as they were trained.

The envelope, which that wander does not dephase, is read per slot and per blade pass by
``features.envelope_slots`` with this module's kernels (``revolution_average``, ``revolution_matrix``).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np
import scipy.fft as sfft

NAMES = ("tsa_crest_factor", "tsa_kurtosis", "tsa_sync_fraction", "tsa_blade_participation",
         "tsa_blades_above_half", "tsa_blades_above_tenth")
UPSAMPLE = 2  # the band is interpolated at 2 fs: linear interpolation of an 8 kHz line sampled at
#               40.96 kHz keeps 90 % of its amplitude (sinc^2(f / 2fs)); at fs it would keep 60 %
SLOT_OFFSETS = 4  # slot start offsets tried per slot


def synchronous_features(x_fft: np.ndarray, n: int, fs_hz: float, speed_hz: np.ndarray,
                         n_blades: np.ndarray, band_hz: tuple[float, float], workers: int = 1) -> np.ndarray:
    """(n_records, 6) TSA features in the order of ``NAMES``.

    x_fft: the rfft of records of ``n`` samples at ``fs_hz`` (m/s^2); speed_hz: shaft frequency
    (Hz) per record, which must be exact to a small fraction of a blade pass over the record;
    n_blades per record; band_hz: (low, high) band of the casing modes (Hz).
    """
    xb = _band(x_fft, n, fs_hz, band_hz, workers)  # scale is irrelevant: ratios only
    return _tsa_kernel(np.ascontiguousarray(xb), UPSAMPLE * fs_hz,
                       np.asarray(speed_hz, dtype=np.float64), np.asarray(n_blades, dtype=np.int64))


@nb.njit(cache=True, nogil=True)  # per-record calls run in threads (severity._per_row)
def revolution_average(x, fs2, speed, nb_):
    """The band ``x`` (at ``fs2`` Hz) averaged over its whole revolutions at ``speed`` Hz: (the
    averaged revolution, nb_ * per_blade angle samples; the sum of squares of every resampled
    value; the whole revolutions n_rev (0 when fewer than one); per_blade, angle samples per slot)."""
    n2 = x.size
    per_blade = int(math.ceil(fs2 / speed / nb_))
    m = nb_ * per_blade  # angle samples per revolution: at least the time resolution
    n_rev = int(math.floor(speed * (n2 - 1) / fs2))
    n_avg = max(n_rev, 1)
    acc = np.zeros(m)
    sumsq = 0.0
    for j in range(n_avg):
        for k in range(m):
            v = _at_angle(x, fs2, speed, j, k, m)
            acc[k] += v
            sumsq += v * v
    return acc / n_avg, sumsq, n_rev, per_blade


@nb.njit(cache=True, inline="always")
def _at_angle(x, fs2, speed, j, k, m):
    """The band ``x`` (at ``fs2`` Hz) linearly interpolated at angle sample ``k`` of ``m`` in
    revolution ``j`` (shaft at ``speed`` Hz from the first sample)."""
    p = (j + k / m) / speed * fs2
    i = min(int(p), x.size - 2)
    w = min(p - i, 1.0)
    return x[i] * (1.0 - w) + x[i + 1] * w


@nb.njit(cache=True, nogil=True)  # per-record calls run in threads (severity._per_row)
def revolution_matrix(x, fs2, speed, n_avg, m):
    """(n_avg, m): every averaged revolution of ``x`` on the angle grid of ``revolution_average``."""
    out = np.empty((n_avg, m))
    for j in range(n_avg):
        for k in range(m):
            out[j, k] = _at_angle(x, fs2, speed, j, k, m)
    return out


@nb.njit(cache=True, nogil=True)  # per-record calls run in threads (severity._per_row)
def _slot_energies(tsa, mean, nb_, per_blade):
    """Energy of ``tsa - mean`` in each of ``nb_`` slots of ``per_blade`` samples, at the start
    offset (SLOT_OFFSETS tried per slot) that spreads them most: (energies, offset in samples)."""
    m = nb_ * per_blade
    step = max(per_blade // SLOT_OFFSETS, 1)
    best = np.zeros(nb_)
    best_off = 0
    best_var = -1.0
    slot = np.empty(nb_)
    for off in range(0, per_blade, step):
        for b in range(nb_):
            e = 0.0
            for k in range(per_blade):
                v = tsa[(off + b * per_blade + k) % m] - mean
                e += v * v
            slot[b] = e
        var = slot.var()
        if var > best_var:
            best_var = var
            best[:] = slot
            best_off = off
    return best, best_off


@nb.njit(cache=True, nogil=True)  # per-record calls run in threads (severity._per_row)
def _sync_share(p_sync, p_tot, n_rev):
    """Share of the band's power that repeats every revolution, the noise left in the average
    removed; 0 with fewer than 2 revolutions."""
    if n_rev >= 2 and p_tot > 0:
        # E[p_sync] = signal + residual / n_rev, and the residual (p_tot - p_sync) estimates
        # noise * (n_rev - 1) / n_rev: subtract residual / (n_rev - 1)
        resid = max(p_tot - p_sync, 0.0)
        return min(max((p_sync - resid / (n_rev - 1)) / p_tot, 0.0), 1.0)
    return 0.0


@nb.njit(cache=True, parallel=True)
def _tsa_kernel(xb, fs2, speed, blades):
    n_rec, n2 = xb.shape
    out = np.empty((n_rec, 6))
    for r in nb.prange(n_rec):
        nb_ = blades[r]
        tsa, sumsq, n_rev, per_blade = revolution_average(xb[r], fs2, speed[r], nb_)
        m = nb_ * per_blade
        n_avg = max(n_rev, 1)
        p_tot = sumsq / (n_avg * m)
        p_sync = 0.0
        s4 = 0.0
        pk = 0.0
        mean = tsa.mean()
        for k in range(m):
            v = tsa[k] - mean
            v2 = v * v
            p_sync += v2
            s4 += v2 * v2
            if abs(v) > pk:
                pk = abs(v)
        p_sync /= m
        s4 /= m
        std = math.sqrt(max(p_sync, 1e-300))
        out[r, 0] = pk / std
        out[r, 1] = s4 / max(p_sync * p_sync, 1e-300)
        out[r, 2] = _sync_share(p_sync, p_tot, n_rev)
        # slot energies per blade, at the offset that spreads them most
        best = _slot_energies(tsa, mean, nb_, per_blade)[0]
        excess = best - best.min()
        top = excess.max()
        if top <= 0.0:
            out[r, 3] = 1.0
            out[r, 4] = 1.0
            out[r, 5] = 1.0
        else:
            out[r, 3] = excess.sum() ** 2 / (nb_ * (excess * excess).sum())
            out[r, 4] = (excess > 0.5 * top).sum() / nb_
            out[r, 5] = (excess > 0.1 * top).sum() / nb_
    return out


def band_bins(n: int, fs_hz: float, band_hz: tuple[float, float], n_bins: int) -> tuple[int, int]:
    """First and last rfft bin (of ``n_bins``) of ``band_hz`` (Hz) for records of ``n`` samples at ``fs_hz``."""
    df = fs_hz / n
    return max(1, int(math.ceil(band_hz[0] / df))), min(n_bins - 1, int(math.floor(band_hz[1] / df)))


def _band(x_fft: np.ndarray, n: int, fs_hz: float, band_hz: tuple[float, float], workers: int) -> np.ndarray:
    """The band ``band_hz`` (Hz) of rfft rows ``x_fft`` (records of ``n`` samples at ``fs_hz``) back in
    time at UPSAMPLE x fs_hz, at 1 / UPSAMPLE of the signal's amplitude (irfft's 1 / (UPSAMPLE n))."""
    lo, hi = band_bins(n, fs_hz, band_hz, x_fft.shape[1])
    band = np.zeros((x_fft.shape[0], UPSAMPLE * n // 2 + 1), dtype=x_fft.dtype)
    band[:, lo: hi + 1] = x_fft[:, lo: hi + 1]
    return sfft.irfft(band, n=UPSAMPLE * n, axis=1, workers=workers)
