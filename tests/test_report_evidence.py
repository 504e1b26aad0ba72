"""The report's answers beyond a label (issue 15): which blade slots ring, the evidence in full,
and a long recording's timeline."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import rubdx.commands.cli
from rubdx.datagen.rig import rig_params
from rubdx.datagen.simulate import simulate_rig
from rubdx.models.signatures import contact_flags, evidence, signatures
from rubdx.features.ring_slots import RING_ONSET_SD
from rubdx.report.blades import blade_slots, plot_blade_slots
from rubdx.report.figures import FigureSettings
from rubdx.report.page import TIMELINE_FILE

FS = 20480.0
N_BLADES = 12
LONG = (2, 5, 9)  # the blades made longer: only they reach the block
NO_CONTACT_M = 1e-3  # a clearance no orbit reaches
SEVERE_CLEARANCE_M = -60e-6  # tips interfere with the block at rest: contact in most passes


def _simulate(rig_cfg, seconds: float, seed: int, **overrides) -> np.ndarray:
    p = rig_params(rig_cfg, unbalance_grade_mm_s=0.4, **overrides)
    return simulate_rig([p], fs_hz=FS, duration_s=seconds, rngs=[np.random.default_rng(seed)]).acceleration_m_s2[0]


@pytest.fixture(scope="module")
def three_long_blades(rig_cfg) -> np.ndarray:
    """0.5 s at 35 Hz (17 revolutions): blades 2, 5, 9 of 12 are 40 um long, the rest 40 um short,
    20 um nominal clearance: the three touch every revolution, the others never."""
    tips = tuple(40e-6 if k in LONG else -40e-6 for k in range(N_BLADES))
    return _simulate(rig_cfg, 0.5, 0, tip_errors_m=tips, blade_clearance_m=20e-6).astype(np.float64)


def _expected_gaps() -> list[int]:
    """Blade k meets the block (theta = 0) at shaft angle -2 pi k / N: in the order of shaft angle the
    long blades come as 9, 5, 2, gaps of 4, 3 and 5 pitches (120, 90, 150 deg) around the revolution."""
    angles = sorted((-360.0 * k / N_BLADES) % 360.0 for k in LONG)
    return [int(round(g / 30.0)) for g in np.diff(angles + [angles[0] + 360.0])]


def _is_rotation(a: list[int], b: list[int]) -> bool:
    return len(a) == len(b) and any(a[i:] + a[:i] == b for i in range(len(a)))


def test_three_long_blades_ring_in_three_slots_at_their_pitches(three_long_blades, rig_cfg) -> None:
    b = blade_slots(three_long_blades, FS, 35.0, N_BLADES)
    assert b.judged and b.ringing.size == 3
    gaps_deg = np.diff(np.append(b.ringing_deg, b.ringing_deg[0] + 360.0))
    assert sorted(gaps_deg) == pytest.approx([90.0, 120.0, 150.0], abs=15.0)  # within half a slot
    # in the direction of rotation, not mirrored: the rotation of the gaps the rig's geometry gives
    assert _is_rotation(b.separations_pitches(), _expected_gaps()), (b.separations_pitches(), _expected_gaps())
    quiet = np.delete(b.slots.onset_sd, b.ringing)
    assert quiet.max() < RING_ONSET_SD < 2 * RING_ONSET_SD < b.slots.onset_sd[b.ringing].min()
    # the figure shows the same: 12 polar bars, the three ringing ones red, heights the onsets in noise sd
    polar = plot_blade_slots(b, FigureSettings()).axes[0]
    bars = polar.patches
    assert len(bars) == N_BLADES
    assert [bar.get_height() for bar in bars] == pytest.approx(list(b.slots.onset_sd))
    red = [i for i, bar in enumerate(bars) if bar.get_facecolor()[0] > 0.7 and bar.get_facecolor()[1] < 0.3]
    assert red == sorted(b.ringing.tolist())
    assert "3 of 12 slots ring" in polar.get_title()
    sig = b.signature()
    assert sig.present and sig.value == 3 and "3/12 slots" in sig.measured
    healthy = blade_slots(_simulate(rig_cfg, 0.5, 1, blade_clearance_m=NO_CONTACT_M).astype(np.float64),
                          FS, 35.0, N_BLADES)
    assert healthy.slots.onset_sd.max() < RING_ONSET_SD  # no burst: nothing rises out of the noise
    assert healthy.ringing.size == 0 and not healthy.signature().present


def test_a_severe_rub_under_the_drives_largest_wander_rings_its_blades(rig_cfg) -> None:
    """The generator's largest wander, 0.3 % at 0.5 Hz, moves a revolution by up to 0.95 ms: a kHz
    casing mode loses its phase from one revolution to the next (on seed 9 the band's own average
    rang 2.5 slots of the severe rubs' 9.7 blades), but each burst stays in its slot of the envelope: a rub on every
    blade rings at least 11 of the 12 slots, and a healthy rotor under the same wander none."""
    wander = {"speed_fluctuation_frac": 0.003, "speed_fluctuation_hz": 0.5}
    p = rig_params(rig_cfg, unbalance_grade_mm_s=0.4, blade_clearance_m=SEVERE_CLEARANCE_M, **wander)
    res = simulate_rig([p], fs_hz=FS, duration_s=1.0, rngs=[np.random.default_rng(3)])
    assert res.blades_in_contact[0] == N_BLADES
    b = blade_slots(res.acceleration_m_s2[0].astype(np.float64), FS, 35.0, N_BLADES)
    assert b.ringing.size >= N_BLADES - 1 and b.signature().present
    healthy = _simulate(rig_cfg, 1.0, 3, blade_clearance_m=NO_CONTACT_M, **wander)
    assert blade_slots(healthy.astype(np.float64), FS, 35.0, N_BLADES).ringing.size == 0


def test_signatures_judge_each_against_its_threshold_and_keep_the_short_text() -> None:
    rub = {"log_bpf_to_floor": np.log10(120.0), "sideband_count": 6.0, "ceps_shaft_r1": 9.04,
           "log_amp_1x": -1.0, "log_amp_2x": -1.5, "log_amp_3x": -1.2, "tsa_sync_fraction": 0.31,
           "tsa_blades_above_tenth": 7 / 12, "tsa_slots_ringing": 4 / 12}  # the count is the one rule's
    assert evidence(rub, 12) == ("BPF 120x floor; 6 sidebands over floor; rahmonic 9.0 sd; 2X/1X 0.32; "
                                 "sync 31%; 4/12 slots ring; 1X 0.1 m/s^2")
    present = {s.name: s.present for s in signatures(rub, 12)}
    assert present["BPF line over the local floor"] and present["3X/1X"] and present["2X/1X"]
    assert present["1X level"] is None  # absolute levels: no baseline to judge 1X against
    healthy = {"log_bpf_to_floor": np.log10(2.2), "sideband_count": 1.0, "ceps_shaft_r1": 2.5,
               "log_amp_1x_re_healthy_1x": np.log10(1.4), "log_amp_2x_re_healthy_1x": np.log10(1.4e-3),
               "log_amp_3x_re_healthy_1x": np.log10(1e-3), "tsa_sync_fraction": 0.004, "tsa_blades_above_tenth": 0.75,
               "tsa_slots_ringing": 0.0}
    items = signatures(healthy, 12)
    assert not any(s.present for s in items)
    assert evidence(healthy, 12) == ("BPF 2.2x floor; 1 sideband over floor; rahmonic 2.5 sd; 2X/1X 0.001; "
                                     "sync 0%; 0/12 slots ring; 1X 1.4x healthy")  # none stands out of the noise
    for v, text in ((4.83, "BPF 4.8x floor"), (4.97, "BPF 4.9x floor"), (5.0, "BPF 5.0x floor")):
        assert evidence({"log_bpf_to_floor": np.log10(v)}, 12) == text  # under the 5x threshold: never "5.0x"
    one_x = [s for s in items if s.name == "1X over the healthy baseline"][0]
    assert one_x.value == pytest.approx(1.4) and one_x.threshold == ">= 2.5x"  # G2.5 / the reference G1


def test_a_healthy_label_under_the_signatures_of_contact_is_flagged() -> None:
    """contact_flags: a normal or unbalance label with the BPF line over 5x its floor and 2 or more
    slots ringing is flagged (a level a unit off); one signature short, or a rub label, is not."""
    contact = {"log_bpf_to_floor": np.log10(12.0), "tsa_slots_ringing": 3 / 12}
    for label in ("normal", "unbalance"):
        (flag,) = contact_flags(contact, 12, label)
        assert f"read {label}" in flag and "BPF 12x floor, 3/12 slots ring" in flag and "scale=" in flag
    assert contact_flags(contact, 12, "light_rub") == [] and contact_flags(contact, 12, "severe_rub") == []
    assert contact_flags({**contact, "log_bpf_to_floor": np.log10(4.97)}, 12, "normal") == []
    assert contact_flags({**contact, "tsa_slots_ringing": 1 / 12}, 12, "normal") == []
    assert contact_flags({"log_bpf_to_floor": np.log10(12.0)}, 12, "normal") == []  # no ring count read
    assert "a level a unit off reads a rub as healthy: check scale=)" in contact_flags(contact, 12, "normal")[0]
    (part,) = contact_flags(contact, 12, "normal", (1, 2))  # its last window rubs: a rub in part, first
    assert part.endswith("(1 of its 2 windows read a rub, too few in a row to relabel it: a rub in part of it, "
                         "windows=true shows where; or a level a unit off: check scale=)")


# --- through the report, with a trained model --------------------------------------------------

@pytest.fixture(scope="module")
def model(logreg_model) -> tuple[str, str]:
    return logreg_model


def _report(tmp_path: Path, x: np.ndarray, model: tuple[str, str], name: str) -> str:
    from rubdx.commands.report import report

    rec = tmp_path / f"{name}.npy"
    np.save(rec, x.astype(np.float32))
    out = tmp_path / name
    index = report(rubdx.commands.cli.compose("report", [
        f"input={rec}", f"fs_hz={FS}", "speed_hz=35.0", f"model={model[0]}", f"tracking_uri={model[1]}",
        f"out={out}"]))
    return index.read_text()


def _evidence_row(page: str, name: str) -> list[str]:
    m = re.search(rf"<tr class=\"(present|absent)\"><th>{re.escape(name)}</th><td>([^<]*)</td><td>[^<]*</td>"
                  rf"<td>([^<]*)</td>", page)
    assert m, f"no evidence row {name!r}"
    return [m.group(1), m.group(2), m.group(3)]


def test_report_names_the_three_ringing_slots_in_its_evidence(three_long_blades, model, tmp_path) -> None:
    page = _report(tmp_path, three_long_blades, model, "three")
    assert "<h2>Evidence</h2>" in page and TIMELINE_FILE not in page  # one window: no timeline
    verdict, measured, beyond = _evidence_row(page, "blade slots ringing (envelope of the whole recording)")
    assert verdict == "present" and beyond == "yes" and measured.startswith("3/12 slots at ")
    gaps = [int(g) for g in re.search(r"gaps \[([0-9, ]+)\] pitches", measured).group(1).split(",")]
    assert _is_rotation(gaps, _expected_gaps())
    assert _evidence_row(page, "BPF line over the local floor")[0] == "present"
    short = re.search(r"evidence</code> column of rubdx predict\): <code>([^<]*)</code>", page).group(1)
    assert short.startswith("BPF ") and "rahmonic" in short
    assert 'alt="blades.png"' in page


RUB_SIGNATURE_PREFIXES = ("ceps_", "tsa_", "env_", "sideband", "log_bpf", "log_amp_bpf", "kurtosis", "crest")


def test_the_baselines_reading_leans_on_the_rub_signatures(three_long_blades, model, tmp_path) -> None:
    """The report's "What weighed most" ranks the features by occlusion to the training median: on
    three rubbing blades (a contact fraction of 3/12: a light rub, which the model reads where its
    classifier alone reads severe, models.rub_split) the features weigh the rub against normal
    and unbalance; of the eight heaviest at least three are rub signatures (cepstrum, TSA,
    envelope, BPF, impulsiveness) and every one of them pushes towards the rub label; a feature
    whose training median is this recording's own value weighs exactly nothing."""
    from dataclasses import replace

    from rubdx.classes import CLASSES
    from rubdx.models.explain import FEATURE_REFERENCE, feature_contributions, window_frame
    from rubdx.models.loading import load_model

    page = _report(tmp_path, three_long_blades, model, "weights")
    assert "<h2>What weighed most</h2>" in page and 'alt="weights.png"' not in page  # a table, no CNN figure
    rows = re.findall(r"<tr><th>([a-z0-9_]+)</th><td>[^<]*</td><td>[^<]*</td><td>([+-][0-9.]+)</td>"
                      r"<td>(towards|away from) ([a-z_]+)</td></tr>", page)
    assert len(rows) == 8
    weights = [abs(float(r[1])) for r in rows]
    assert weights == sorted(weights, reverse=True)
    label = rows[0][3]
    assert label == "light_rub"
    signatures = [r for r in rows if r[0].startswith(RUB_SIGNATURE_PREFIXES)]
    assert len(signatures) >= 3 and all(d == "towards" and float(w) > 0 for _, w, d, _ in signatures), rows

    loaded = load_model(*model)
    frame = window_frame(three_long_blades[None, :], FS, 35.0, N_BLADES)
    features, last = loaded.severity_steps()
    assert last.rub_split is not None
    assert np.argmax(last.predict_proba(features.transform(frame))[0]) == CLASSES.index("severe_rub")
    items = feature_contributions(loaded, frame, CLASSES.index(label))
    top = items[0]
    at_home = replace(loaded, metadata={**loaded.metadata, FEATURE_REFERENCE: {
        **loaded.metadata[FEATURE_REFERENCE], top.name: top.value}})
    again = {c.name: c.weight for c in feature_contributions(at_home, frame, CLASSES.index(label))}
    assert again[top.name] == 0.0
    assert again[items[1].name] == pytest.approx(items[1].weight)  # the others are weighed as before


def test_a_long_recording_shows_the_rub_starting_halfway(rig_cfg, model, tmp_path) -> None:
    """3 s of a healthy rotor, then 3 s of the same rotor with the tips into the block: six windows
    of the model's 1 s, the label and severity switch at the junction (3 s)."""
    healthy = _simulate(rig_cfg, 3.0, 2, blade_clearance_m=NO_CONTACT_M)
    severe = _simulate(rig_cfg, 3.0, 3, blade_clearance_m=SEVERE_CLEARANCE_M)
    page = _report(tmp_path, np.concatenate([healthy, severe]), model, "long")
    assert f'alt="{TIMELINE_FILE}"' in page
    rows = re.findall(r"<tr><td>([0-9.e+-]+)</td><td>([a-z_]+)</td><td>([0-9.]+)</td><td>([0-9.e+-]+|nan)</td>", page)
    assert [float(r[0]) for r in rows] == pytest.approx([0, 1, 2, 3, 4, 5])
    labels = [r[1] for r in rows]
    assert all(lab in ("normal", "unbalance") for lab in labels[:3]), labels
    assert all(lab in ("light_rub", "severe_rub") for lab in labels[3:]), labels
    fraction = [float(r[3]) for r in rows]
    assert fraction[:3] == [0.0, 0.0, 0.0] and min(fraction[3:]) > 0.3, fraction
    assert "the first read as a rub starts at 3 s" in page
    assert "The windows disagree (" in page  # three healthy windows against three rubbing ones
    # ... and the recording is read from its rubbing windows, not outvoted by the healthy ones
    assert re.search(r"<th>predicted class</th><td>(light_rub|severe_rub) \(6 window", page), page
