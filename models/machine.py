"""A machine profile from a few of its healthy recordings, and the rig that mimics it.

``rubdx adapt`` measures what healthy recordings can tell about a machine (sampling rate, record
length, blade count, speeds, the healthy 1X level against speed, the broadband background's level
and spectrum), and randomises widely what they cannot tell (casing mode, critical speed,
contact stiffness). Every value of the profile carries where it came from.

The healthy 1X of each recording is measured here; the curve of healthy 1X against speed comes
from fitting the rig model to those lines (``models.matched_rig.fit_transfer``), because near a
critical speed it is no power law.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft
from scipy.signal.windows import blackmanharris

from rubdx.datagen.sensor import AA_PASSBAND
from rubdx.features.extract import line_amplitude
from rubdx.features.spectral import hann_spectrum, log_rms
from rubdx.models.signatures import BPF_OVER_FLOOR

SPEED_MARGIN = 0.15  # the matched dataset covers the speeds seen widened by 15 % each way
IMPULSIVE_EXCESS_KURTOSIS = 3.0  # a healthy casing signal is near-Gaussian (issue 13: normal records < 3)
LINE_TOLERANCE = 0.02  # 1X is read within +-2 % of the given speed (features.extract's order tolerance)
TONE_PROMINENCE = BPF_OVER_FLOOR  # a blade-passing tone in a healthy recording stands as high over the median
TONE_BAND = 0.1  # of its +-10 % as the evidence's 'BPF line over the floor' of a rub (models.signatures)
FLOOR_KNOTS_PER_DECADE = 24  # the background's spectrum is tabulated at 24 log-spaced frequencies a decade (10 % apart)...
FLOOR_LOW_ORDER = 0.25  # ... from a quarter of the lowest speed seen (or 14 bins, on short records) to 0.45 fs
FLOOR_HALF_WIDTH = 0.05  # a knot's level: the median of the amplitude spectrum over +-5 % of its frequency...
FLOOR_MIN_BINS = 12  # ... and at least +-12 bins, three times a line's (the Blackman-Harris main lobe, +-4 bins)
LINE_ORDERS = 10  # the shaft's orders 1X-10X, the blade-passing frequency x1-3 and the mains' harmonics 1-5 of 50 and
MAINS_HZ = (50.0, 60.0)  # 60 Hz (datagen/sensor.py) are left out of the floor: +-LINE_BINS plus the speed's wander...
LINE_BINS = 4  # ... the Blackman-Harris main lobe's half-width in bins
LINE_WANDER = 0.003  # a line's relative spread: the speed wanders 0.05-0.3 % (conf/generate.yaml), the grid 0.2 %
RAYLEIGH_MEDIAN_POWER = float(np.log(2.0))  # median^2 / mean square of a Rayleigh amplitude (|complex Gaussian|)


@dataclass(frozen=True)
class HealthyRecording:
    """One healthy recording: casing acceleration (m/s^2) at ``fs_hz``, its speed (Hz) and where it
    came from (``speed_source``: given or estimated)."""

    name: str
    samples: np.ndarray
    fs_hz: float
    speed_hz: float
    speed_source: str
    n_blades: int


@dataclass(frozen=True)
class Measured:
    """What one healthy recording shows: 1X amplitude (m/s^2), log10 RMS, excess kurtosis, and the
    aerodynamic blade-passing tone (m/s^2; 0 where no line stands at N x the speed)."""

    name: str
    speed_hz: float
    amp_1x_m_s2: float
    log_rms: float
    excess_kurtosis: float
    amp_bpf_m_s2: float = 0.0


def tone_amplitude(spec: np.ndarray, df: float, bpf_hz: float) -> float:
    """The amplitude (m/s^2) of the line at ``bpf_hz`` (+-2 %) in the amplitude spectrum ``spec`` of
    bin width ``df`` (Hz), or 0 where it does not stand TONE_PROMINENCE x over the band's median:
    in a healthy recording, the blades' aerodynamic tone (datagen/sensor.py), which no rub made."""
    amp, _ = line_amplitude(spec[None, :], df, np.array([bpf_hz]), np.array([LINE_TOLERANCE * bpf_hz]))
    lo, hi = int((1 - TONE_BAND) * bpf_hz / df), int(np.ceil((1 + TONE_BAND) * bpf_hz / df)) + 1
    floor = float(np.median(spec[lo:hi])) if hi <= spec.size else float("inf")
    return float(amp[0]) if amp[0] > TONE_PROMINENCE * floor else 0.0


