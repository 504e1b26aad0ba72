"""A machine profile from a few of its healthy recordings, and the rig that mimics it.

``rubdx adapt`` measures what healthy recordings can tell about a machine (sampling rate, record
length, blade count, speeds, the healthy 1X level against speed, the broadband background and the
resonances it excites), and randomises widely what they cannot tell (casing mode, critical speed,
contact stiffness). Every value of the profile carries where it came from.

The healthy 1X of each recording is measured here; the curve of healthy 1X against speed comes
from fitting the rig model to those lines (``models.matched_rig.fit_transfer``), because near a
critical speed it is no power law.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft
from scipy.ndimage import median_filter

from rubdx.features.extract import line_amplitude
from rubdx.features.spectral import hann_spectrum, log_rms
from rubdx.models.signatures import BPF_OVER_FLOOR

SPEED_MARGIN = 0.15  # the matched dataset covers the speeds seen widened by 15 % each way
IMPULSIVE_EXCESS_KURTOSIS = 3.0  # a healthy casing signal is near-Gaussian (issue 13: normal records < 3)
LINE_TOLERANCE = 0.02  # 1X is read within +-2 % of the given speed (features.extract's order tolerance)
RESONANCE_MIN_HZ = 300.0  # resonances of the background are searched above the shaft orders...
RESONANCE_TOP_SHARE = 0.45  # ... up to 0.45 fs (the anti-alias filter's flat band)
RESONANCE_PROMINENCE = 3.0  # a resonance stands 3x above the smoothed background around it
TONE_PROMINENCE = BPF_OVER_FLOOR  # a blade-passing tone in a healthy recording stands as high over the median
TONE_BAND = 0.1  # of its +-10 % as the evidence's 'BPF line over the floor' of a rub (models.signatures)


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


def background_resonances(recs: list[HealthyRecording], count: int = 2) -> list[float]:
    """The ``count`` most prominent peaks (Hz) of the recordings' mean amplitude spectrum between
    RESONANCE_MIN_HZ and 0.45 fs: structural resonances the background excites."""
    n = min(r.samples.size for r in recs)
    fs = recs[0].fs_hz
    spec = np.mean([hann_spectrum(sfft.rfft(np.asarray(r.samples[:n], float) - np.mean(r.samples[:n]))[None, :], n)[0]
                    for r in recs], axis=0)
    df = fs / n
    width = max(5, int(round(50.0 / df)))  # ~50 Hz smoothing: lines drop out, resonance humps stay
    smooth = median_filter(spec, size=width, mode="nearest")
    wide = median_filter(smooth, size=max(15, int(round(1500.0 / df))), mode="nearest")
    lo, hi = int(RESONANCE_MIN_HZ / df), int(RESONANCE_TOP_SHARE * fs / df)
    ratio = smooth[lo:hi] / np.maximum(wide[lo:hi], np.finfo(float).tiny)
    peaks = []
    order = np.argsort(ratio)[::-1]
    for i in order:
        if ratio[i] < RESONANCE_PROMINENCE or len(peaks) == count:
            break
        f = (lo + i) * df
        if all(abs(f - p) > 0.2 * p for p in peaks):
            peaks.append(float(f))
    return sorted(peaks)


@dataclass
class MachineProfile:
    """The machine as its healthy recordings show it; ``sources`` says where each value came from."""

    fs_hz: float
    duration_s: float
    n_blades: int
    speeds_seen_hz: tuple[float, float]
    speed_range_hz: tuple[float, float]
    level_log_rms: tuple[float, float]
    background_rms_m_s2: float
    resonances_hz: list[float]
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
            "background_rms_m_s2": entry("background_rms_m_s2", self.background_rms_m_s2),
            "resonances_hz": entry("resonances_hz", list(self.resonances_hz)),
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
    res = background_resonances(recs)
    given = sum(r.speed_source == "given" for r in recs)
    sources = {
        "fs_hz": "the recordings (file header or metadata CSV)",
        "duration_s": f"median length of the {len(recs)} healthy recordings",
        "n_blades": "the metadata CSV (or n_blades=)",
        "speeds_seen_hz": f"{given} given, {len(recs) - given} estimated from the signal",
        "speed_range_hz": f"speeds seen widened by {SPEED_MARGIN:.0%} each way",
        "healthy_1x": "the rig model fitted to the 1X line of each healthy recording (matched_dataset says how well)",
        "level_log_rms": "log10 RMS of the healthy recordings, min and max",
        "background_rms_m_s2": "median RMS of the healthy recordings (their 1X is a small share of it)",
        "resonances_hz": (f"peaks of the healthy recordings' mean spectrum {RESONANCE_MIN_HZ:g} Hz-0.45 fs standing "
                          f"{RESONANCE_PROMINENCE:g}x above the smoothed background"),
        "aero_bpf_m_s2": (f"the line at n_blades x speed of the healthy recordings that show one ({TONE_PROMINENCE:g}x "
                          f"over its +-{TONE_BAND:.0%}): the blades' aerodynamic tone, min and max"),
    }
    tones = np.array([m.amp_bpf_m_s2 for m in meas if m.amp_bpf_m_s2 > 0])
    return MachineProfile(
        fs_hz=float(recs[0].fs_hz), duration_s=float(np.median(durations)), n_blades=int(recs[0].n_blades),
        speeds_seen_hz=(lo, hi), speed_range_hz=(lo * (1 - SPEED_MARGIN), hi * (1 + SPEED_MARGIN)),
        level_log_rms=(float(levels.min()), float(levels.max())),
        background_rms_m_s2=float(np.median(10.0 ** levels)), resonances_hz=res, recordings=meas,
        aero_bpf_m_s2=(float(tones.min()), float(tones.max())) if tones.size else (0.0, 0.0), sources=sources)
