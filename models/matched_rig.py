"""The rig and dataset presets that make ``rubdx generate`` write a machine's matched dataset.

From a ``MachineProfile``: the machine's sampling rate, record length, blade count and speed range;
a rub block that fits the blade count; the background's level and spectrum (the healthy
recordings' floor, tabulated, and a white sensor noise below it).

The healthy 1X against speed is the machine's transfer path, and the rig model can be fitted to
it: the linearised rig (``datagen.reference``) with its shaft stiffness scaled by s (which moves
the first critical speed by sqrt(s)) and its sensor gain g, log10 A_1X(f) = log10 g +
log10 L(f; s), is fitted to the healthy recordings' 1X lines (s on a grid over /CRITICAL_SPAN..
xCRITICAL_SPAN, g in closed form as the mean log ratio; least squares in log10). The fitted curve
is the machine's healthy 1X baseline, and the matched dataset draws s and g about the fit. The
healthy recordings' own grades are unknown (G0.4-G2.5): their scatter, about 0.2 decades, is the
fit's residual. What healthy recordings cannot tell is randomised widely, and the preset says so:
the casing mode, contact stiffness and friction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rubdx.datagen.reference import REFERENCE_GRADE_MM_S, linear_casing_1x_m_s2
from rubdx.datagen.rig import rig_params
from rubdx.models.machine import MachineProfile

BLOCK_PITCH_SHARE = 0.6  # the block's half-width is at most 0.6 of half the blade pitch (one blade on it at a time)
GAIN_SPREAD = 2.0  # the sensor gain spans /2..x2 about the measured transfer ratio
BACKGROUND_SPREAD = 2.0  # the background RMS spans /2..x2 about the healthy recordings' floor (machine.background_floor)
TONE_SPREAD = 1.5  # the blade-passing tone spans /1.5..x1.5 about the healthy recordings' lowest and highest
CRITICAL_SPAN = 4.0  # the fit searches the shaft stiffness over /4..x4 of the rig's (first critical /2..x2)
STIFFNESS_GRID = 41  # log-spaced stiffness scales tried
STIFFNESS_SPREAD = 1.3  # the matched dataset draws the stiffness /1.3..x1.3 about the fit
BASELINE_KNOTS = 24  # knots of the healthy 1X curve over the profile's speed range
CASING_MODE_LOW_HZ = 1000.0  # the casing mode, unknown, log-uniform from 1 kHz to 0.4 fs
CASING_MODE_TOP_SHARE = 0.4
# the white sensor noise is in the healthy recordings' floor already (its table holds it): the matched rig adds its own
# at 1/30..1/3 of the floor's RMS (0.1-11 % of its power), not conf/generate.yaml's 0.001-0.02 m/s^2, which on a quiet
# machine (comp8: floor 0.009 m/s^2) was up to twice the floor and flattened the table's shape
SENSOR_NOISE_SHARE = (1.0 / 30.0, 1.0 / 3.0)


def block_half_width_deg(n_blades: int, default_deg: float) -> float:
    """The rub block's half-width (deg): the rig's default when it fits the blade count, else
    BLOCK_PITCH_SHARE of half the blade pitch (180 / n_blades)."""
    return float(min(default_deg, BLOCK_PITCH_SHARE * 180.0 / n_blades))


@dataclass(frozen=True)
class TransferFit:
    """The rig fitted to a machine's healthy 1X: shaft-stiffness scale, sensor gain, the residual
    (decades RMS) and the healthy 1X curve at BASELINE_KNOTS speeds over the profile's range."""

    stiffness_scale: float
    gain: float
    residual_decades: float
    baseline: dict