def measure(rec: HealthyRecording) -> Measured:
    """The 1X line amplitude (window-corrected peak in +-2 % of the speed), level, kurtosis and
    blade-passing tone."""
    x = np.asarray(rec.samples, dtype=np.float64)
    x = x - x.mean()
    n = x.size
    spec = hann_spectrum(sfft.rfft(x)[None, :], n)
    amp, _ = line_amplitude(spec, rec.fs_hz / n, np.array([rec.speed_hz]), np.array([LINE_TOLERANCE * rec.speed_hz]))
    var = float(np.mean(x**2))
    kurt = float(np.mean(x**4) / var**2 - 3.0) if var > 0 else float("nan")
    tone = tone_amplitude(spec[0], rec.fs_hz / n, rec.n_blades * rec.speed_hz)
    return Measured(rec.name, rec.speed_hz, float(amp[0]), float(log_rms(x)), kurt, tone)


@dataclass(frozen=True)
class BackgroundFloor:
    """The broadband floor of a machine's healthy recordings, lines left out: its amplitude spectrum
    at ``knots_hz`` (log10, relative to its highest knot) and its RMS (m/s^2) up to 0.45 fs."""

    knots_hz: tuple[float, ...]
    log10_amplitude: tuple[float, ...]
    rms_m_s2: float


def _line_free(n_bins: int, df: float, speed_hz: float, n_blades: int) -> np.ndarray:
    """The bins (of width ``df``, Hz) of an amplitude spectrum that no line of a healthy recording
    covers: the shaft orders up to LINE_ORDERS, the blade-passing frequency's first three harmonics and
    the mains', each +-LINE_BINS bins plus its LINE_WANDER share."""
    lines = [k * speed_hz for k in range(1, LINE_ORDERS + 1)] + [k * n_blades * speed_hz for k in (1, 2, 3)]
    lines += [k * m for m in MAINS_HZ for k in range(1, 6)]
    keep = np.ones(n_bins, dtype=bool)
    for f in lines:
        c, half = f / df, LINE_BINS + LINE_WANDER * f / df
        keep[max(0, int(np.floor(c - half))): max(0, int(np.ceil(c + half)) + 1)] = False
    return keep


def _knot_levels(spec: np.ndarray, keep: np.ndarray, df: float, knots: np.ndarray) -> np.ndarray:
    """The median of amplitude spectrum ``spec`` (bin width ``df``, Hz) over the bins
    ``keep`` within +-FLOOR_HALF_WIDTH of each knot frequency (Hz), at least +-FLOOR_MIN_BINS bins;
    widened (x1.5 at a time, up to +-half the knot's frequency) where lines leave fewer than
    FLOOR_MIN_BINS of them."""
    out = np.empty(knots.size)
    for i, f in enumerate(knots):
        c = int(round(f / df))
        half = max(FLOOR_MIN_BINS, int(round(FLOOR_HALF_WIDTH * f / df)))
        while True:
            window = slice(max(1, c - half), min(spec.size - 1, c + half + 1))
            values = spec[window][keep[window]]
            if values.size >= FLOOR_MIN_BINS or half >= 0.5 * c:
                break
            half = int(np.ceil(1.5 * half))
        out[i] = np.median(values if values.size else spec[window])
    return out


