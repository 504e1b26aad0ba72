"""Which blades touch: the blade slots of the time-synchronous average that ring (issue 15).

A rub is locked to the shaft angle, so the TSA of the casing-mode band (``features.synchronous``,
the same kernel as the ``tsa_*`` features) keeps one burst per touching blade, one blade pitch
360/N deg apart per blade between them. ``blade_slots`` cuts the averaged revolution into N slots
and names those that ring by the one rule of ``features.synchronous.ringing_slots`` (also behind
the ``evidence`` column's count and the severity regressors' ``tsa_slots_ringing``): a slot's
mean square above what the noise left in the average would reach with chance
``RING_FALSE_ALARM`` in the whole recording, and not a neighbour's spill (``SPILL_SHARE``: the
casing mode's ring-down, the burst's onset). There is no gate on the band's synchronous share: a light rub that repeats in
a few slots only is shown as soon as those slots stand out of the noise.

Angles are shaft angles from the recording's first sample: without a once-per-revolution mark
they place the slots relative to each other (their separations in blade pitches), not to a
numbered blade. ``plot_blade_slots`` draws them: a polar bar per slot and the averaged
revolution unrolled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from rubdx.features.extract import FeatureSettings
from rubdx.features.synchronous import (RING_FALSE_ALARM, SPILL_SHARE, RevolutionSlots, ring_threshold,
                                       revolution_slots, ringing_slots)
from rubdx.models.signatures import Signature
from rubdx.report.figures import FigureSettings, figure_grid

RING_SHARE = SPILL_SHARE  # kept for callers: a ringing slot's excess over its neighbours' spill
BAND_HZ = FeatureSettings().envelope_band_hz  # the casing-mode band the features average


@dataclass(frozen=True)
class BladeSlots:
    """The slots of one recording's TSA and which of them ring (``blade_slots``)."""

    slots: RevolutionSlots
    relative_energy: np.ndarray  # (n_blades,) slot excess over the quietest / the strongest slot's, 0..1
    ringing: np.ndarray  # indices of the ringing slots (``ringing_slots``), in angle order
    judged: bool  # the noise left in the average could be measured (2 or more revolutions)
    threshold_relative: float  # ``ring_threshold`` on the scale of relative_energy (NaN: not judged)

    @property
    def n_blades(self) -> int:
        return self.relative_energy.size

    @property
    def ringing_deg(self) -> np.ndarray:
        """Centres of the ringing slots (deg from the recording's first sample)."""
        return self.slots.slot_centre_deg[self.ringing]

    def separations_pitches(self) -> list[int]:
        """Gaps between consecutive ringing slots around the revolution, in blade pitches (they
        sum to N for two or more slots)."""
        k = np.sort(self.ringing)
        if k.size < 2:
            return []
        return [int(v) for v in np.diff(np.append(k, k[0] + self.n_blades))]

    def signature(self) -> Signature:
        """The count of ringing slots as one evidence item, with their angles and separations."""
        n, k = self.n_blades, int(self.ringing.size)
        name = "blade slots ringing (TSA of the whole recording)"
        rule = f"over the noise (false alarm {RING_FALSE_ALARM:.0%}), not a neighbour's spill"
        if not self.judged:
            return Signature(name, 0.0, f"0/{n} slots", rule, False,
                             "not read: fewer than 2 revolutions, the noise cannot be told from a repeat")
        if k == 0:
            return Signature(name, 0.0, f"0/{n} slots", rule, False,
                             f"no slot stands out of the noise (synchronous share {self.slots.sync_fraction:.1%})")
        where = ", ".join(f"{a:.0f}°" for a in self.ringing_deg)
        gaps = self.separations_pitches()
        text = f"{k}/{n} slots at {where}" + (f"; gaps {gaps} pitches of {360 / n:.3g}°" if gaps else "")
        return Signature(name, float(k), text, rule, True,
                         "which blades touch: one slot per touching blade" if k < n else "every blade touches")


