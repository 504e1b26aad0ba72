"""Which blade slots ring (issue 15): the one rule behind the ``evidence`` column's count and the
report's blade-slot figure (``rubdx.report.blades``).

Every touching blade puts an energy burst into its slot every revolution. The casing band's
envelope averaged over the revolutions (``features.envelope_slots``) keeps each burst in its slot
where the drive's speed wander (up to ~1 ms a revolution) dephases the band's own average
(``features.synchronous``). A slot rings when its sharpest rise stands over RING_ONSET_SD sd of the
same rise on the +- average (alternate revolutions' signs flipped: what repeats cancels, the noise
stays): the onset the severity inputs read (``slot_readings``, READ_WINDOWS_S[RING_WINDOW]). A rise
is a burst's onset, so the ring-down spilling into the next slot does not ring it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from rubdx.features.envelope_slots import (READ_WINDOWS_S, SlotReadings, _cumsum_padded, _envelope_of, _plus_minus,
                                          _revolutions, _slot_rises)

RING_WINDOW = 1  # the ring rule reads the rise over READ_WINDOWS_S[1] = 1 ms after the onset: the 0.5-ms read has a
#                  heavier noise tail (the largest slot onset of healthy paper-rig records: 99th percentile 7.4 sd
#                  at 0.5 ms, 4.4 sd at 1 ms); the 2-ms one rings more slots than light rubs touch (seed 9: 3.2 for
#                  2.5 blades; benchmarks/ring_slots.py)
RING_ONSET_SD = 4.5  # a slot rings when its onset stands this many +- average sd up: the 99th percentile (4.41 sd)
#                      of the largest slot onset of the 1000 healthy records of the paper rig's seed 0 (rubdx
#                      generate dataset=paper_rig seed=0), rounded up: a false alarm in 1 % of healthy recordings
#                      (0-1.8 % on five sets it was not read from; benchmarks/ring_slots.py, README "Classifying
#                      recordings")


@dataclass(frozen=True)
class EnvelopeSlots:
    """A recording's casing-band envelope averaged over its revolutions, slot by slot
    (``envelope_slots``). Angles are shaft angles (deg) from the recording's first sample, in the
    direction of rotation: without a once-per-revolution mark they place the slots relative to each
    other, not to a numbered blade."""

    envelope_tsa: np.ndarray  # (m,) the averaged revolution's envelope, (m/s^2)^2, angle i * 360 / m deg
    onset_sd: np.ndarray  # (n_blades,) each slot's sharpest rise, in sd of the same rise on the +- average
    slot_start_deg: np.ndarray  # (n_blades,) where each slot starts, deg
    n_revolutions: int

    @property
    def n_blades(self) -> int:
        return self.onset_sd.size

    @property
    def slot_pitch_deg(self) -> float:
        return 360.0 / self.onset_sd.size

    @property
    def slot_centre_deg(self) -> np.ndarray:
        return (self.slot_start_deg + 0.5 * self.slot_pitch_deg) % 360.0


def envelope_slots(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                   band_hz: tuple[float, float]) -> EnvelopeSlots | None:
    """The ``EnvelopeSlots`` of ``x`` (m/s^2 at ``fs_hz``, shaft ``speed_hz`` Hz) in ``band_hz`` (Hz):
    the onsets as ``onset_readings`` reads them (ONSET_WINDOW_S before, READ_WINDOWS_S[RING_WINDOW]
    after); None with fewer than 2 revolutions (no +- average to measure the noise on)."""
    x = np.asarray(x, dtype=np.float64)
    n = int(n_blades)
    env, fs2 = _envelope_of(sfft.rfft(x), x.size, fs_hz, band_hz)
    got = _revolutions(env, fs2, speed_hz, n)
    if got is None:
        return None
    revs, per_blade, w, _, _, _ = got
    after = max(int(round(READ_WINDOWS_S[RING_WINDOW] * fs2)), 1)
    pad = max(after, w)
    tsa = revs.mean(axis=0)
    slots, noise_sd, off = _slot_rises(_cumsum_padded(tsa, pad), _cumsum_padded(_plus_minus(revs), pad),
                                       np.arange(tsa.size) + pad, w, after, n, per_blade)
    starts = (off + per_blade * np.arange(n)) * 360.0 / tsa.size
    return EnvelopeSlots(tsa, slots.max(axis=1) / noise_sd, starts % 360.0, int(revs.shape[0]))


def ringing_onsets(s: EnvelopeSlots, threshold_sd: float = RING_ONSET_SD) -> np.ndarray:
    """Indices of the blade slots that ring (the one rule of issue 15: the ``evidence`` column's count
    and the report's blade-slot figure): a slot rings when its envelope onset stands over
    ``threshold_sd`` sd of the noise's (RING_ONSET_SD). The envelope keeps a burst in its slot where
    the drive's speed wander dephases the band's own average (``features.synchronous``), and a rise
    is a burst's onset, not the ring-down spilling from the slot before."""
    return _ringing(s.onset_sd, threshold_sd)


def _ringing(onset_sd: np.ndarray, threshold_sd: float) -> np.ndarray:
    return np.flatnonzero(onset_sd > threshold_sd)


def ringing_share(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                  band_hz: tuple[float, float]) -> float:
    """Share of the ``n_blades`` slots that ring (``ringing_onsets``) in the envelope of ``x`` (m/s^2
    at ``fs_hz``, shaft ``speed_hz`` Hz) in ``band_hz`` (Hz): the ``tsa_slots_ringing`` value; 0
    with fewer than 2 revolutions."""
    s = envelope_slots(x, fs_hz, speed_hz, n_blades, band_hz)
    return 0.0 if s is None else ringing_onsets(s).size / int(n_blades)


def readings_ringing_share(sr: SlotReadings | None, n_blades: int) -> float:
    """``ringing_share`` from a record's ``SlotReadings`` in the same band, which hold the same onsets
    (``wide[RING_WINDOW]``, to float rounding): the severity inputs' pass gives the count without a
    second envelope (the model's read 1.10-1.15x faster; benchmarks/ring_share_reuse.py). 0 with fewer than 2 revolutions
    (``sr`` None)."""
    return 0.0 if sr is None else _ringing(sr.wide[RING_WINDOW][0], RING_ONSET_SD).size / int(n_blades)