def background_floor(recs: list[HealthyRecording]) -> BackgroundFloor:
    """The healthy recordings' broadband floor. Per recording: the Blackman-Harris amplitude spectrum
    (sidelobes 92 dB down, so a 1X line does not leak into a floor 50-80 dB below it, as a Hann
    window's would), the bins of its known lines left out (``_line_free``), the median of the rest
    about each knot (against lines no one knew of); then the median over the
    recordings, whose lines sit elsewhere. The mean square of one recording's floor is its mean
    square times the floor's share of its spectral power up to 0.45 fs (Parseval; the median of
    Rayleigh amplitudes converted to power), and the floor's RMS the median of their roots. The
    lowest knot is a quarter of the lowest speed, or FLOOR_MIN_BINS + 2 bins of the shortest
    recording where that is higher (28 Hz on a 0.5 s record): below it the table is flat."""
    fs = recs[0].fs_hz
    df_max = max(fs / r.samples.size for r in recs)
    lo = max(FLOOR_LOW_ORDER * min(r.speed_hz for r in recs), (FLOOR_MIN_BINS + 2) * df_max)
    hi = AA_PASSBAND * fs  # the anti-alias filter's flat band, where a recording's spectrum is the casing's
    count = max(2, int(np.ceil(FLOOR_KNOTS_PER_DECADE * np.log10(hi / lo))) + 1)
    knots = np.geomspace(lo, hi, count)
    tiny = np.finfo(float).tiny
    levels, rms = [], []
    for r in recs:
        x = np.asarray(r.samples, dtype=np.float64) - np.mean(r.samples)
        spec = np.abs(sfft.rfft(x * blackmanharris(x.size, sym=False)))
        df = fs / x.size
        level = _knot_levels(spec, _line_free(spec.size, df, r.speed_hz, r.n_blades), df, knots)
        levels.append(level)
        f = np.arange(spec.size) * df
        band = (f > 0) & (f <= hi)
        floor = 10.0 ** np.interp(np.log(f[band]), np.log(knots), np.log10(np.maximum(level, tiny)))
        share = np.sum(floor**2) / RAYLEIGH_MEDIAN_POWER / max(np.sum(spec**2), tiny)
        rms.append(float(np.sqrt(np.mean(x**2) * min(1.0, share))))
    med = np.log10(np.maximum(np.median(levels, axis=0), tiny))
    return BackgroundFloor(tuple(float(round(v, 3)) for v in knots), tuple(float(round(v, 4)) for v in med - med.max()),
                           float(np.median(rms)))


@dataclass
class MachineProfile:
    """The machine as its healthy recordings show it; ``sources`` says where each value came from."""

    fs_hz: float
    duration_s: float
    n_blades: int
    speeds_seen_hz: tuple[float, float]
    speed_range_hz: tuple[float, float]
    level_log_rms: tuple[float, float]
    background: BackgroundFloor
    recordings: list[Measured]
    aero_bpf_m_s2: tuple[float, float] = (0.0, 0.0)  # the blade-passing tones seen, min and max (0: none)
    sources: dict[str, str] = field(default_factory=dict)
    baseline: dict = field(default_factory=dict)  # the healthy 1X curve, set by fit_transfer's result

    def to_dict(self) -> dict:
        """The YAML form of ``machine.yaml``: each value with its source beside it."""
        def entry(key: str, value, exact: bool = False) -> dict:
            return {"value": value if exact else _round(value), "source": self.sources.get(key, "")}

        return {
            "fs_hz": entry("fs_hz", self.fs_hz),
            "duration_s": entry("duration_s", self.duration_s),
            "n_blades": entry("n_blades", self.n_blades),
            "speeds_seen_hz": entry("speeds_seen_hz", list(self.speeds_seen_hz)),
            "speed_range_hz": entry("speed_range_hz", list(self.speed_range_hz)),
            "healthy_1x": entry("healthy_1x", dict(self.baseline), exact=True),  # what the model uses
            "level_log10_rms_m_s2": entry("level_log_rms", list(self.level_log_rms)),
            "background_rms_m_s2": entry("background_rms_m_s2", self.background.rms_m_s2),
            "background_spectrum": entry("background_spectrum", {"hz": list(self.background.knots_hz),
                                                                 "log10": list(self.background.log10_amplitude)}, exact=True),
            "aero_bpf_m_s2": entry("aero_bpf_m_s2", list(self.aero_bpf_m_s2)),
            "recordings": [{"file": m.name, "speed_hz": _round(m.speed_hz), "amp_1x_m_s2": _round(m.amp_1x_m_s2),
                            "log10_rms_m_s2": _round(m.log_rms), "excess_kurtosis": _round(m.excess_kurtosis),
                            "amp_bpf_m_s2": _round(m.amp_bpf_m_s2)}
                           for m in self.recordings],
        }