def _linear_1x(rig: dict, prof: MachineProfile, speeds: np.ndarray, scale: float) -> np.ndarray:
    """log10 of the unit-gain linear rig's 1X at G_ref, shaft stiffness x ``scale``, per speed."""
    half = block_half_width_deg(prof.n_blades, float(rig["block_half_width_deg"]))
    base = {**rig, "sensor_gain": 1.0, "shaft_stiffness_n_m": float(rig["shaft_stiffness_n_m"]) * scale,
            "n_blades": prof.n_blades, "block_half_width_deg": half, "tip_errors_m": None}
    return np.log10([linear_casing_1x_m_s2(rig_params(base, speed_hz=float(f)), REFERENCE_GRADE_MM_S)
                     for f in speeds])


def fit_transfer(prof: MachineProfile, rig: dict) -> TransferFit:
    """Fit the rig's shaft stiffness and sensor gain to the healthy recordings' 1X (module docstring)."""
    f = np.array([m.speed_hz for m in prof.recordings])
    y = np.log10([m.amp_1x_m_s2 for m in prof.recordings])
    best = None
    for scale in np.geomspace(1.0 / CRITICAL_SPAN, CRITICAL_SPAN, STIFFNESS_GRID):
        r = y - _linear_1x(rig, prof, f, scale)
        res = float(np.sqrt(np.mean((r - r.mean()) ** 2)))
        if best is None or res < best[0]:
            best = (res, float(scale), float(r.mean()))
    res, scale, log_gain = best
    knots = np.geomspace(prof.speed_range_hz[0], prof.speed_range_hz[1], BASELINE_KNOTS)
    curve = log_gain + _linear_1x(rig, prof, knots, scale)
    return TransferFit(scale, 10.0 ** log_gain, res,
                       {"speed_hz": [round(float(v), 4) for v in knots], "log10_1x": [float(v) for v in curve]})


def _range_like(base, low: float, high: float, log: bool) -> list | dict:
    """A randomize range in the form ``base`` has in conf/generate.yaml ([low, high], or
    {low, high, log}), so the preset merges onto it (hydra cannot merge a mapping onto a list)."""
    if isinstance(base, (list, tuple)):
        return [float(low), float(high)]
    return {"low": float(low), "high": float(high), "log": bool(log)}