def blade_slots(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                band_hz: tuple[float, float] = BAND_HZ) -> BladeSlots:
    """The TSA slots of ``x`` (m/s^2 at ``fs_hz`` Hz; shaft ``speed_hz`` Hz, taken as constant over
    the whole recording) in ``band_hz`` (Hz, capped below Nyquist) and the ringing ones."""
    hi = min(band_hz[1], 0.5 * fs_hz)
    slots = revolution_slots(x, fs_hz, speed_hz, n_blades, (min(band_hz[0], hi), hi))
    low = float(slots.slot_mean_square.min())
    span = float(slots.slot_mean_square.max()) - low
    rel = (slots.slot_mean_square - low) / span if span > 0 else np.zeros(n_blades)
    thr = ring_threshold(slots)
    thr_rel = (thr - low) / span if span > 0 and np.isfinite(thr) else float("nan")
    return BladeSlots(slots, rel, ringing_slots(slots), bool(np.isfinite(thr)), thr_rel)


def shade_ringing(ax, b: BladeSlots, alpha: float = 0.15) -> None:
    """Shade ``b``'s ringing slots on an axis of shaft angle (deg, 0-360), a slot across 0 deg in two parts."""
    s = b.slots
    for i in b.ringing:
        start = s.slot_start_deg[i]
        ax.axvspan(start, min(start + s.slot_pitch_deg, 360.0), color="tab:red", alpha=alpha)
        if start + s.slot_pitch_deg > 360.0:
            ax.axvspan(0.0, start + s.slot_pitch_deg - 360.0, color="tab:red", alpha=alpha)


def plot_blade_slots(b: BladeSlots, settings: FigureSettings) -> Figure:
    """Polar bars of the slots' relative energy (ringing slots red; the circle: what noise alone
    reaches, ``ring_threshold``) and the averaged revolution unrolled (m/s^2 against shaft angle,
    ringing slots shaded)."""
    fig = figure_grid(settings, 1, 2, height_per_row=4.0)[0]
    for ax in fig.axes:
        ax.remove()
    polar = fig.add_subplot(1, 2, 1, projection="polar")
    flat = fig.add_subplot(1, 2, 2)
    s = b.slots
    pitch = np.radians(s.slot_pitch_deg)
    colours = ["tab:red" if i in set(b.ringing.tolist()) else "0.6" for i in range(b.n_blades)]
    polar.bar(np.radians(s.slot_centre_deg), b.relative_energy, width=0.9 * pitch, color=colours, label="slots")
    ring = np.linspace(0, 2 * np.pi, 181)
    top = 1.05
    if np.isfinite(b.threshold_relative):
        level = max(b.threshold_relative, 0.0)
        polar.plot(ring, np.full(ring.size, level), color="tab:red", ls=":", lw=0.9,
                   label=f"noise alone (false alarm {RING_FALSE_ALARM:.0%})")
        top = max(top, 1.05 * level)
    polar.set_ylim(0, top)
    verdict = (f"{b.ringing.size} of {b.n_blades} slots ring" if b.judged
               else "not read: fewer than 2 revolutions")
    polar.set_title(f"Slot energy / strongest, {verdict}", fontsize=10)
    angle = np.arange(s.tsa_m_s2.size) * 360.0 / s.tsa_m_s2.size
    flat.plot(angle, s.tsa_m_s2 - s.tsa_m_s2.mean(), lw=0.6, color="tab:blue")
    shade_ringing(flat, b)
    flat.set(title=f"TSA of the {BAND_HZ[0]:.0f}-{BAND_HZ[1]:.0f} Hz band over {s.n_revolutions} revolutions",
             xlabel="shaft angle from the first sample (°)", ylabel="acceleration (m/s²)", xlim=(0, 360),
             xticks=np.arange(0, 361, 60))
    return fig
