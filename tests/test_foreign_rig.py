"""benchmarks/foreign_rig.py: an independent rig model's recordings follow the contract's classes and
layout, and its physics (receptance 1X, rub BPF and sidebands, anti-alias filter, quantisation)."""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from rubdx.classes import CLASSES, label_of
from rubdx.dataset import Dataset, file_sha256
from rubdx.recordings import read_meta_recording, read_metadata, read_recording
from tests.benchmark_modules import benchmark_module

fr = benchmark_module("foreign_rig")

MACHINES = sorted(fr.FOREIGN_MACHINES)
CONTRACT_COLUMNS = ["record_id", "part", "row", "label", "label_id", "fs_hz", "speed_hz", "n_blades", "duration_s",
                    "unbalance_grade_mm_s", "contact_fraction", "peak_contact_force_n", "seed", "n_revolutions",
                    "blades_in_contact", "max_interference_m", "rub_work_j_per_rev"]


def quiet(name: str, **changes) -> fr.ForeignMachine:
    """The machine without random orbit, speed wander and mains pickup (a steady, clean rig)."""
    return dataclasses.replace(fr.FOREIGN_MACHINES[name], orbit_noise_rms_m=(0.0, 0.0), speed_jitter_max=0.0,
                               mains_m_s2=0.0, **changes)


def line(sig: np.ndarray, fs: float, f: float) -> float:
    """Amplitude (m/s^2) of the sinusoid at exactly f: Hann-windowed Fourier sum (no bin scalloping,
    sidelobes of the other lines falling as 1/df^3)."""
    w = np.hanning(sig.size)
    return float(2 * abs(np.sum(w * sig * np.exp(-2j * np.pi * f * np.arange(sig.size) / fs))) / w.sum())


