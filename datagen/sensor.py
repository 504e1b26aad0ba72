"""The accelerometer and data-acquisition chain of docs/contract.md, and the casing's background.

Anti-alias filter: the casing x-acceleration computed at the integration rate is low-pass filtered
and decimated to ``fs_hz`` by a linear-phase FIR (Kaiser window, ``scipy.signal.resample_poly``)
designed as a delta-sigma DAQ's digital filter is specified: flat (ripple < 0.001 dB) to
``AA_PASSBAND`` = 0.45 fs, stop band from ``AA_STOPBAND`` = 0.55 fs at ``AA_ATTENUATION_DB`` = 90 dB,
-6 dB at fs/2; so 0-0.45 fs is alias-free (e.g. NI PXIe-4497 / TI ADS127L01 data sheets: alias-free
bandwidth 0.45 fs, 0.55 fs stop band, ~100 dB).

Background (what a real casing signal carries besides the rig's deterministic response):
- broadband structural response: white random forcing (flow, turbulence, the drive) filtered by
  two structural resonances ``background_mode_a_hz``, ``background_mode_b_hz`` of damping ratio
  ``background_damping_ratio`` (velocity-shaped band-pass, falling as 1/f either side), RMS
  ``background_rms_m_s2`` (Randall, Vibration-based Condition Monitoring, Wiley 2011, Sec. 2.2-2.3:
  random excitation of structural resonances is the casing signal's background); or, for a machine
  ``rubdx adapt`` has measured, the amplitude spectrum of its healthy recordings' floor as a table
  (``background_shape_hz``, ``background_shape_log10``) in place of the two modes;
- electrical lines: the mains frequency ``mains_hz`` (50 or 60 Hz, grid deviation +-0.2 %) and
  harmonics 2-5 of random amplitude (odd ones stronger, as non-linear loads and drives make them)
  picked up by ground loops in the sensor cable (Bruel & Kjaer, Piezoelectric Accelerometers and
  Vibration Preamplifiers, 1987, Ch. 8 "ground loops"); the fundamental's amplitude is
  ``mains_line_m_s2``. It enters after the sensor gain (it is electrical, not mechanical);
- white sensor noise ``sensor_noise_rms_m_s2`` (RMS over 0..fs/2).
- the aerodynamic blade-passing tone ``aero_bpf_m_s2``: a healthy fan or compressor stage rings
  its casing at N x the shaft speed from the blades' pressure field (rotor-stator interaction:
  Tyler & Sofrin, SAE Trans. 70, 1962; Randall 2011 Sec. 2.2 lists blade-pass lines among a healthy
  machine's signature), so a BPF line alone is no rub. Locked to the blades: amplitude x
  cos(N (theta_0 + theta(t))), following the speed's wander, no random draw (a record without the
  tone keeps its bytes). Output-referred, as the mains lines: the level a recording shows.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import numba as nb

AA_PASSBAND = 0.45  # of the output rate fs: flat below
AA_STOPBAND = 0.55  # of fs: attenuated by AA_ATTENUATION_DB above
AA_ATTENUATION_DB = 90.0
MAINS_HARMONICS = 5  # lines at k * mains_hz, k = 1..5
# amplitude of harmonic k relative to the fundamental: uniform in [low, high] per record
MAINS_HARMONIC_RANGES = ((1.0, 1.0), (0.0, 0.3), (0.1, 0.6), (0.0, 0.2), (0.05, 0.4))


@lru_cache(maxsize=8)
def antialias_taps(factor: int) -> np.ndarray:
    """FIR taps (at the input rate, DC gain 1) of the anti-alias filter for decimation by ``factor``."""
    from scipy.signal import firwin, kaiserord  # here: scipy.signal is 0.5 s of `rubdx generate`'s start

    if factor < 2:
        return np.ones(1)
    width = (AA_STOPBAND - AA_PASSBAND) * 2.0 / factor  # transition width / input Nyquist
    numtaps, beta = kaiserord(AA_ATTENUATION_DB, width)
    numtaps += 1 - numtaps % 2  # odd: a whole-sample delay
    return firwin(numtaps, 1.0 / factor, window=("kaiser", beta))


def antialias_response(factor: int, freqs_hz: np.ndarray, fs_out_hz: float) -> np.ndarray:
    """|H(f)| of the anti-alias filter at output frequencies ``freqs_hz``."""
    from scipy.signal import freqz

    if factor < 2:
        return np.ones_like(freqs_hz, dtype=np.float64)
    _, h = freqz(antialias_taps(factor), worN=np.asarray(freqs_hz, dtype=np.float64), fs=fs_out_hz * factor)
    return np.abs(h)


def decimate(signal: np.ndarray, factor: int, axis: int = -1) -> np.ndarray:
    """Anti-alias filter and keep every ``factor``-th sample along ``axis``: the output of
    ``scipy.signal.resample_poly(signal, 1, factor, window=antialias_taps(factor))`` (same length,
    same alignment, zero outside the signal), computed by a compiled polyphase FIR (to rounding:
    each output sums the taps in order)."""
    if factor < 1:
        raise ValueError(f"decimation factor must be >= 1, got {factor}")
    x = np.asarray(signal, dtype=np.float64)
    if factor == 1:
        return x
    x = np.moveaxis(x, axis, -1)
    shape = x.shape
    flat = np.ascontiguousarray(x.reshape(-1, shape[-1]))
    h = antialias_taps(factor)
    half_len = (h.size - 1) // 2
    n_pre_pad = factor - half_len % factor
    n_pre_remove = (half_len + n_pre_pad) // factor
    n_in = shape[-1]
    n_out = n_in // factor + bool(n_in % factor)
    out = _polyphase_decimate(flat, h, factor, n_pre_remove * factor - n_pre_pad, n_out)
    return np.moveaxis(out.reshape(*shape[:-1], n_out), -1, axis)


@nb.njit(cache=True, error_model="numpy", boundscheck=False)
def _polyphase_decimate(x, h, factor, off, n_out):
    """out[r, k] = sum_i h[i] x[r, k factor + off - i] (x zero outside), the taps in order."""
    n_rec, n_in = x.shape
    n_taps = h.shape[0]
    pad = n_taps // factor + 2
    n_ph = n_in // factor + 1 + 2 * pad
    out = np.zeros((n_rec, n_out))
    phase = np.zeros((factor, n_ph))  # phase[p, m + pad] = x[m factor + p]
    tile = 512  # outputs accumulated at once (kept in L1 over the taps)
    acc = np.zeros(tile)
    for r in range(n_rec):
        phase[:] = 0.0
        for p in range(factor):
            for m in range((n_in - p + factor - 1) // factor):
                phase[p, m + pad] = x[r, m * factor + p]
        for k0 in range(0, n_out, tile):
            nk = min(tile, n_out - k0)
            acc[:] = 0.0
            for i in range(n_taps):
                d = off - i  # k factor + d = (k + q) factor + p
                q = d // factor
                p = d - q * factor
                hi = h[i]
                row = phase[p, k0 + q + pad: k0 + q + pad + nk]
                for k in range(nk):
                    acc[k] += hi * row[k]
            for k in range(nk):
                out[r, k0 + k] = acc[k]
    return out


@lru_cache(maxsize=8)
def _rfft_antialias_response(factor: int, n: int, fs_hz: float) -> np.ndarray:
    """``antialias_response`` at the rfft frequencies of n samples at fs_hz (the same for every record
    of a dataset, so computed once); read-only."""
    out = antialias_response(factor, np.fft.rfftfreq(n, 1.0 / fs_hz), fs_hz)
    out.setflags(write=False)
    return out


def fir_half_length(factor: int) -> int:
    """Output samples at each edge disturbed by the zero padding of the anti-alias filter
    (half its length at the input rate, in output samples, plus one)."""
    if factor < 2:
        return 0
    return -(-(len(antialias_taps(factor)) // 2) // factor) + 1


def background_shape(f: np.ndarray, mode_a_hz: float, mode_b_hz: float, zeta: float,
                     table_hz: tuple = (), table_log10: tuple = ()) -> np.ndarray:
    """Relative amplitude spectrum of the background at frequencies ``f`` (Hz): the sum of two
    velocity-shaped resonances (module docstring), or, where a table is given, its log10 amplitudes
    interpolated linearly in log frequency (flat beyond its ends): the spectrum a machine's healthy
    recordings show (``models.machine.background_floor``)."""
    f = np.asarray(f, dtype=np.float64)
    if len(table_hz):
        logf = np.log(np.maximum(f, np.finfo(float).tiny))
        return 10.0 ** np.interp(logf, np.log(np.asarray(table_hz, dtype=np.float64)),
                                 np.asarray(table_log10, dtype=np.float64))
    shape = np.zeros_like(f)
    for fn in (mode_a_hz, mode_b_hz):
        r = f / fn
        shape += 2.0 * zeta * r / np.sqrt((1.0 - r * r) ** 2 + (2.0 * zeta * r) ** 2)
    return shape


def structural_background(n: int, fs_hz: float, rms: float, mode_a_hz: float, mode_b_hz: float,
                          zeta: float, rng: np.random.Generator, factor: int = 1,
                          table_hz: tuple = (), table_log10: tuple = ()) -> np.ndarray:
    """Random broadband response of shape ``background_shape`` (two structural resonances, or a
    measured table), RMS ``rms`` (m/s^2), through the anti-alias filter of decimation ``factor``."""
    if rms <= 0 or n < 2:
        return np.zeros(n)
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    shape = background_shape(f, mode_a_hz, mode_b_hz, zeta, table_hz, table_log10)
    shape *= _rfft_antialias_response(factor, n, fs_hz)
    spec = (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) * shape
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    sd = x.std()
    return x * (rms / sd) if sd > 0 else x


def mains_lines(n: int, fs_hz: float, mains_hz: float, fundamental_m_s2: float,
                rng: np.random.Generator) -> np.ndarray:
    """Mains pick-up: the line frequency (with a grid deviation) and harmonics 2..5."""
    if fundamental_m_s2 <= 0 or n < 1:
        return np.zeros(n)
    t = np.arange(n) / fs_hz
    f0 = mains_hz * (1.0 + rng.uniform(-0.002, 0.002))
    out = np.zeros(n)
    for k, (lo, hi) in enumerate(MAINS_HARMONIC_RANGES[:MAINS_HARMONICS], start=1):
        if k * f0 >= 0.45 * fs_hz:
            break
        amp = fundamental_m_s2 * rng.uniform(lo, hi)
        out += amp * np.cos(2.0 * np.pi * k * f0 * t + rng.uniform(0.0, 2.0 * np.pi))
    return out


def add_sensor(signal: np.ndarray, gain: float, noise_rms: float, rng: np.random.Generator) -> np.ndarray:
    """Sensitivity ratio times the true acceleration plus white noise of RMS ``noise_rms``."""
    return gain * signal + noise_rms * rng.standard_normal(signal.shape)


def sensor_chain(true_acc: np.ndarray, p, fs_hz: float, rng: np.random.Generator, factor: int = 1) -> np.ndarray:
    """What the DAQ records for rig parameters ``p`` (``RigParams``): gain x (true + structural
    background) + mains lines + white noise, in m/s^2."""
    n = true_acc.shape[-1]
    noise = p.sensor_noise_rms_m_s2 * rng.standard_normal(n)
    bg = structural_background(n, fs_hz, p.background_rms_m_s2, p.background_mode_a_hz,
                               p.background_mode_b_hz, p.background_damping_ratio, rng, factor,
                               p.background_shape_hz, p.background_shape_log10)
    lines = mains_lines(n, fs_hz, p.mains_hz, p.mains_line_m_s2, rng)
    return p.sensor_gain * (true_acc + bg) + lines + noise


def blade_pass_tone(theta: np.ndarray, n_blades: int, blade_phase_rad: float, amplitude_m_s2: float) -> np.ndarray:
    """The aerodynamic blade-passing tone (m/s^2) at shaft angles ``theta`` (rad): amplitude x
    cos(N (theta_0 + theta)), peaking as a blade crosses the block beside the sensor."""
    return amplitude_m_s2 * np.cos(n_blades * (blade_phase_rad + np.asarray(theta, dtype=np.float64)))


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
