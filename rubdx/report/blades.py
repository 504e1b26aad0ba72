"""Which blades touch: the blade slots of the time-synchronous average that ring (issue 15).

A rub is locked to the shaft angle, so the TSA of the casing-mode band (``features.synchronous``,
the same kernel as the ``tsa_*`` features) keeps one burst per touching blade, one blade pitch
360/N deg apart per blade between them. ``blade_slots`` cuts the averaged revolution into N slots
and names those that ring: excess energy (over the quietest slot) above ``RING_SHARE`` of the
strongest slot's, read only when the band's synchronous share reaches
``severity.SYNC_EVIDENCE`` (below it the slots hold noise). RING_SHARE is a quarter: the casing
mode's ring-down (tau = 1 / (zeta 2 pi f_c) = 2.4 ms at zeta 0.02, 3.3 kHz) spills
exp(-2 T / tau) ~ 0.14 of a slot's energy into the next one (T = 1 / (N f_r) = 2.4 ms at 12
blades, 35 Hz); a tenth (the ``tsa_blades_above_tenth`` feature) counts that spill too.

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
from rubdx.features.synchronous import RevolutionSlots, revolution_slots
from rubdx.models.severity import SYNC_EVIDENCE, Signature
from rubdx.report.figures import FigureSettings, figure_grid

RING_SHARE = 0.25  # a slot rings above a quarter of the strongest slot's excess energy (see above)
BAND_HZ = FeatureSettings().envelope_band_hz  # the casing-mode band the features average


@dataclass(frozen=True)
class BladeSlots:
    """The slots of one recording's TSA and which of them ring (``blade_slots``)."""

    slots: RevolutionSlots
    relative_energy: np.ndarray  # (n_blades,) slot excess / the strongest slot's, 0..1
    ringing: np.ndarray  # indices of the ringing slots, in angle order
    judged: bool  # the synchronous share reached SYNC_EVIDENCE: the slots were read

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
        if not self.judged:
            return Signature("blade slots ringing (TSA of the whole recording)", 0.0, f"0/{n} slots",
                             f"read when sync >= {SYNC_EVIDENCE:.0%} (here {self.slots.sync_fraction:.1%})", False,
                             "not read: too little of the band repeats every revolution, the slots hold noise")
        where = ", ".join(f"{a:.0f}°" for a in self.ringing_deg)
        gaps = self.separations_pitches()
        text = f"{k}/{n} slots at {where}" + (f"; gaps {gaps} pitches of {360 / n:.3g}°" if gaps else "")
        return Signature("blade slots ringing (TSA of the whole recording)", float(k), text,
                         f"> {RING_SHARE:g} of the strongest slot, sync >= {SYNC_EVIDENCE:.0%}", k >= 1,
                         "which blades touch: one slot per touching blade" if k < n else "every blade touches")


def blade_slots(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                band_hz: tuple[float, float] = BAND_HZ) -> BladeSlots:
    """The TSA slots of ``x`` (m/s^2 at ``fs_hz`` Hz; shaft ``speed_hz`` Hz, taken as constant over
    the whole recording) in ``band_hz`` (Hz, capped below Nyquist) and the ringing ones."""
    hi = min(band_hz[1], 0.5 * fs_hz)
    slots = revolution_slots(x, fs_hz, speed_hz, n_blades, (min(band_hz[0], hi), hi))
    excess = slots.slot_excess()
    top = float(excess.max())
    rel = excess / top if top > 0 else np.zeros_like(excess)
    judged = slots.sync_fraction >= SYNC_EVIDENCE and top > 0
    ringing = np.flatnonzero(rel > RING_SHARE) if judged else np.zeros(0, dtype=int)
    return BladeSlots(slots, rel, ringing, judged)


def plot_blade_slots(b: BladeSlots, settings: FigureSettings) -> Figure:
    """Polar bars of the slots' relative energy (ringing slots red, the RING_SHARE circle) and the
    averaged revolution unrolled (m/s^2 against shaft angle, ringing slots shaded)."""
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
    polar.plot(ring, np.full(ring.size, RING_SHARE), color="tab:red", ls=":", lw=0.9, label="rings above")
    polar.set_ylim(0, 1.05)
    verdict = (f"{b.ringing.size} of {b.n_blades} slots ring" if b.judged
               else f"not read: sync {s.sync_fraction:.1%} < {SYNC_EVIDENCE:.0%}")
    polar.set_title(f"Slot energy / strongest, {verdict}", fontsize=10)
    angle = np.arange(s.tsa_m_s2.size) * 360.0 / s.tsa_m_s2.size
    flat.plot(angle, s.tsa_m_s2 - s.tsa_m_s2.mean(), lw=0.6, color="tab:blue")
    for i in b.ringing:
        start = s.slot_start_deg[i]
        flat.axvspan(start, start + s.slot_pitch_deg, color="tab:red", alpha=0.15)
        if start + s.slot_pitch_deg > 360.0:  # a slot across 0 deg
            flat.axvspan(0.0, start + s.slot_pitch_deg - 360.0, color="tab:red", alpha=0.15)
    flat.set(title=f"TSA of the {BAND_HZ[0]:.0f}-{BAND_HZ[1]:.0f} Hz band over {s.n_revolutions} revolutions",
             xlabel="shaft angle from the first sample (°)", ylabel="acceleration (m/s²)", xlim=(0, 360),
             xticks=np.arange(0, 361, 60))
    return fig