@pytest.fixture(scope="module")
def datasets(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("foreign")
    return {name: fr.write_dataset(fr.FOREIGN_MACHINES[name], root / name, n_per_class=2, seed=11) for name in MACHINES}


@pytest.mark.parametrize("name", MACHINES)
def test_dataset_opens_with_rubdx_in_the_contract_layout(datasets, name):
    machine, out = fr.FOREIGN_MACHINES[name], datasets[name]
    ds = Dataset(out)
    n = fr.n_samples(machine)
    assert ds.frame().shape == (8, 4) and list(ds.frame().columns) == ["signal", "fs_hz", "speed_hz", "n_blades"]
    assert ds.signals().dtype == np.float32 and ds.signals().shape == (8, n)
    assert np.load(out / "signals" / "part-00000.npy", allow_pickle=False).shape == (8, n)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["format_version"] == 1 and manifest["complete"] is True
    assert manifest["fs_hz"] == machine.fs_hz and manifest["n_samples"] == n and manifest["seed"] == 11
    assert manifest["class_counts"] == {c: 2 for c in CLASSES}
    assert manifest["records_sha256"] == file_sha256(out / "records.parquet")
    rec = ds.records
    assert set(CONTRACT_COLUMNS) <= set(rec.columns)
    assert rec["record_id"].tolist() == [f"{name}-11-{i:05d}" for i in range(8)]
    assert (rec["part"] == 0).all() and rec["row"].tolist() == list(range(8))
    assert all(c.endswith(("_m", "_hz", "_kg", "_n_m", "_n_s_m", "_s", "_m_s", "_m_s2", "_rad", "_n_m1_5"))
               for c in rec.columns if c.startswith(("tip_error", "clearance", "orbit", "contact_", "pedestal_"))
               and c != "contact_fraction")
    assert np.allclose(ds.signal(rec["record_id"][5]), ds.signals()[5])


@pytest.mark.parametrize("name", MACHINES)
def test_labels_recount_from_the_written_rows(datasets, name):
    rec = Dataset(datasets[name]).records
    N = fr.FOREIGN_MACHINES[name].n_blades
    for r in rec.itertuples():
        assert label_of(r.contact_fraction, r.unbalance_grade_mm_s) == r.label
        assert r.n_revolutions == math.floor(r.speed_hz * r.duration_s)
        passes = r.contact_fraction * N * r.n_revolutions
        assert abs(passes - round(passes)) < 1e-9  # a whole number of the N R passes
        assert abs(r.eccentricity_m * 2 * math.pi * r.speed_hz * 1e3 - r.unbalance_grade_mm_s) < 1e-9  # G = e W
        rub = r.label in ("light_rub", "severe_rub")
        assert (r.blades_in_contact >= 1) == rub and (r.peak_contact_force_n > 0) == rub
        assert (r.max_interference_m > 0) == rub and (r.rub_work_j_per_rev > 0) == rub
        assert r.blades_in_contact <= min(N, round(passes))
        if r.label == "normal":
            assert r.contact_fraction == 0 and 0.4 <= r.unbalance_grade_mm_s <= 2.5
        elif r.label == "unbalance":
            assert r.contact_fraction == 0 and 6.3 <= r.unbalance_grade_mm_s <= 40
        elif r.label == "light_rub":
            assert 0 < r.contact_fraction <= 0.5 and r.unbalance_grade_mm_s <= 40
        else:
            assert r.contact_fraction > 0.5 and r.unbalance_grade_mm_s <= 40


@pytest.mark.parametrize("name", MACHINES)
@pytest.mark.parametrize("label", ["light_rub", "severe_rub"])
def test_steady_rub_touches_the_same_blades_every_revolution(name, label):
    machine = quiet(name)
    _, row = fr.simulate(machine, label, np.random.default_rng(3))
    assert row["contact_fraction"] == row["blades_in_contact"] / machine.n_blades


@pytest.mark.parametrize("name", MACHINES)
@pytest.mark.parametrize("label", CLASSES)
def test_contact_is_counted_from_the_force_over_whole_revolutions(name, label):
    """A counted pass is contact when the rub force is positive at any instant of it; the friction
    work per revolution is mu * tip speed * the force's impulse over those passes / R."""
    machine = fr.FOREIGN_MACHINES[name]
    _, row, parts = fr.simulate(machine, label, np.random.default_rng(21), return_parts=True)
    t, force, tau = parts["t"], parts["force"], parts["tau"]
    assert parts["t_pass"].size == machine.n_blades * row["n_revolutions"]
    assert parts["t_pass"].min() >= 0 and parts["t_pass"].max() < row["duration_s"]
    lo = np.searchsorted(t, parts["t_pass"] - tau / 2)
    hi = np.searchsorted(t, parts["t_pass"] + tau / 2, side="right")
    touched = np.array([force[a:b].max(initial=0.0) > 0 for a, b in zip(lo, hi)])
    assert touched.sum() / touched.size == row["contact_fraction"]
    impulse = sum(force[a:b].sum() for a, b in zip(lo, hi)) / (fr.OVERSAMPLE * machine.fs_hz)
    work = row["friction_coefficient"] * row["tip_speed_m_s"] * impulse / row["n_revolutions"]
    assert work == pytest.approx(row["rub_work_j_per_rev"], rel=1e-9, abs=1e-15)
    if label in ("normal", "unbalance"):
        assert not force.any()  # no contact anywhere in the record, not only in the counted passes


@pytest.mark.parametrize("name", MACHINES)
@pytest.mark.parametrize("label", ["normal", "unbalance"])
def test_healthy_1x_line_follows_the_rotor_and_pedestal_receptance(name, label):
    """1X at speed_hz, amplitude = sensitivity * |-W^2 (k_x + i W c) X / (K_p - M_p W^2 + i W C_p)|,
    X = m e W^2 / (k_x - m W^2 + i W c) (Jeffcott rotor on a 1-DOF pedestal), within 10 %."""
    machine = quiet(name)
    sig, r = fr.simulate(machine, label, np.random.default_rng(5))
    fs, f = machine.fs_hz, r["speed_hz"]
    W, m = 2 * math.pi * f, r["rotor_mass_kg"]
    kx, c = r["support_stiffness_x_n_m"], r["rotor_damping_n_s_m"]
    X = m * r["eccentricity_m"] * W ** 2 / (kx - m * W ** 2 + 1j * W * c)
    ped = r["pedestal_stiffness_n_m"] - r["pedestal_mass_kg"] * W ** 2 + 1j * W * r["pedestal_damping_n_s_m"]
    expected = r["sensitivity_ratio"] * abs(W ** 2 * (kx + 1j * W * c) * X / ped)
    assert line(sig, fs, f) == pytest.approx(expected, rel=0.10)
    spec = np.abs(np.fft.rfft(sig * np.hanning(sig.size)))
    freqs = np.fft.rfftfreq(sig.size, 1 / fs)
    band = (freqs > 0.5 * f) & (freqs < 1.5 * f)
    assert abs(freqs[band][np.argmax(spec[band])] - f) <= fs / sig.size  # within a bin


@pytest.mark.parametrize("name", MACHINES)
def test_rub_raises_bpf_and_its_shaft_sidebands(name):
    """Paper Sec. 4.2: impacts at N f_r, amplitude-modulated by the 1X orbit into N f_r +- f_r.
    Against a healthy record at the same speed: with the aero tone off, the BPF line and both
    sidebands; with it on (it sits on N f_r in every class), the sidebands."""
    f = float(np.mean(fr.FOREIGN_MACHINES[name].speed_range_hz))
    N = fr.FOREIGN_MACHINES[name].n_blades
    for aero in (None, 0.0):
        changes = {"speed_range_hz": (f, f)} if aero is None else {"speed_range_hz": (f, f), "aero_bpf_m_s2": aero}
        machine = dataclasses.replace(fr.FOREIGN_MACHINES[name], **changes)
        healthy, _ = fr.simulate(machine, "normal", np.random.default_rng(1))
        rub, row = fr.simulate(machine, "severe_rub", np.random.default_rng(2))
        assert row["speed_hz"] == f
        orders = (N - 1, N + 1) if aero is None else (N - 1, N, N + 1)
        for k in orders:
            assert line(rub, machine.fs_hz, k * f) > 5 * line(healthy, machine.fs_hz, k * f), (aero, k)


@pytest.mark.parametrize("fs", sorted({m.fs_hz for m in fr.FOREIGN_MACHINES.values()}))
def test_anti_alias_filter_before_decimation(fs):
    sos = fr.anti_alias_sos(fs)
    freqs, h = signal.sosfreqz(sos, worN=1 << 16, fs=fr.OVERSAMPLE * fs)
    gain_db = 20 * np.log10(np.maximum(np.abs(h), 1e-300))
    assert gain_db[freqs >= 0.5 * fs].max() < -60  # nothing above the new Nyquist survives to alias
    assert np.abs(gain_db[freqs <= 0.4 * fs]).max() < 0.15  # flat passband (0.1 dB ripple)
    machine = next(m for m in fr.FOREIGN_MACHINES.values() if m.fs_hz == fs)
    t = np.arange(fr.OVERSAMPLE * 8192) / (fr.OVERSAMPLE * fs)
    for f_tone, lo, hi in ((0.7 * fs, 0.0, 1e-3), (0.1 * fs, 0.98, 1.02)):
        out, _ = fr.sensor_chain(np.sin(2 * np.pi * f_tone * t), machine, n_pre=fr.OVERSAMPLE * 2048)
        assert lo <= math.sqrt(2) * out.std() <= hi, f_tone


def test_output_is_24_bit_quantised_and_in_range():
    machine = fr.FOREIGN_MACHINES["hp_stage_30"]
    sig, row = fr.simulate(machine, "light_rub", np.random.default_rng(8))
    step = 2 * machine.full_scale_m_s2 / 2 ** 24
    codes = sig / step
    assert np.allclose(codes, np.round(codes), atol=1e-6) and np.abs(sig).max() <= machine.full_scale_m_s2
    assert sig.dtype == np.float64 and sig.size == fr.n_samples(machine) and row["clipped_samples"] == 0


@pytest.mark.parametrize("name", MACHINES)
def test_rub_lines_reach_the_sensor_through_the_casing_modes(name):
    """A steady rub on a clean rig (no random orbit, background, aero, mains or sensor noise): each
    line k f_r of the signal near a casing mode and at BPF equals sensitivity * |FRF| * the force's
    line, FRF = casing modes sum_i g_i s^2 / (m_i (s^2 + 2 zeta_i w_i s + w_i^2)) + pedestal
    -w^2 / (K_p - M_p w^2 + i w C_p) times the net rub force on it, -M w^2 / (k_x - M w^2 + i w c);
    within 3 % (the anti-alias filter's 0.1 dB ripple)."""
    machine = quiet(name, background_m_s2=0.0, aero_bpf_m_s2=0.0, sensor_noise_m_s2=0.0)
    sig, r, parts = fr.simulate(machine, "severe_rub", np.random.default_rng(4), return_parts=True)
    fs_hi, f_r = fr.OVERSAMPLE * machine.fs_hz, r["speed_hz"]
    n0 = int(np.searchsorted(parts["t"], 0.0))
    force = parts["force"][n0:n0 + fr.OVERSAMPLE * sig.size]
    harmonics = {machine.n_blades} | {round(cm.freq_hz / f_r) for cm in machine.casing_modes}
    for k in sorted(harmonics):
        f = k * f_r
        w, s = 2 * math.pi * f, 2j * math.pi * f
        rotor = -r["rotor_mass_kg"] * w * w / (r["support_stiffness_x_n_m"] - r["rotor_mass_kg"] * w * w
                                              + 1j * w * r["rotor_damping_n_s_m"])
        pedestal = -w * w / (r["pedestal_stiffness_n_m"] - r["pedestal_mass_kg"] * w * w
                             + 1j * w * r["pedestal_damping_n_s_m"])
        casing = sum((1 + (-1) ** i * fr.TANGENTIAL_SHARE * r["friction_coefficient"]) * s * s
                     / (cm.modal_mass_kg * (s * s + 2 * cm.damping_ratio * 2 * math.pi * cm.freq_hz * s
                                            + (2 * math.pi * cm.freq_hz) ** 2))
                     for i, cm in enumerate(machine.casing_modes))
        expected = r["sensitivity_ratio"] * abs(casing + pedestal * rotor) * line(force, fs_hi, f)
        assert line(sig, machine.fs_hz, f) == pytest.approx(expected, rel=0.03), k


def test_machines_are_unlike_the_paper_rig_and_physical():
    for m in fr.FOREIGN_MACHINES.values():
        assert m.n_blades != 12 and abs(m.critical_hz - 24.8) > 3
        for f in m.speed_range_hz:  # contact duration block arc / tip speed, 0.05-0.5 ms
            assert 0.05e-3 <= m.block_arc_m / (2 * math.pi * f * m.tip_radius_m) <= 0.5e-3
        assert m.speed_jitter_max < 0.002 and 2 <= len(m.casing_modes) <= 4
        assert m.speed_range_hz[0] * m.duration_s >= 8  # rubdx classifies records of >= 8 revolutions


def test_same_seed_same_bytes_and_records_do_not_depend_on_order(tmp_path):
    machine = fr.FOREIGN_MACHINES["fan_18"]
    a, b, c = (fr.write_dataset(machine, tmp_path / d, n_per_class=1, seed=s)
               for d, s in (("a", 4), ("b", 4), ("c", 5)))
    for rel in ("signals/part-00000.npy", "records.parquet"):
        assert (a / rel).read_bytes() == (b / rel).read_bytes()
    assert not np.array_equal(Dataset(a).signals(), Dataset(c).signals())
    sig, row = fr.simulate(machine, "light_rub", fr.record_rng(machine, 4, 2))  # record 2 alone
    assert np.array_equal(sig.astype(np.float32), Dataset(a).signals()[2])
    assert row["speed_hz"] == Dataset(a).records["speed_hz"][2]


def test_healthy_folder_reads_with_rubdx(tmp_path):
    machine = fr.FOREIGN_MACHINES["blower_14"]
    out = fr.write_healthy(machine, tmp_path / "healthy", n=2, seed=9)
    header = (out / "blower_14_000.csv").read_text().split("\n", 1)[0]
    assert header == "time_s,accel_m_s2" and pd.read_csv(out / "meta.csv").columns.tolist() == [
        "file", "fs_hz", "speed_hz", "n_blades"]
    meta = read_metadata(out / "meta.csv")
    assert len(meta) == 2
    for i, (path, row) in enumerate(sorted(meta.items())):
        rec = read_meta_recording(row)
        assert rec.fs_hz == machine.fs_hz and rec.samples.size == fr.n_samples(machine)
        assert read_recording(path).fs_hz == pytest.approx(machine.fs_hz, rel=1e-6)  # from its time column
        sig, truth = fr.simulate(machine, "normal", fr.record_rng(machine, 9, i, stream=1))
        assert row.n_blades == 14 and row.speed_hz == pytest.approx(truth["speed_hz"], rel=1e-8)
        assert np.allclose(rec.samples, sig, rtol=1e-8, atol=1e-9)


def test_cli_writes_the_dataset_and_the_healthy_folder(tmp_path, capsys):
    assert fr.main(["hp_stage_30", "--out", str(tmp_path), "--n-per-class", "1", "--seed", "2", "--healthy", "1"]) == 0
    assert Dataset(tmp_path / "hp_stage_30_test").records["label"].tolist() == list(CLASSES)
    assert (tmp_path / "hp_stage_30_healthy" / "meta.csv").is_file()
    assert "ms per record" in capsys.readouterr().out