def _round(value, digits: int = 5):
    """``value`` (a number, or lists and dicts of them) to ``digits`` significant digits, for reading."""
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    if isinstance(value, list):
        return [_round(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _round(v, digits) for k, v in value.items()}
    return value


def profile(recs: list[HealthyRecording]) -> MachineProfile:
    """Measure the machine of ``recs`` (one fs and blade count, checked by the caller)."""
    meas = [measure(r) for r in recs]
    speeds = np.array([m.speed_hz for m in meas])
    amps = np.array([m.amp_1x_m_s2 for m in meas])
    if not np.all(np.isfinite(amps) & (amps > 0)):
        bad = [m.name for m in meas if not (np.isfinite(m.amp_1x_m_s2) and m.amp_1x_m_s2 > 0)]
        raise ValueError(f"no 1X line could be read in {bad}")
    durations = np.array([r.samples.size / r.fs_hz for r in recs])
    levels = np.array([m.log_rms for m in meas])
    lo, hi = float(speeds.min()), float(speeds.max())
    floor = background_floor(recs)
    given = sum(r.speed_source == "given" for r in recs)
    sources = {
        "fs_hz": "the recordings (file header or metadata CSV)",
        "duration_s": f"median length of the {len(recs)} healthy recordings",
        "n_blades": "the metadata CSV (or n_blades=)",
        "speeds_seen_hz": f"{given} given, {len(recs) - given} estimated from the signal",
        "speed_range_hz": f"speeds seen widened by {SPEED_MARGIN:.0%} each way",
        "healthy_1x": "the rig model fitted to the 1X line of each healthy recording (matched_dataset says how well)",
        "level_log_rms": "log10 RMS of the healthy recordings, min and max",
        "background_rms_m_s2": ("median RMS of the healthy recordings' broadband floor up to 0.45 fs, lines "
                                "(1X, blade-passing tone, mains) left out"),
        "background_spectrum": (f"the healthy recordings' floor at {FLOOR_KNOTS_PER_DECADE} log-spaced frequencies a "
                                f"decade, {FLOOR_LOW_ORDER:g} x the lowest speed (or {FLOOR_MIN_BINS + 2} bins) to "
                                f"0.45 fs: the median of each one's spectrum over +-{FLOOR_HALF_WIDTH:.0%}, its lines "
                                "left out, then over the recordings; log10 amplitude re its highest knot"),
        "aero_bpf_m_s2": (f"the line at n_blades x speed of the healthy recordings that show one ({TONE_PROMINENCE:g}x "
                          f"over its +-{TONE_BAND:.0%}): the blades' aerodynamic tone, min and max"),
    }
    tones = np.array([m.amp_bpf_m_s2 for m in meas if m.amp_bpf_m_s2 > 0])
    return MachineProfile(
        fs_hz=float(recs[0].fs_hz), duration_s=float(np.median(durations)), n_blades=int(recs[0].n_blades),
        speeds_seen_hz=(lo, hi), speed_range_hz=(lo * (1 - SPEED_MARGIN), hi * (1 + SPEED_MARGIN)),
        level_log_rms=(float(levels.min()), float(levels.max())),
        background=floor, recordings=meas,
        aero_bpf_m_s2=(float(tones.min()), float(tones.max())) if tones.size else (0.0, 0.0), sources=sources)
