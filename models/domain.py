"""The training domain: what a model saw, written by training and read by predict and report.

A recording outside it (another sampling rate, blade count, speed or level) is still classified,
but its row is flagged ``out_of_domain`` with the reasons. The same ranges drive the one rule for
estimating a missing shaft speed (``speed_search_hz``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rubdx.features.spectral import log_rms
from rubdx.recordings import NAMED_UNITS
from rubdx.wording import plural

MIN_FEATURE_SAMPLES = 256  # features.extract.casing_features needs 256 samples at least
SPEED_SEARCH_WIDEN = (0.75, 1.25)  # a missing speed is searched from 0.75x the lowest to 1.25x the highest trained


# a level that lands in the domain once multiplied by one of these was recorded in another unit: g and
# mm/s^2 (rubdx.recordings' factors), and the volts of a 100 mV/g sensor, the common IEPE accelerometer's
# sensitivity (e.g. PCB 352C33's datasheet), 98.0665 m/s^2 per volt
SENSOR_VOLTS = "volts of a 100 mV/g sensor"
UNIT_FACTORS = (("g", NAMED_UNITS["g"]), ("mm/s^2", NAMED_UNITS["mm/s2"]), (SENSOR_VOLTS, NAMED_UNITS["g"] / 0.1))


def unit_hint(level: float, span: tuple[float, float]) -> str:
    """'' or why a level outside ``span`` (log10 m/s^2) looks like another unit, and the scale= that
    fixes it: every unit whose factor brings the level inside, from at least a quarter of the factor's
    decades outside (a signal in mm/s^2 lies 3 decades high, one in g 1 decade low: a level just
    outside the span is a louder or quieter machine, not another unit)."""
    out = max(span[0] - level, level - span[1])
    fits = [f"{unit}: scale={factor:g}" for unit, factor in UNIT_FACTORS
            if out >= 0.25 * abs(np.log10(factor)) and span[0] <= level + np.log10(factor) <= span[1]]
    if fits:  # every unit that fits is named: a level 1.4 decades low may be g or a sensor's volts
        return f" (looks like {' or '.join(fits)}: {'each' if len(fits) > 1 else 'it'} would bring it into the domain)"
    if level > span[1] + 2:
        return " (100x or more above: raw counts or volts? give the channel's scale= to m/s^2)"
    return ""


@dataclass(frozen=True)
class TrainingDomain:
    """fs_hz (Hz) and n_samples of the training records, their speed range (Hz), blade counts and
    signal level range (log10 RMS in m/s^2, 0.5 % and 99.5 % quantiles, ``features.spectral.log_rms``)."""

    fs_hz: float
    n_samples: int
    speed_hz: tuple[float, float]
    n_blades: tuple[int, ...]
    log_rms: tuple[float, float]
    min_samples: int = MIN_FEATURE_SAMPLES  # the shortest input the model takes (the CNN: one window)

    @staticmethod
    def of_records(speed_hz: np.ndarray, n_blades: np.ndarray, level: np.ndarray, fs_hz: float,
                   n_samples: int, min_samples: int = MIN_FEATURE_SAMPLES) -> "TrainingDomain":
        """The domain of training records with these speeds, blade counts and log10-RMS levels."""
        return TrainingDomain(float(fs_hz), int(n_samples), (float(np.min(speed_hz)), float(np.max(speed_hz))),
                              tuple(sorted(int(b) for b in np.unique(n_blades))),
                              (float(np.quantile(level, 0.005)), float(np.quantile(level, 0.995))),
                              int(min_samples))

    def widened(self, log_rms: tuple[float, float]) -> "TrainingDomain":
        """The same domain with its level range widened to cover ``log_rms``."""
        lo, hi = self.log_rms
        return replace(self, log_rms=(min(lo, log_rms[0]), max(hi, log_rms[1])))

    def to_dict(self) -> dict:
        """JSON form, as stored in the model's metadata (``domain``)."""
        return {"fs_hz": self.fs_hz, "n_samples": self.n_samples, "speed_hz": list(self.speed_hz),
                "n_blades": list(self.n_blades), "log_rms": list(self.log_rms), "min_samples": self.min_samples}

    @staticmethod
    def from_dict(d: dict) -> "TrainingDomain":
        return TrainingDomain(float(d["fs_hz"]), int(d["n_samples"]), tuple(float(v) for v in d["speed_hz"]),
                              tuple(int(b) for b in d["n_blades"]), tuple(float(v) for v in d["log_rms"]),
                              int(d.get("min_samples", MIN_FEATURE_SAMPLES)))

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.fs_hz

    def speed_search_hz(self) -> tuple[float, float]:
        """Where a missing shaft speed is searched (Hz): the trained range widened by SPEED_SEARCH_WIDEN."""
        return SPEED_SEARCH_WIDEN[0] * self.speed_hz[0], SPEED_SEARCH_WIDEN[1] * self.speed_hz[1]

    def dataset_gaps(self, fs_hz: float, n_samples: int, speed_hz: np.ndarray, n_blades: np.ndarray,
                     speed_margin: float = 0.0) -> list[str]:
        """Why a DATASET's records (``fs_hz``, ``n_samples`` each, per-record ``speed_hz`` and
        ``n_blades``) lie outside this domain as ``rubdx evaluate`` feeds them: as stored, neither
        resampled nor cut into windows (``rubdx predict`` does both and flags per record). Empty when
        every record lies inside. ``speed_margin`` widens the speed range as in ``flags``."""
        out = []
        if abs(fs_hz - self.fs_hz) > 1e-9 * self.fs_hz:
            out.append(f"fs {fs_hz:g} Hz, the model's {self.fs_hz:g} Hz (not resampled)")
        if int(n_samples) != self.n_samples:
            out.append(f"{int(n_samples)} samples a record, the model's {self.n_samples}")
        blades = np.asarray(n_blades)
        off = ~np.isin(blades, self.n_blades)
        if off.any():
            others = sorted(int(b) for b in np.unique(blades[off]))
            out.append(f"{plural(int(off.sum()), 'record')} with n_blades {others} "
                       f"not in {list(self.n_blades)}")
        lo, hi = self.speed_hz
        speed = np.asarray(speed_hz, float)
        outside = (speed < lo * (1 - speed_margin - 1e-9)) | (speed > hi * (1 + speed_margin + 1e-9))
        if outside.any():
            out.append(f"{plural(int(outside.sum()), 'record')} at speeds outside {lo:.3g}-{hi:.3g} Hz"
                       + (f" (+-{speed_margin:.0%})" if speed_margin else ""))
        return out

    def flags(self, windows: np.ndarray | None, fs_hz: float | None, speed_hz: float | None, n_blades: int,
              speed_margin: float, level_margin_decades: float, unit_hints: bool = True) -> list[str]:
        """Why a recording lies outside this domain; empty when it lies inside. ``windows``: its
        (n_windows, n_samples) cuts at the model's rate (m/s^2), whose median level is compared
        with the training records' (the same ``log_rms``, per record of n_samples); ``fs_hz``: the
        recording's own rate. ``speed_margin`` widens the speed range (a share of it),
        ``level_margin_decades`` the level range. ``unit_hints``: a level outside it names the units
        whose factor would bring it in (``unit_hint``); False where the file states its unit already."""
        out = []
        lo, hi = self.speed_hz
        if speed_hz is not None and not lo * (1 - speed_margin) <= speed_hz <= hi * (1 + speed_margin):
            rpm = lo * (1 - speed_margin) <= speed_hz / 60.0 <= hi * (1 + speed_margin)  # rpm typed as Hz
            out.append(f"speed {speed_hz:.3g} Hz outside {lo:.3g}-{hi:.3g}"
                       + (f" (looks like rpm: {speed_hz / 60.0:.4g} Hz; a metadata CSV takes speed_rpm)" if rpm else ""))
        if fs_hz is not None and fs_hz < self.fs_hz * (1 - 1e-9):
            out.append(f"fs {fs_hz:g} Hz below the model's {self.fs_hz:g} Hz")
        if n_blades not in self.n_blades:
            out.append(f"n_blades {n_blades} not in {list(self.n_blades)}")
        if windows is not None:
            level = float(np.median(log_rms(windows, axis=-1)))
            llo, lhi = self.log_rms
            if not llo - level_margin_decades <= level <= lhi + level_margin_decades:
                out.append(f"rms 10^{level:.2f} m/s^2 outside 10^{llo:.2f}-10^{lhi:.2f}"
                           + (unit_hint(level, (llo - level_margin_decades, lhi + level_margin_decades))
                              if unit_hints else ""))
        return out