def matched_presets(prof: MachineProfile, rig: dict, randomize: dict,
                    fit: TransferFit) -> tuple[dict, dict, list[str]]:
    """(rig preset, dataset preset, notes): the rig ``rig`` (conf/rig) and the default
    ``randomize`` ranges (conf/generate.yaml) moved to the machine of ``prof`` and its ``fit``."""
    half_width = block_half_width_deg(prof.n_blades, float(rig["block_half_width_deg"]))
    k1 = float(rig["shaft_stiffness_n_m"]) * fit.stiffness_scale
    rig_out = {**rig, "n_blades": prof.n_blades, "speed_hz": float(np.mean(prof.speeds_seen_hz)),
               "block_half_width_deg": half_width, "shaft_stiffness_n_m": k1, "sensor_gain": fit.gain,
               "background_shape_hz": list(prof.background.knots_hz),
               "background_shape_log10": list(prof.background.log10_amplitude)}
    k = fit.gain
    # the rig's background is mechanical, scaled by the sensor gain with the rest (datagen/sensor.py): drawn
    # about the healthy RMS over the fitted gain, it is recorded at the healthy recordings' level (before
    # session 23 it was drawn about the healthy RMS itself and recorded x gain: 25x too loud at a gain of 25)
    ref_bg = prof.background.rms_m_s2 / k
    rand = dict(randomize)
    ranges = {"sensor_gain": (k / GAIN_SPREAD, k * GAIN_SPREAD),
              "background_rms_m_s2": (ref_bg / BACKGROUND_SPREAD, ref_bg * BACKGROUND_SPREAD),
              "sensor_noise_rms_m_s2": tuple(share * prof.background.rms_m_s2 for share in SENSOR_NOISE_SHARE),
              "shaft_stiffness_n_m": (k1 / STIFFNESS_SPREAD, k1 * STIFFNESS_SPREAD),
              "casing_mode_hz": (CASING_MODE_LOW_HZ, CASING_MODE_TOP_SHARE * prof.fs_hz)}
    tone_lo, tone_hi = prof.aero_bpf_m_s2
    if tone_hi > 0:
        ranges["aero_bpf_m_s2"] = (tone_lo / TONE_SPREAD, tone_hi * TONE_SPREAD)
    for key, (low, high) in ranges.items():
        rand[key] = _range_like(randomize.get(key, {}), low, high, log=True)
    dataset = {"fs_hz": prof.fs_hz, "duration_s": round(prof.duration_s, 6), "n_blades": prof.n_blades,
               "speed_hz": [round(v, 4) for v in prof.speed_range_hz], "randomize": rand}
    notes = [
        f"transfer: the rig model (conf/rig/paper_rig.yaml) fitted to the healthy 1X lines takes a shaft stiffness "
        f"x{fit.stiffness_scale:.3g} of its own (its first critical x{fit.stiffness_scale ** 0.5:.3g}) and a sensor gain "
        f"{k:.3g}, residual {fit.residual_decades:.2f} decades: an effective fit of the 1X against speed, not a "
        f"measurement of this machine's stiffness or sensor; the matched dataset draws the stiffness "
        f"/{STIFFNESS_SPREAD:g}..x{STIFFNESS_SPREAD:g} and the gain {k / GAIN_SPREAD:.3g}-{k * GAIN_SPREAD:.3g} about it",
        f"rub block half-width {half_width:.3g} deg for {prof.n_blades} blades (below half the pitch, "
        f"{180 / prof.n_blades:.3g} deg)",
        f"background RMS drawn {ref_bg / BACKGROUND_SPREAD:.3g}-{ref_bg * BACKGROUND_SPREAD:.3g} m/s^2 before the sensor gain: "
        f"about the healthy recordings' floor, {prof.background.rms_m_s2:.3g} m/s^2 once recorded",
        f"background spectrum: the healthy recordings' floor at {len(prof.background.knots_hz)} frequencies "
        f"{prof.background.knots_hz[0]:.3g}-{prof.background.knots_hz[-1]:.0f} Hz (the rig's two background modes unused)",
        f"white sensor noise drawn {SENSOR_NOISE_SHARE[0] * prof.background.rms_m_s2:.3g}-"
        f"{SENSOR_NOISE_SHARE[1] * prof.background.rms_m_s2:.3g} m/s^2: below the floor, which holds the machine's own",
        (f"blade-passing tone in every class, drawn {tone_lo / TONE_SPREAD:.3g}-{tone_hi * TONE_SPREAD:.3g} m/s^2 about "
         "the healthy recordings' (aerodynamic: a BPF line alone is no rub on this machine)") if tone_hi > 0
        else "no blade-passing tone in the healthy recordings: none in the matched dataset",
        f"NOT measurable from healthy recordings, randomised widely: casing mode {CASING_MODE_LOW_HZ:g}-"
        f"{CASING_MODE_TOP_SHARE * prof.fs_hz:.0f} Hz, contact stiffness and friction as conf/generate.yaml, "
        "masses as the rig",
    ]
    return rig_out, dataset, notes


def matched_features(prof: MachineProfile, features: dict) -> dict:
    """The feature settings (conf/features) moved to the machine: the enveloped / synchronously
    averaged band spans the casing modes the matched rig may have (CASING_MODE_LOW_HZ to 0.4 fs)
    instead of the paper rig's 1-8 kHz, and the band energies split at half the lowest
    blade-passing frequency (below it: shaft orders; up to 1 kHz: blade pass) and at Nyquist."""
    top = CASING_MODE_TOP_SHARE * prof.fs_hz
    orders_top = min(float(features["band_edges_hz"][1]), 0.5 * prof.n_blades * prof.speed_range_hz[0])
    return {**features, "envelope_band_hz": [CASING_MODE_LOW_HZ, top],
            "band_edges_hz": [0.0, orders_top, CASING_MODE_LOW_HZ, prof.fs_hz / 2]}
