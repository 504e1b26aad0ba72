"""The casing band's envelope per blade slot and per blade pass: what the severity regressors read
beside the classifier's features (issue 15; ``rubdx.models.severity``). None of it is a feature of
the classifier.

The envelope, the squared magnitude of the band's analytic signal, does not lose its phase to the
drive's speed wander the way the band itself does in the time-synchronous average
(``features.synchronous``): a touching blade puts an energy burst into its slot every revolution,
and a 0.1 ms jitter is small against a slot of 1.7-4.2 ms (12 blades, 20-50 Hz).

- ``onset_profile`` averages the envelope over the revolutions (the TSA kernels), reads each
  slot's sharpest rise (a burst rises, the ring-down spilling from the slot before only decays), in
  units of the same statistic's sd on the +- average (alternate revolutions' signs flipped: what
  repeats cancels, the noise stays; Schimmel, Science 1967), sorted.
- ``pass_profile`` reads the same rise in every blade pass (slot x revolution), in units of one
  revolution's noise sd: the contact fraction is the share of passes in contact (docs/contract.md),
  which the average over revolutions cannot tell from a weaker contact in every pass.
- ``onset_readings`` reads every blade pass at its slot's onset, where the TSA's rise is largest
  (within the wander's jitter), not at the slot's largest rise: a pass's maximum over the slot
  reads the noise's extreme in an empty slot. The rise is read over 0.5, 1 and 2 ms after the
  onset, the longer keeping more of the ring-down (tau / 2 = 1.2 ms) against the noise.
- ``severity_profile`` is what a model's regressors read: the onsets in the whole casing band, and
  both profiles again in ``mode_band``, the 2 kHz around the band's strongest mode (less where it
  meets the band's edge), which keeps the mode's ringing and, for the 1-8 kHz band, 2/7 of its white
  noise; with ``readings`` (models since session 14) the pass profile round the mode and the
  ``onset_readings`` of both bands (benchmarks/results/severity.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from rubdx.features.synchronous import SLOT_OFFSETS, UPSAMPLE, band_bins, revolution_average, revolution_matrix

ONSET_WINDOW_S = 5e-4  # the envelope's rise is read over 0.5 ms, smoothed over as long: longer than a
#                        contact (0.05-0.3 ms) plus the wander's jitter (~0.1 ms), shorter than a slot and
#                        than the ring-down's energy decay (tau / 2 = 1.2 ms); 0.2 and 0.3 ms kept less
#                        of the count under noise (benchmarks/results/severity.md)
ONSET_QUANTILES = 10  # points of the sorted profile, a fixed length for any blade count
ONSET_FLOOR = 1e-3  # a rise below a thousandth of the noise's sd is read as that (a finite log)
MODE_HALF_WIDTH_HZ = 1000.0  # mode_band: +-1 kHz round the strongest mode, an envelope resolution of
#                             1 / 2 kHz = ONSET_WINDOW_S, so the rise is read as sharply as in the whole
#                             band; far wider than the mode's own half-power band (2 zeta f_c = 130 Hz at
#                             zeta 0.02, 3.3 kHz). +-0.3, 0.5 and 1.5 kHz measured too (severity.md)
ENVELOPE_OVERSAMPLE = 8  # an envelope is read at 8x its band's width (16 kHz for 2 kHz round the mode): linear
#                          interpolation onto the angle grid keeps sinc^2(1/8) = 95 % of its fastest
#                          component (the whole 1-8 kHz band stays at UPSAMPLE x fs, 40.96 kHz)
MODE_SEARCH_HZ = 20.0  # the mode search sums the periodogram over 20 Hz blocks: 6x finer than the mode's
#                        half-power band, and ~20 bins of a 1 s record each (Daniell smoothing: 1/20 of
#                        a bin's variance)
PROFILE_SIZE = 4 * ONSET_QUANTILES  # severity_profile's length: onsets twice, the pass profile (two parts)
READ_WINDOWS_S = (5e-4, 1e-3, 2e-3)  # onset_readings: the rise over 0.5, 1 and 2 ms after the onset against
#                                      ONSET_WINDOW_S before: up to 1.7 tau of the ring-down's energy; the
#                                      three together measured best at -5 dB (severity.md, session 14)
READ_JITTER_S = 1e-4  # a pass is read within +-0.1 ms of its slot's onset: the drive's wander moves a
#                       revolution by up to ~0.1 ms (0.05-0.3 % of a 20-50 Hz period; datagen rig draw)
READ_LEVELS_SD = (1.0, 2.0, 3.0, 5.0)  # onset_readings: shares of all passes over these many noise sd
READING_SIZE = len(READ_WINDOWS_S) * (3 * ONSET_QUANTILES + len(READ_LEVELS_SD))  # onset_readings' length
READINGS_PROFILE_SIZE = 2 * ONSET_QUANTILES + 2 * READING_SIZE  # severity_profile(readings=True)'s length


def band_envelope(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float]) -> np.ndarray:
    """|z|^2, z the analytic signal of the band ``band_hz`` (Hz) of ``x`` (m/s^2 at ``fs_hz``), at
    ``envelope_rate`` rounded to whole samples over the record (``size * fs_hz / x.size`` Hz),
    (m/s^2)^2: the band's positive bins doubled (Randall 2011, Sec. 5.5); a line of amplitude A
    gives A^2 throughout."""
    x = np.asarray(x, dtype=np.float64)
    return _envelope_of(sfft.rfft(x), x.size, fs_hz, band_hz)[0]


def envelope_rate(fs_hz: float, band_hz: tuple[float, float]) -> float:
    """The rate (Hz) the envelope of ``band_hz`` is read at: ENVELOPE_OVERSAMPLE x the band's width,
    at most UPSAMPLE x fs_hz (the time-synchronous average's grid, ``features.synchronous``)."""
    return min(UPSAMPLE * fs_hz, ENVELOPE_OVERSAMPLE * (band_hz[1] - band_hz[0]))


def _envelope_of(x_fft: np.ndarray, n: int, fs_hz: float, band_hz: tuple[float, float]) -> tuple[np.ndarray, float]:
    """(``band_envelope`` from the rfft ``x_fft`` of ``n`` samples, its rate in Hz: ``envelope_rate``
    rounded to whole samples over the record). |z|^2 does not change when the band is shifted down
    to 0 Hz, so the ifft needs only as many points as that rate asks, however high the band; ifft's
    1 / L is made 1 / n by the factor L / n."""
    lo, hi = band_bins(n, fs_hz, band_hz, x_fft.size)
    width = max(hi + 1 - lo, 0)  # no bins: a band above Nyquist
    length = max(int(round(envelope_rate(fs_hz, band_hz) * n / fs_hz)), width, 1)
    spec = np.zeros(length, dtype=np.complex128)
    spec[:width] = 2.0 * x_fft[lo: lo + width]
    z = sfft.ifft(spec) * (length / n)
    return np.ascontiguousarray(z.real**2 + z.imag**2), length * fs_hz / n


def envelope_rise(v: np.ndarray, w: int, axis: int = -1) -> np.ndarray:
    """r_k = mean(v_k .. v_(k+w-1)) - mean(v_(k-w) .. v_(k-1)): the rise across sample k of ``v``
    over ``w`` samples either side along ``axis``, circular (a revolution wraps round), so a burst's
    rise sits at its onset."""
    v = np.moveaxis(np.asarray(v, dtype=np.float64), axis, -1)
    return np.moveaxis(_rise_at(_cumsum_padded(v, w), np.arange(v.shape[-1]) + w, w, w), -1, axis)


def slot_offset(r: np.ndarray, n_blades: int, per_blade: int) -> int:
    """The slot start offset (samples; SLOT_OFFSETS tried per slot, as ``synchronous._slot_energies``)
    with the least sum of the slots' largest ``r``: a rise cut by a slot boundary shows in both
    slots, so the offset that keeps every rise in one slot counts each once (a largest spread would
    favour the cut)."""
    step = max(per_blade // SLOT_OFFSETS, 1)
    offsets = np.arange(0, per_blade, step)
    rolled = r[(offsets[:, None] + np.arange(n_blades * per_blade)) % r.size]  # np.roll(r, -off) per offset
    sums = rolled.reshape(offsets.size, n_blades, per_blade).max(axis=2).sum(axis=1)
    return int(offsets[int(np.argmin(sums))])


def _slot_quantiles(v: np.ndarray, n_blades: int) -> np.ndarray:
    """``v`` (one value per slot) sorted from the largest down, read at the slot quantiles
    (i + 0.5) / ONSET_QUANTILES: a fixed length for any blade count."""
    q = (np.arange(ONSET_QUANTILES) + 0.5) / ONSET_QUANTILES * n_blades - 0.5
    return np.interp(q, np.arange(n_blades), np.sort(v)[::-1])


def _revolutions(env: np.ndarray, fs2: float, speed_hz: float, n_blades: int):
    """The envelope ``env`` (``band_envelope``, sampled at ``fs2`` Hz) on the angle grid: (every
    revolution (R, m), angle samples per slot, the rise window in samples, the rise's noise sd on
    the +- average of the revolutions, the average revolution's rise, its ``slot_offset``); None
    with fewer than 2 revolutions (no noise estimate)."""
    tsa, _, n_rev, per_blade = revolution_average(env, fs2, float(speed_hz), int(n_blades))
    if n_rev < 2:
        return None
    revs = revolution_matrix(env, fs2, float(speed_hz), n_rev, tsa.size)
    plus_minus = _plus_minus(revs)
    w = max(int(round(ONSET_WINDOW_S * fs2)), 1)
    noise_sd = max(float(np.sqrt(np.mean(envelope_rise(plus_minus, w) ** 2))), np.finfo(float).tiny)
    rise = envelope_rise(tsa, w)
    return revs, per_blade, w, noise_sd, rise, slot_offset(rise, int(n_blades), per_blade)


def _plus_minus(revs: np.ndarray) -> np.ndarray:
    """The +- average of the revolutions ``revs`` (R, m): alternate ones' signs flipped over an even
    number of them, so what repeats every revolution cancels and the noise stays (R / 2R' of it)."""
    pairs = revs.shape[0] // 2
    return (revs[0: 2 * pairs: 2] - revs[1: 2 * pairs: 2]).sum(axis=0) / (2 * pairs)


def _onsets(got, n_blades: int) -> np.ndarray:
    """``onset_profile`` from ``_revolutions``' output."""
    if got is None:
        return np.full(ONSET_QUANTILES, np.nan)
    _, per_blade, _, noise_sd, rise, off = got
    onsets = np.roll(rise, -off).reshape(n_blades, per_blade).max(axis=1) / noise_sd
    return _slot_quantiles(np.log10(np.maximum(onsets, ONSET_FLOOR)), n_blades)


def _pass_matrix(got, n_blades: int) -> np.ndarray:
    """(R, n_blades) log10 of every blade pass's largest rise in its slot over one revolution's
    noise sd, from ``_revolutions``' output (``pass_profile``)."""
    revs, per_blade, w, noise_sd, _, off = got
    one_rev_sd = noise_sd * np.sqrt(2 * (revs.shape[0] // 2))
    rises = np.roll(envelope_rise(revs, w, axis=1), -off, axis=1).reshape(revs.shape[0], n_blades, per_blade)
    return np.log10(np.maximum(rises.max(axis=2) / one_rev_sd, ONSET_FLOOR))


def _passes(got, n_blades: int, z: np.ndarray | None = None) -> np.ndarray:
    """``pass_profile`` from ``_revolutions``' output (its ``_pass_matrix`` ``z`` when at hand)."""
    if got is None:
        return np.full(2 * ONSET_QUANTILES, np.nan)
    z = _pass_matrix(got, n_blades) if z is None else z
    pooled = np.quantile(z.ravel(), 1.0 - (np.arange(ONSET_QUANTILES) + 0.5) / ONSET_QUANTILES)
    return np.concatenate([pooled, _slot_quantiles(np.median(z, axis=0), n_blades)])


def _rise_at(c: np.ndarray, k: np.ndarray, before: int, after: int) -> np.ndarray:
    """mean(v_k .. v_(k+after-1)) - mean(v_(k-before) .. v_(k-1)) from ``c``, the cumulative sum
    (with a leading 0) of ``v`` padded circularly by ``pad`` samples each side, at ``k`` given in the
    padded samples (``k = index + pad``), along the last axis."""
    return (c[..., k + after] - c[..., k]) / after - (c[..., k] - c[..., k - before]) / before


def _cumsum_padded(v: np.ndarray, pad: int) -> np.ndarray:
    """``_rise_at``'s ``c``: ``v`` wrapped round by ``pad`` samples each side along its last axis
    (more than once where ``pad`` exceeds a revolution: a fast shaft), summed cumulatively after a 0."""
    m = v.shape[-1]
    padded = (np.concatenate([v[..., -pad:], v, v[..., :pad]], axis=-1) if pad <= m
              else np.take(v, np.arange(-pad, m + pad) % m, axis=-1))
    return np.concatenate([np.zeros(v.shape[:-1] + (1,)), np.cumsum(padded, axis=-1)], axis=-1)


def _slot_readings(got, fs2: float, n_blades: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per rise window of READ_WINDOWS_S, from ``_revolutions``' output for an envelope at ``fs2``
    Hz: (each slot's TSA onset over the +- average's sd (n_blades,), every pass's rise at its slot's
    onset in one revolution's noise sd (R, n_blades)), the slots in that window's ``slot_offset``
    order (``onset_readings``)."""
    revs, per_blade, w, _, _, _ = got
    r, m = revs.shape
    one_rev = np.sqrt(2 * (r // 2))  # a revolution's noise sd over the +- average's
    afters = [max(int(round(a * fs2)), 1) for a in READ_WINDOWS_S]
    pad = max(afters + [w])
    tsa, pm = _cumsum_padded(revs.mean(axis=0), pad), _cumsum_padded(_plus_minus(revs), pad)
    c_revs = _cumsum_padded(revs, pad)
    every = np.arange(m) + pad
    j = max(int(round(READ_JITTER_S * fs2)), 1)
    out = []
    for after in afters:
        slots, noise_sd, off = _slot_rises(tsa, pm, every, w, after, n_blades, per_blade)
        within = np.clip(slots.argmax(axis=1)[:, None] + np.arange(-j, j + 1), 0, per_blade - 1)  # of each slot
        near = (off + np.arange(n_blades)[:, None] * per_blade + within) % m + pad  # (n_blades, 2j + 1)
        z = _rise_at(c_revs, near, w, after).max(axis=-1) / (noise_sd * one_rev)  # (R, n_blades)
        out.append((slots.max(axis=1) / noise_sd, z))
    return out


def _slot_rises(tsa: np.ndarray, pm: np.ndarray, every: np.ndarray, before: int, after: int, n_blades: int,
                per_blade: int) -> tuple[np.ndarray, float, int]:
    """((n_blades, per_blade) the averaged revolution's rise over ``before`` / ``after`` samples, slot
    by slot from its ``slot_offset``; the same rise's noise sd on the +- average; that offset), from
    the ``_cumsum_padded`` average ``tsa`` and +- average ``pm`` read at ``every`` (padded samples)."""
    rise = _rise_at(tsa, every, before, after)
    noise_sd = max(float(np.sqrt(np.mean(_rise_at(pm, every, before, after) ** 2))), np.finfo(float).tiny)
    off = slot_offset(rise, n_blades, per_blade)
    return np.roll(rise, -off).reshape(n_blades, per_blade), noise_sd, off


def _readings(got, fs2: float, n_blades: int, by_slot: list | None = None) -> np.ndarray:
    """``onset_readings`` from ``_revolutions``' output for an envelope at ``fs2`` Hz (its
    ``_slot_readings`` ``by_slot`` when at hand)."""
    if got is None:
        return np.full(READING_SIZE, np.nan)
    out = []
    for onsets, z in (_slot_readings(got, fs2, n_blades) if by_slot is None else by_slot):
        out += [_slot_quantiles(np.log10(np.maximum(onsets, ONSET_FLOOR)), n_blades),
                _slot_quantiles(z.mean(axis=0), n_blades), _slot_quantiles((z > 2.0).mean(axis=0), n_blades),
                [float((z > level).mean()) for level in READ_LEVELS_SD]]
    return np.concatenate(out)


def onset_readings(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                   band_hz: tuple[float, float]) -> np.ndarray:
    """(READING_SIZE,) every blade pass read at its slot's onset in the envelope of ``band_hz`` (Hz).
    Per rise window of READ_WINDOWS_S after the onset (ONSET_WINDOW_S before it): the TSA's slot
    onsets as ``onset_profile`` (log10 of the +- average's sd, sorted), then per slot over the
    revolutions the mean of the passes' rise at the onset (the largest within READ_JITTER_S, inside
    the slot) and the share of them over 2 sd, in one revolution's noise sd, sorted, then the shares
    of all passes over READ_LEVELS_SD. NaN with fewer than 2 revolutions."""
    x = np.asarray(x, dtype=np.float64)
    env, fs2 = _envelope_of(sfft.rfft(x), x.size, fs_hz, band_hz)
    return _readings(_revolutions(env, fs2, speed_hz, int(n_blades)), fs2, int(n_blades))


def onset_profile(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                  band_hz: tuple[float, float]) -> np.ndarray:
    """(ONSET_QUANTILES,) sorted slot onsets of the envelope's TSA, log10 of the noise's sd (module
    docstring): each slot's largest rise over ONSET_WINDOW_S of the averaged ``band_envelope``, over
    the rms of that rise on the +- average of the revolutions (an even number of them), from the
    largest slot down, read at the slot quantiles (i + 0.5) / ONSET_QUANTILES. NaN with fewer than
    2 revolutions (no noise estimate; the regressor's trees route missing values)."""
    x = np.asarray(x, dtype=np.float64)
    return _onsets(_revolutions(*_envelope_of(sfft.rfft(x), x.size, fs_hz, band_hz), speed_hz,
                                n_blades), int(n_blades))


def pass_profile(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                 band_hz: tuple[float, float]) -> np.ndarray:
    """(2 ONSET_QUANTILES,) the envelope's rise in every blade pass, log10 of one revolution's noise
    sd (the +- average's sd times sqrt(R'), R' the revolutions it sums), in the slots of the TSA's
    onsets: the quantiles (i + 0.5) / ONSET_QUANTILES of all the passes from the largest down, then
    each slot's median over the revolutions sorted as ``onset_profile``'s. A pattern that does not
    repeat every revolution stays partly in the +- average and raises that sd: the profile's shape,
    which the regressors read, keeps the share of passes that ring (tests/test_severity.py). NaN
    with fewer than 2 revolutions."""
    x = np.asarray(x, dtype=np.float64)
    return _passes(_revolutions(*_envelope_of(sfft.rfft(x), x.size, fs_hz, band_hz), speed_hz,
                                n_blades), int(n_blades))


def mode_band(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
              half_width_hz: float = MODE_HALF_WIDTH_HZ) -> tuple[float, float]:
    """(low, high) Hz: ``half_width_hz`` either side of the strongest MODE_SEARCH_HZ block of the
    periodogram of ``x`` (m/s^2 at ``fs_hz``) inside ``band_hz``, kept inside ``band_hz``."""
    x = np.asarray(x, dtype=np.float64)
    return _mode_band_of(sfft.rfft(x), x.size, fs_hz, band_hz, half_width_hz)


def _mode_band_of(x_fft: np.ndarray, n: int, fs_hz: float, band_hz: tuple[float, float],
                  half_width_hz: float = MODE_HALF_WIDTH_HZ) -> tuple[float, float]:
    """``mode_band`` from the rfft ``x_fft`` of ``n`` samples."""
    lo, hi = band_bins(n, fs_hz, band_hz, x_fft.size)
    df = fs_hz / n
    per = max(int(round(MODE_SEARCH_HZ / df)), 1)
    blocks = (hi + 1 - lo) // per
    if blocks < 1:
        return band_hz
    power = (np.abs(x_fft[lo: lo + blocks * per]) ** 2).reshape(blocks, per).sum(axis=1)
    fc = (lo + (int(np.argmax(power)) + 0.5) * per - 0.5) * df  # the block's centre
    return max(fc - half_width_hz, band_hz[0]), min(fc + half_width_hz, band_hz[1])


def severity_profile(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                     band_hz: tuple[float, float], readings: bool = False) -> np.ndarray:
    """The severity regressors' inputs beside the features. (PROFILE_SIZE,): ``onset_profile`` in
    ``band_hz`` (Hz), then ``onset_profile`` and ``pass_profile`` in its ``mode_band``. With
    ``readings``, (READINGS_PROFILE_SIZE,): ``pass_profile`` in the ``mode_band``, then the
    ``onset_readings`` of ``band_hz`` and of the ``mode_band`` (whose first ONSET_QUANTILES are
    the two ``onset_profile``)."""
    if readings:
        return profile_and_slots(x, fs_hz, speed_hz, n_blades, band_hz)[0]
    (wide, _), (narrow, _), _ = _bands(x, fs_hz, speed_hz, int(n_blades), band_hz)
    n = int(n_blades)
    return np.concatenate([_onsets(wide, n), _onsets(narrow, n), _passes(narrow, n)])


def _bands(x: np.ndarray, fs_hz: float, speed_hz: float, n: int, band_hz: tuple[float, float]):
    """((``_revolutions`` of the envelope of ``band_hz``, its rate), (the same round its mode),
    the mode band (Hz)) of ``x``, from one FFT."""
    x = np.asarray(x, dtype=np.float64)
    x_fft = sfft.rfft(x)
    narrow_band = _mode_band_of(x_fft, x.size, fs_hz, band_hz)
    out = []
    for band in (band_hz, narrow_band):
        env, fs2 = _envelope_of(x_fft, x.size, fs_hz, band)
        out.append((_revolutions(env, fs2, speed_hz, n), fs2))
    return out[0], out[1], narrow_band


def profile_and_slots(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                      band_hz: tuple[float, float]) -> tuple[np.ndarray, "SlotReadings | None"]:
    """(``severity_profile(..., readings=True)``, ``slot_readings``) of ``x`` in one pass: the profile
    is the slot readings sorted into slot quantiles, so each is computed once."""
    n = int(n_blades)
    (wide, wide_fs), (narrow, narrow_fs), narrow_band = _bands(x, fs_hz, speed_hz, n, band_hz)
    if wide is None or narrow is None:
        return np.concatenate([_passes(narrow, n), _readings(wide, wide_fs, n), _readings(narrow, narrow_fs, n)]), None
    by_wide, by_narrow = _slot_readings(wide, wide_fs, n), _slot_readings(narrow, narrow_fs, n)
    z = _pass_matrix(narrow, n)
    profile = np.concatenate([_passes(narrow, n, z), _readings(wide, wide_fs, n, by_wide),
                              _readings(narrow, narrow_fs, n, by_narrow)])
    ratio = tuple(float(g[3] / max(float(g[0].mean()), np.finfo(float).tiny)) for g in (wide, narrow))
    return profile, SlotReadings(by_wide, by_narrow, z, ratio, tuple(float(b) for b in narrow_band))


@dataclass(frozen=True)
class SlotReadings:
    """A record's blade passes slot by slot, unsorted (``slot_readings``): what the severity
    profile squeezes into slot quantiles. ``wide`` / ``mode``: per rise window of READ_WINDOWS_S,
    (slot onsets in the +- average's sd (n_blades,), pass readings in one revolution's noise sd
    (R, n_blades)) in the casing band and round its mode (``onset_readings`` before sorting);
    ``mode_passes``: ``pass_profile``'s matrix round the mode, log10 (R, n_blades); ``noise_ratio``:
    (wide, mode) the rise's noise sd on the +- average over the mean envelope; ``mode_band_hz``."""

    wide: list[tuple[np.ndarray, np.ndarray]]
    mode: list[tuple[np.ndarray, np.ndarray]]
    mode_passes: np.ndarray
    noise_ratio: tuple[float, float]
    mode_band_hz: tuple[float, float]


def slot_readings(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                  band_hz: tuple[float, float]) -> SlotReadings | None:
    """``SlotReadings`` of ``x`` (m/s^2 at ``fs_hz``) in ``band_hz`` (Hz) and its ``mode_band``; None
    with fewer than 2 revolutions (``profile_and_slots``). Each slotting keeps its own
    ``slot_offset``: slot k of one and of another may be a slot apart."""
    return profile_and_slots(x, fs_hz, speed_hz, n_blades, band_hz)[1]
