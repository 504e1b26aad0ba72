"""The evidence behind a label (issue 15): the paper's signatures measured on a recording, each
against its threshold (``signatures``: the report's full list), and the short text of the
predictions table's ``evidence`` column (``evidence``). Read off the features a model read (the
median over a recording's windows) and the share of its blade slots that ring
(``SLOTS_RINGING``, ``models.severity.slots_ringing``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from rubdx.classes import CLASS_ID, NORMAL_MAX_GRADE_MM_S
from rubdx.datagen.reference import REFERENCE_GRADE_MM_S
from rubdx.features.ring_slots import RING_ONSET_SD
from rubdx.wording import plural

SYNC_EVIDENCE = 0.1  # the synchronous-share signature is "present" when a tenth of the band repeats every
#                      revolution (no longer a gate on the slots: they are judged against the noise)
SLOTS_RINGING = "tsa_slots_ringing"  # share of the blade slots that ring (``ring_slots.ringing_onsets``), beside
#                                      the features

# thresholds of the full evidence (``signatures``); the short string names the same measurements
BPF_OVER_FLOOR = 5.0  # the BPF line's ratio to the median of its +-(n+1) f_r neighbourhood: the largest
#                       of the ~20 noise bins searched exceeds 5x their median with chance ~1e-6
#                       (Rayleigh: P(A > c median) = exp(-c^2 ln 2)); healthy simulated records reach 3.5x
SIDEBANDS_PRESENT = 4  # of the 2 x 3 lines BPF +- k f_r, each over 3x the floor (features.extract):
#                        a floor's own peaks pass the 3x test now and then (0-3 in healthy records)
RAHMONIC_SD = 5.0  # cepstral peak at the shaft period over the cepstrum's floor, in its sd (healthy: < 4)
HARMONIC_RATIO = 0.1  # 2X/1X, 3X/1X: the linear unbalanced rotor keeps them under 0.01; a rub's
#                       piecewise contact force grows them (paper Sec. 4.2, Fig. 15)
CONTACT_SLOTS = 2  # slots ringing that, with the BPF line over BPF_OVER_FLOOR, mark contact under a healthy
#                   label (``contact_flags``; benchmarks/results/contact_flags.md, session 22): 0 of 1700 healthy
#                   records flagged (seed 9, 16 blades and seed 31, held out of the choice, clean, 0 and -5 dB,
#                   each read in m/s^2, g and volts); 29 of the 33 rubs that a 100 mV/g sensor's volts read as healthy
HEALTHY_1X_RATIO = NORMAL_MAX_GRADE_MM_S / REFERENCE_GRADE_MM_S  # 1X over the healthy baseline (grade
#                       G1) beyond the normal class's largest grade G2.5 (ISO 1940-1; the unbalance class
#                       starts at G6.3, 6.3x)


@dataclass(frozen=True)
class Signature:
    """One of the paper's signatures measured on a recording, against its threshold.

    ``value`` in the unit ``measured`` states; ``present`` is None when there is no threshold to
    judge it by; ``short`` is its part of the short ``evidence`` text ('' when the short text
    leaves it out)."""

    name: str
    value: float
    measured: str
    threshold: str
    present: bool | None
    meaning: str
    short: str = ""


def _ratio_to(features: dict[str, float], num: str, den: str) -> float | None:
    for suffix in ("", "_re_healthy_1x"):
        if num + suffix in features and den + suffix in features:
            return float(10 ** (features[num + suffix] - features[den + suffix]))
    return None


def _times_floor(v: float) -> str:
    """``BPF 4.9x floor``: truncated, never rounded up to the threshold it is read against (4.97 is
    not "5.0x"); whole numbers from 10x."""
    t = math.floor(v * 10 + 1e-9) / 10  # + 1e-9: 10 ** log10(120) may come back as 119.99999999999997
    return f"BPF {t:.1f}x floor" if v < 10 else f"BPF {math.floor(t):d}x floor"


def signatures(features: dict[str, float], n_blades: int) -> list[Signature]:
    """The paper's signatures (Sec. 4: BPF and its +-k f_r sidebands, the shaft-period rahmonic,
    2X/3X, the synchronous share, blade slots ringing, 1X level) read off a recording's features
    (``features.extract`` names, e.g. the median over its windows), each against its threshold."""
    out = []
    if "log_bpf_to_floor" in features:
        v = float(10 ** features["log_bpf_to_floor"])
        out.append(Signature("BPF line over the local floor", v, f"{v:.3g}x the floor", f">= {BPF_OVER_FLOOR:g}x",
                             v >= BPF_OVER_FLOOR, "impacts once per blade pass (Fig. 14)", _times_floor(v)))
    if "sideband_count" in features:
        v = float(features["sideband_count"])
        out.append(Signature("sidebands BPF +- k f_r over 3x the floor", v, f"{int(round(v))} lines",
                             f">= {SIDEBANDS_PRESENT}", v >= SIDEBANDS_PRESENT,
                             "impacts modulated once per revolution: few blades or an orbit touching on one side",
                             f"{plural(int(round(v)), 'sideband')} over floor"))
    if "ceps_shaft_r1" in features:
        v = float(features["ceps_shaft_r1"])
        out.append(Signature("cepstral rahmonic at the shaft period 1/f_r", v, f"{v:.3g} sd over the floor",
                             f">= {RAHMONIC_SD:g} sd", v >= RAHMONIC_SD,
                             "a pattern repeating every revolution (Fig. 16)", f"rahmonic {v:.1f} sd"))
    for order in (2, 3):
        v = _ratio_to(features, f"log_amp_{order}x", "log_amp_1x")
        if v is not None:
            out.append(Signature(f"{order}X/1X", v, f"{v:.3g}", f">= {HARMONIC_RATIO:g}", v >= HARMONIC_RATIO,
                                 "shaft harmonics of a piecewise (contact) stiffness (Fig. 15)",
                                 f"2X/1X {v:.2g}" if order == 2 else ""))
    sync = features.get("tsa_sync_fraction")
    if sync is not None:
        sync = float(sync)
        out.append(Signature("synchronous share of the casing-mode band", float(sync), f"{sync:.1%}",
                             f">= {SYNC_EVIDENCE:.0%}", sync >= SYNC_EVIDENCE,
                             "casing ringing locked to the shaft angle (time-synchronous average)", f"sync {sync:.0%}"))
    if SLOTS_RINGING in features:
        k = int(round(features[SLOTS_RINGING] * n_blades))
        out.append(Signature("blade slots ringing (envelope of each window, median)", float(k),
                             f"{k}/{n_blades} slots", f"onset over {RING_ONSET_SD:g} noise sd", k >= 1,
                             "which blades touch: one slot per touching blade" if k else
                             "no slot's burst stands out of the noise", f"{k}/{n_blades} slots ring"))
    if "log_amp_1x_re_healthy_1x" in features:
        v = float(10 ** features["log_amp_1x_re_healthy_1x"])
        out.append(Signature("1X over the healthy baseline", v, f"{v:.3g}x healthy", f">= {HEALTHY_1X_RATIO:g}x",
                             v >= HEALTHY_1X_RATIO, "unbalance beyond the normal grades (unbalance from 6.3x)",
                             f"1X {v:.2g}x healthy"))
    elif "log_amp_1x" in features:
        v = float(10 ** features["log_amp_1x"])
        out.append(Signature("1X level", v, f"{v:.3g} m/s^2", "none: the model reads absolute levels", None,
                             "unbalance; without a healthy baseline (rubdx adapt) no threshold",
                             f"1X {v:.2g} m/s^2"))
    return out


def evidence(features: dict[str, float], n_blades: int) -> str:
    """The paper's signatures on one recording, short (``signatures``' short texts, e.g.
    ``BPF 12x floor; 6 sidebands over floor; rahmonic 9.0 sd; ...``)."""
    return "; ".join(s.short for s in signatures(features, n_blades) if s.short)


def contact_flags(features: dict[str, float], n_blades: int, label: str,
                  rub_windows: tuple[int, int] = (0, 1)) -> list[str]:
    """[] or why a healthy ``label`` (normal, unbalance) is contradicted by the signatures of
    contact that do not scale with the signal's level: the BPF line over BPF_OVER_FLOOR and
    CONTACT_SLOTS or more blade slots ringing. A level off by a unit moves the level-read label,
    not these (the domain's level range spans decades: a factor of 10 may stay inside it).
    ``rub_windows``: (windows that read a rub, windows) of the recording; where some do, too few
    in a row to relabel it (``pooling.read_windows``), the rub may be in part of it, and the flag says so."""
    if CLASS_ID.get(label) not in (CLASS_ID["normal"], CLASS_ID["unbalance"]):
        return []
    if "log_bpf_to_floor" not in features or SLOTS_RINGING not in features:
        return []
    bpf, slots = float(10 ** features["log_bpf_to_floor"]), int(round(features[SLOTS_RINGING] * n_blades))
    if bpf < BPF_OVER_FLOOR or slots < CONTACT_SLOTS:
        return []
    rubbing, windows = rub_windows
    cause = ("a level a unit off reads a rub as healthy: check scale=" if not rubbing else
             f"{rubbing} of its {windows} windows read a rub, too few in a row to relabel it: a rub in part of it, "
             "windows=true shows where; or a level a unit off: check scale=")
    return [f"read {label}, yet the signatures of contact stand: {_times_floor(bpf)}, {slots}/{n_blades} slots ring "
            f"({cause})"]
