"""The rig and dataset presets that make ``rubdx generate`` write a machine's matched dataset.

From a ``MachineProfile``: the machine's sampling rate, record length, blade count and speed range;
a rub block that fits the blade count; the simulated transfer scaled so the simulated healthy 1X
meets the machine's (a sensor-gain range about the measured ratio); the background level and the
resonances it excites. What healthy recordings cannot tell is randomised widely, and the preset
says so in a comment: the casing mode, the critical speed (shaft stiffness), contact stiffness.
"""
from __future__ import annotations

import numpy as np

from rubdx.datagen.reference import REFERENCE_GRADE_MM_S, linear_casing_1x_m_s2
from rubdx.datagen.rig import rig_params
from rubdx.models.machine import MachineProfile

BLOCK_PITCH_SHARE = 0.6  # the block's half-width is at most 0.6 of half the blade pitch (one blade on it at a time)
GAIN_SPREAD = 2.0  # the sensor gain spans /2..x2 about the measured transfer ratio
BACKGROUND_SPREAD = 2.0  # the background RMS spans /2..x2 about the healthy recordings'
RESONANCE_SPREAD = 1.25  # a background resonance spans /1.25..x1.25 about the one found
CRITICAL_SPAN = 3.0  # shaft stiffness log-uniform over /3..x3: the first critical over /1.7..x1.7
CASING_MODE_LOW_HZ = 1000.0  # the casing mode, unknown, log-uniform from 1 kHz to 0.4 fs
CASING_MODE_TOP_SHARE = 0.4


def block_half_width_deg(n_blades: int, default_deg: float) -> float:
    """The rub block's half-width (deg): the rig's default when it fits the blade count, else
    BLOCK_PITCH_SHARE of half the blade pitch (180 / n_blades)."""
    return float(min(default_deg, BLOCK_PITCH_SHARE * 180.0 / n_blades))


def transfer_ratio(prof: MachineProfile, rig: dict) -> float:
    """Median over the healthy recordings of measured 1X / the default rig's linear 1X at the
    reference grade and the same speed: how much louder the machine's transfer path is."""
    ratios = []
    for m in prof.recordings:
        p = rig_params(rig, speed_hz=m.speed_hz, n_blades=prof.n_blades,
                       block_half_width_deg=block_half_width_deg(prof.n_blades, rig["block_half_width_deg"]))
        ratios.append(m.amp_1x_m_s2 / linear_casing_1x_m_s2(p, REFERENCE_GRADE_MM_S))
    return float(np.median(ratios))


def matched_presets(prof: MachineProfile, rig: dict, randomize: dict) -> tuple[dict, dict, list[str]]:
    """(rig preset, dataset preset, notes): the rig ``rig`` (conf/rig) and the default
    ``randomize`` ranges (conf/generate.yaml) moved to the machine of ``prof``."""
    half_width = block_half_width_deg(prof.n_blades, float(rig["block_half_width_deg"]))
    rig_out = {**rig, "n_blades": prof.n_blades, "speed_hz": float(np.mean(prof.speeds_seen_hz)),
               "block_half_width_deg": half_width}
    k = transfer_ratio(prof, rig)
    ref_bg = prof.background_rms_m_s2
    rand = dict(randomize)
    rand["sensor_gain"] = {"low": k / GAIN_SPREAD, "high": k * GAIN_SPREAD, "log": True}
    rand["background_rms_m_s2"] = {"low": ref_bg / BACKGROUND_SPREAD, "high": ref_bg * BACKGROUND_SPREAD, "log": True}
    for key, f in zip(("background_mode_a_hz", "background_mode_b_hz"), prof.resonances_hz):
        rand[key] = {"low": f / RESONANCE_SPREAD, "high": min(f * RESONANCE_SPREAD, 0.45 * prof.fs_hz), "log": True}
    k1 = float(rig["shaft_stiffness_n_m"])
    rand["shaft_stiffness_n_m"] = {"low": k1 / CRITICAL_SPAN, "high": k1 * CRITICAL_SPAN, "log": True}
    rand["casing_mode_hz"] = {"low": CASING_MODE_LOW_HZ, "high": CASING_MODE_TOP_SHARE * prof.fs_hz, "log": True}
    dataset = {"fs_hz": prof.fs_hz, "duration_s": round(prof.duration_s, 6), "n_blades": prof.n_blades,
               "speed_hz": [round(v, 4) for v in prof.speed_range_hz], "randomize": rand}
    notes = [
        f"transfer: the machine's healthy 1X is {k:.3g}x the default rig's at the same speeds and G{REFERENCE_GRADE_MM_S:g}; "
        f"sensor_gain drawn {k / GAIN_SPREAD:.3g}-{k * GAIN_SPREAD:.3g}",
        f"rub block half-width {half_width:.3g} deg for {prof.n_blades} blades (below half the pitch, "
        f"{180 / prof.n_blades:.3g} deg)",
        f"background RMS drawn {ref_bg / BACKGROUND_SPREAD:.3g}-{ref_bg * BACKGROUND_SPREAD:.3g} m/s^2 about the healthy recordings'",
        ("background resonances drawn about " + ", ".join(f"{f:.0f} Hz" for f in prof.resonances_hz))
        if prof.resonances_hz else "no background resonance found: the default ranges are kept",
        f"NOT measurable from healthy recordings, randomised widely: casing mode {CASING_MODE_LOW_HZ:g}-"
        f"{CASING_MODE_TOP_SHARE * prof.fs_hz:.0f} Hz, shaft stiffness /{CRITICAL_SPAN:g}..x{CRITICAL_SPAN:g} "
        "(first critical /1.7..x1.7), contact stiffness and friction as conf/generate.yaml, masses as the rig",
    ]
    return rig_out, dataset, notes
