"""A per-slot model's inputs: every blade slot's pass readings, unsorted, with the record's own
statistics beside them (issue 15; benchmarks/per_slot_severity.py, benchmarks/results/severity.md).

The severity regressors read each band's slot statistics sorted into ONSET_QUANTILES slot quantiles
(``features.envelope_slots``), a fixed length for any blade count. A model that reads every slot with
one shared function and pools over the slots (Zaheer et al. 2017, "Deep Sets") needs no such
squeeze: it reads ``slot_inputs``, one row per slot. The six slottings (two bands, three read
windows), each with its own ``slot_offset``, are rotated onto one reference so that a row is one
slot in all of them.
"""
from __future__ import annotations

import numpy as np

from rubdx.features.envelope_slots import (ONSET_FLOOR, ONSET_QUANTILES, READ_LEVELS_SD, READ_WINDOWS_S, SlotReadings,
                                          slot_readings)

REFERENCE_WINDOW = 1  # the slotting every other is rotated onto: the casing band at READ_WINDOWS_S[1] (1 ms)
PASS_QUANTILE = 0.9  # each slot's upper pass reading besides its mean and median
SLOT_SIZE = 2 * len(READ_WINDOWS_S) * (6 + len(READ_LEVELS_SD)) + 3  # columns of a slot row
RECORD_SIZE = 1 + 2 * len(READ_WINDOWS_S) * len(READ_LEVELS_SD) + 2 * ONSET_QUANTILES + 3  # a record's own inputs
MODE_WIDTH_HZ = 2000.0  # the mode band's full width (envelope_slots.MODE_HALF_WIDTH_HZ x 2): its width over this


def _shift_onto(ref: np.ndarray, v: np.ndarray) -> int:
    """The circular shift s for which np.roll(v, s) best matches ``ref`` (centred dot product)."""
    a, b = ref - ref.mean(), v - v.mean()
    return int(np.argmax([np.dot(a, np.roll(b, s)) for s in range(v.size)]))


def slot_inputs(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                band_hz: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """((n_blades, SLOT_SIZE), (RECORD_SIZE,)) of ``x`` (m/s^2 at ``fs_hz``) from its
    ``slot_readings`` in ``band_hz`` (Hz) and round its mode. Per slot, for each band and read
    window: log10 of its TSA onset (in the +- average's sd), asinh of the mean, median and
    PASS_QUANTILE quantile of its pass readings (one revolution's noise sd), the shares of its
    passes over READ_LEVELS_SD, its log onset and asinh mean less the record's largest; then its
    median pass rise round the mode (log10) and, per band, its rank by mean reading over N (1 ms
    window). Per record: log10 of the revolutions; the shares of all passes over READ_LEVELS_SD per
    band and window; ONSET_QUANTILES quantiles of the pooled asinh readings per band (1 ms); log10
    of the two bands' noise ratios; the mode band's width over MODE_WIDTH_HZ. NaN with fewer than 2
    revolutions."""
    return slot_inputs_of(slot_readings(x, fs_hz, speed_hz, n_blades, band_hz), n_blades)


def slot_inputs_of(sr: SlotReadings | None, n_blades: int) -> tuple[np.ndarray, np.ndarray]:
    """``slot_inputs`` from a record's ``SlotReadings`` (None: fewer than 2 revolutions, NaN)."""
    n = int(n_blades)
    if sr is None:
        return np.full((n, SLOT_SIZE), np.nan), np.full(RECORD_SIZE, np.nan)
    ref = np.log10(np.maximum(sr.wide[REFERENCE_WINDOW][0], ONSET_FLOOR))
    cols, shares, ranks, pooled = [], [], [], []
    for windows in (sr.wide, sr.mode):
        for w, (onsets, z) in enumerate(windows):
            lo = np.log10(np.maximum(onsets, ONSET_FLOOR))
            s = _shift_onto(ref, lo)
            lo, z = np.roll(lo, s), np.roll(z, s, axis=1)
            mean = np.arcsinh(z.mean(axis=0))
            cols += [lo, mean, np.arcsinh(np.median(z, axis=0)), np.arcsinh(np.quantile(z, PASS_QUANTILE, axis=0))]
            cols += [(z > level).mean(axis=0) for level in READ_LEVELS_SD]
            cols += [lo - lo.max(), mean - mean.max()]
            shares += [float((z > level).mean()) for level in READ_LEVELS_SD]
            if w == REFERENCE_WINDOW:
                ranks.append(np.argsort(np.argsort(-mean)) / n)
                q = 1.0 - (np.arange(ONSET_QUANTILES) + 0.5) / ONSET_QUANTILES
                pooled.append(np.quantile(np.arcsinh(z), q))
    med = np.median(sr.mode_passes, axis=0)
    cols += [np.roll(med, _shift_onto(ref, med))] + ranks
    record = [np.log10(sr.wide[0][1].shape[0]), *shares, *np.concatenate(pooled), *np.log10(sr.noise_ratio),
              (sr.mode_band_hz[1] - sr.mode_band_hz[0]) / MODE_WIDTH_HZ]
    return np.column_stack(cols), np.asarray(record, float)
