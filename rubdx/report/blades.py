"""Which blades touch: the blade slots of the casing band's averaged envelope that ring (issue 15).

A rub is locked to the shaft angle: every touching blade puts an energy burst into its slot every
revolution. The drive's speed wander (0.05-0.3 %) moves a revolution by up to a millisecond, which
dephases the band's own time-synchronous average at a casing mode of a few kHz
(``features.synchronous``) but leaves a burst in its slot of the envelope's average
(``features.ring_slots``). ``blade_slots`` cuts that averaged revolution into N slots and names
those that ring by the one rule of ``features.ring_slots.ringing_onsets`` (also behind the
``evidence`` column's count): a slot whose sharpest rise stands over RING_ONSET_SD sd of the same
rise on the +- average (the noise alone), a false alarm in 1 % of healthy recordings. A rise is a
burst's onset, so the ring-down spilling into the next slot does not ring it.

Angles are shaft angles from the recording's first sample: without a once-per-revolution mark
they place the slots relative to each other (their separations in blade pitches), not to a
numbered blade. ``plot_blade_slots`` draws them: a polar bar per slot and the averaged envelope
unrolled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from rubdx.features.ring_slots import RING_ONSET_SD, EnvelopeSlots, envelope_slots, ringing_onsets
from rubdx.features.extract import FeatureSettings
from rubdx.models.signatures import Signature
from rubdx.report.figures import FigureSettings, figure_grid

BAND_HZ = FeatureSettings().envelope_band_hz  # the casing-mode band the features average


@dataclass(frozen=True)
class BladeSlots:
    """The slots of one recording's averaged envelope and which of them ring (``blade_slots``);
    ``slots`` None with fewer than 2 revolutions (nothing judged)."""

    slots: EnvelopeSlots | None
    n_blades: int
    ringing: np.ndarray  # indices of the ringing slots (``ringing_onsets``), in angle order

    @property
    def judged(self) -> bool:
        """The noise could be measured (2 or more revolutions)."""
        return self.slots is not None

    @property
    def ringing_deg(self) -> np.ndarray:
        """Centres of the ringing slots (deg from the recording's first sample)."""
        return np.zeros(0) if self.slots is None else self.slots.slot_centre_deg[self.ringing]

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
        name = "blade slots ringing (envelope of the whole recording)"
        rule = f"onset over {RING_ONSET_SD:g} noise sd (a false alarm in 1 % of healthy recordings)"
        if not self.judged:
            return Signature(name, 0.0, f"0/{n} slots", rule, False,
                             "not read: fewer than 2 revolutions (the noise cannot be told from a repeat) or no "
                             "casing band below Nyquist")
        if k == 0:
            return Signature(name, 0.0, f"0/{n} slots", rule, False,
                             f"no slot's burst stands out of the noise (largest onset "
                             f"{float(self.slots.onset_sd.max()):.3g} sd)")
        where = ", ".join(f"{a:.0f}°" for a in self.ringing_deg)
        gaps = self.separations_pitches()
        text = f"{k}/{n} slots at {where}" + (f"; gaps {gaps} pitches of {360 / n:.3g}°" if gaps else "")
        return Signature(name, float(k), text, rule, True,
                         "which blades touch: one slot per touching blade" if k < n else "every blade touches")


def blade_slots(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                band_hz: tuple[float, float] = BAND_HZ) -> BladeSlots:
    """The envelope slots of ``x`` (m/s^2 at ``fs_hz`` Hz; shaft ``speed_hz`` Hz, taken as constant
    over the whole recording) in ``band_hz`` (Hz, capped below Nyquist) and the ringing ones."""
    hi = min(band_hz[1], 0.5 * fs_hz)
    slots = envelope_slots(x, fs_hz, speed_hz, n_blades, (min(band_hz[0], hi), hi))
    ringing = np.zeros(0, dtype=int) if slots is None else ringing_onsets(slots)
    return BladeSlots(slots, int(n_blades), ringing)


def shade_ringing(ax, b: BladeSlots, alpha: float = 0.15) -> None:
    """Shade ``b``'s ringing slots on an axis of shaft angle (deg, 0-360), a slot across 0 deg in two parts."""
    s = b.slots
    for i in b.ringing:
        start = s.slot_start_deg[i]
        ax.axvspan(start, min(start + s.slot_pitch_deg, 360.0), color="tab:red", alpha=alpha)
        if start + s.slot_pitch_deg > 360.0:
            ax.axvspan(0.0, start + s.slot_pitch_deg - 360.0, color="tab:red", alpha=alpha)


def plot_blade_slots(b: BladeSlots, settings: FigureSettings) -> Figure:
    """Polar bars of the slots' envelope onsets in noise sd (ringing slots red; the circle: the
    rule's RING_ONSET_SD) and the averaged envelope unrolled ((m/s^2)^2 against shaft angle,
    ringing slots shaded)."""
    fig = figure_grid(settings, 1, 2, height_per_row=4.0)[0]
    for ax in fig.axes:
        ax.remove()
    polar = fig.add_subplot(1, 2, 1, projection="polar")
    flat = fig.add_subplot(1, 2, 2)
    if b.slots is None:
        polar.set_title("not read: fewer than 2 revolutions or no band below Nyquist", fontsize=10)
        return fig
    s = b.slots
    pitch = np.radians(s.slot_pitch_deg)
    colours = ["tab:red" if i in set(b.ringing.tolist()) else "0.6" for i in range(b.n_blades)]
    polar.bar(np.radians(s.slot_centre_deg), s.onset_sd, width=0.9 * pitch, color=colours, label="slots")
    ring = np.linspace(0, 2 * np.pi, 181)
    polar.plot(ring, np.full(ring.size, RING_ONSET_SD), color="tab:red", ls=":", lw=0.9,
               label=f"rings above {RING_ONSET_SD:g} sd")
    polar.set_ylim(0, 1.05 * max(float(s.onset_sd.max()), RING_ONSET_SD))
    polar.set_title(f"Slot onset / noise sd, {b.ringing.size} of {b.n_blades} slots ring", fontsize=10)
    angle = np.arange(s.envelope_tsa.size) * 360.0 / s.envelope_tsa.size
    flat.plot(angle, s.envelope_tsa, lw=0.6, color="tab:blue")
    shade_ringing(flat, b)
    flat.set(title=f"Envelope of the {BAND_HZ[0]:.0f}-{BAND_HZ[1]:.0f} Hz band over {s.n_revolutions} revolutions",
             xlabel="shaft angle from the first sample (°)", ylabel="envelope ((m/s²)²)", xlim=(0, 360),
             xticks=np.arange(0, 361, 60))
    return fig
