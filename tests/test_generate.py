"""`rubdx generate`: contract layout, labels, determinism across executors, resume after SIGKILL."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rubdx.commands.generate import generate
from rubdx.classes import CLASSES, label_of
from rubdx.commands.cli import compose
from rubdx.dataset import Dataset

RUBDX = [sys.executable, "-m", "rubdx"]
TINY = ["n_per_class=2", "duration_s=0.25", "records_per_part=2", "seed=11"]
CONTRACT_COLUMNS = ["record_id", "part", "row", "label", "label_id", "fs_hz", "speed_hz", "n_blades",
                    "duration_s", "unbalance_grade_mm_s", "contact_fraction", "peak_contact_force_n", "seed",
                    "n_revolutions", "blades_in_contact", "max_interference_m", "rub_work_j_per_rev"]


def _gen(out: Path, *extra: str) -> Path:
    return generate(compose("generate", [f"out={out}", *TINY, *extra]), log=lambda _: None)


def _dataset_bytes(root: Path) -> dict[str, bytes]:
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name != "manifest.json")
    return {str(p.relative_to(root)): p.read_bytes() for p in files}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    return _gen(tmp_path_factory.mktemp("gen") / "ref")


def test_dataset_has_the_contract_files_columns_and_balanced_classes(reference: Path) -> None:
    manifest = json.loads((reference / "manifest.json").read_text())
    for key in ("format_version", "rubdx_version", "created", "config", "seed", "class_counts", "fs_hz",
                "n_samples", "parts", "complete"):
        assert key in manifest, key
    assert manifest["complete"] and manifest["n_samples"] == 5120 and manifest["fs_hz"] == 20480.0
    assert manifest["class_counts"] == {c: 2 for c in CLASSES}
    assert sorted(manifest["parts"]) == [f"part-{k:05d}" for k in range(4)]
    data = Dataset(reference)
    rec = data.records
    assert set(CONTRACT_COLUMNS) <= set(rec.columns)
    assert rec["record_id"].is_unique
    # every drawn physical parameter is a column with its unit in the name
    for col in ("friction_coefficient", "contact_stiffness_n_m", "casing_mode_hz", "bearing_clearance_m",
                "sensor_noise_rms_m_s2", "sensor_gain", "blade_clearance_m", "tip_errors_m"):
        assert col in rec.columns, col
    assert rec["friction_coefficient"].nunique() == len(rec)
    for part in range(4):
        arr = np.load(reference / "signals" / f"part-{part:05d}.npy", allow_pickle=False)
        assert arr.dtype == np.float32 and arr.shape == (2, 5120)
    sig = data.signals()
    assert np.isfinite(sig).all() and (sig.std(axis=1) > 0).all()


def test_every_label_follows_contact_and_unbalance_grade(reference: Path) -> None:
    rec = Dataset(reference).records
    for _, r in rec.iterrows():
        assert r["label"] == label_of(r["contact_fraction"], r["unbalance_grade_mm_s"])
        assert r["label_id"] == CLASSES.index(r["label"])
        assert r["contact_fraction"] == pytest.approx(r["n_contact_passes"] / r["n_passes"])
        assert not 2.5 < r["unbalance_grade_mm_s"] < 6.3
        assert r["unbalance_grade_mm_s"] <= 40.0
        # passes are counted over the whole revolutions only (docs/contract.md)
        assert r["n_revolutions"] == int(np.floor(r["speed_hz"] * r["duration_s"] + 1e-9))
        assert r["n_passes"] == r["n_blades"] * r["n_revolutions"]
        assert 0 <= r["blades_in_contact"] <= r["n_blades"]
        assert (r["blades_in_contact"] > 0) == (r["contact_fraction"] > 0)
        assert r["max_interference_m"] <= 1e-4  # interference_cap_m
        assert r["bearing_min_loaded_balls"] > 0  # never a rattling bearing
        assert r["bearing_clearance_m"] < 0  # preloaded
    no_contact = rec[rec["label"].isin(["normal", "unbalance"])]
    assert (no_contact["peak_contact_force_n"] == 0).all()
    assert (no_contact["rub_work_j_per_rev"] == 0).all() and (no_contact["max_interference_m"] == 0).all()
    assert (rec.loc[rec["label"] == "severe_rub", "contact_fraction"] > 0.5).all()


def test_two_workers_give_the_same_bytes(reference: Path, tmp_path: Path) -> None:
    other = _gen(tmp_path / "w2", "workers=2")
    assert _dataset_bytes(other) == _dataset_bytes(reference)


def test_dask_local_cluster_gives_the_same_bytes(reference: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    other = _gen(tmp_path / "dask", "executor=dask", "workers=2")
    assert _dataset_bytes(other) == _dataset_bytes(reference)


def test_record_ids_are_stable_and_seed_dependent(reference: Path, tmp_path: Path) -> None:
    again = Dataset(_gen(tmp_path / "again")).records
    assert list(again["record_id"]) == list(Dataset(reference).records["record_id"])
    other = Dataset(generate(compose("generate", [f"out={tmp_path / 's12'}", "n_per_class=2",
                                                  "duration_s=0.25", "records_per_part=2", "seed=12"]),
                             log=lambda _: None)).records
    assert not set(other["record_id"]) & set(again["record_id"])


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    args = ["n_per_class=3", "duration_s=0.25", "records_per_part=1", "seed=5"]
    whole = generate(compose("generate", [f"out={tmp_path / 'whole'}", *args]), log=lambda _: None)
    out = tmp_path / "killed"
    cmd = [*RUBDX, "generate", f"out={out}", *args, f"hydra.run.dir={tmp_path / 'h1'}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    manifest = out / "manifest.json"
    while time.monotonic() < deadline:
        if manifest.is_file():
            try:
                if len(json.loads(manifest.read_text())["parts"]) >= 3:
                    break
            except (json.JSONDecodeError, KeyError):
                pass  # never happens with atomic writes; tolerate and retry
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    state = json.loads(manifest.read_text())
    assert not state["complete"] and 3 <= len(state["parts"]) < 12
    resumed = subprocess.run([*RUBDX, "generate", f"out={out}", *args, f"hydra.run.dir={tmp_path / 'h2'}"],
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stdout
    assert _dataset_bytes(out) == _dataset_bytes(whole)
    again = subprocess.run([*RUBDX, "generate", f"out={out}", *args, f"hydra.run.dir={tmp_path / 'h3'}"],
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "nothing to do" in again.stdout


@pytest.mark.parametrize("override, message", [
    ("rig.disk_mass_kg=-1", "disk_mass_kg"),
    ("speed_hz=[40,30]", "empty range"),
    ("randomize.friction_coefficient=[0.1,nan]", "randomize.friction_coefficient"),
    ("+randomize.blade_count=[1,2]", "randomize.blade_count"),
    ("classes.unbalance.unbalance_grade_mm_s=[3,40]", "classes.unbalance.unbalance_grade_mm_s"),
    ("n_per_class=0", "n_per_class"),
    ("rub_visibility_min=-1", "rub_visibility_min"),
    # a rig value that cannot apply to a dataset is refused, naming the key that does
    ("rig.speed_hz=40", "rig.speed_hz: does not apply to a dataset: "),
    ("rig.n_blades=9", "give n_blades=9"),
    ("rig.friction_coefficient=0.2", "give randomize.friction_coefficient=0.2"),
    ("rig.unbalance_grade_mm_s=10", "rig.unbalance_grade_mm_s: does not apply to a dataset"),
])
def test_bad_configs_fail_before_any_simulation(tmp_path: Path, override: str, message: str) -> None:
    out = tmp_path / "bad"
    res = subprocess.run([*RUBDX, "generate", f"out={out}", override, f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr
    assert not out.exists()


def test_unknown_top_level_key_is_usage_error(tmp_path: Path) -> None:
    res = subprocess.run([*RUBDX, "generate", f"out={tmp_path / 'x'}", "n_per_klass=3",
                          f"hydra.run.dir={tmp_path / 'h'}"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "n_per_klass" in res.stderr


def test_a_misspelt_config_group_option_names_the_options(tmp_path: Path) -> None:
    res = subprocess.run([*RUBDX, "generate", f"out={tmp_path / 'x'}", "dataset=paper_rigg",
                          f"hydra.run.dir={tmp_path / 'h'}"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "dataset=paper_rigg: no such dataset config; one of paper_rig | smoke" in res.stderr, res.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("override, message", [
    ("out=data/<name>", "out=data/<name>: holds a placeholder (<...>): put the real value there"),
    ("out=data/a(b)", "goes in quotes inside the shell's: \"out='data/a(b)'\""),
])
def test_an_override_hydra_cannot_read_is_named_with_what_to_do(tmp_path: Path, override: str, message: str) -> None:
    """A README placeholder left in, or a character hydra's grammar reserves: the override named and
    the fix said, not the grammar's LexerNoViableAltException."""
    res = subprocess.run([*RUBDX, "generate", override, "n_per_class=1", f"hydra.run.dir={tmp_path / 'h'}"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 2
    assert message in res.stderr, res.stderr
    assert "Exception" not in res.stderr and not (tmp_path / "data").exists()


def test_a_different_config_on_an_existing_dataset_is_refused(reference: Path, tmp_path: Path) -> None:
    res = subprocess.run([*RUBDX, "generate", f"out={reference}", *TINY, "fs_hz=25600",
                          f"hydra.run.dir={tmp_path / 'h'}"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "fs_hz" in res.stderr


def test_multirun_sweep_writes_one_dataset_per_value(tmp_path: Path) -> None:
    res = subprocess.run([*RUBDX, "generate", "-m", "n_blades=9,16", f"out={tmp_path}/blades_${{n_blades}}",
                          "n_per_class=1", "duration_s=0.25", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    for n in (9, 16):
        rec = pd.read_parquet(tmp_path / f"blades_{n}" / "records.parquet")
        assert (rec["n_blades"] == n).all() and len(rec) == 4
        assert (rec["n_passes"] == n * np.floor(rec["speed_hz"] * 0.25 + 1e-9)).all()


def test_the_manifest_records_only_the_rig_values_that_applied(reference: Path, tmp_path: Path) -> None:
    """issue 16, item 11: a dataset takes speed_hz and n_blades from the top level; the rig preset's
    own (and the rig values drawn per record) are not in manifest.json, and a rig without them
    makes the same dataset, byte for byte, with the same config hash."""
    manifest = json.loads((reference / "manifest.json").read_text())
    rig, cfg = manifest["config"]["rig"], manifest["config"]
    assert cfg["speed_hz"] == [20.0, 50.0] and cfg["n_blades"] == 12
    for key in ("speed_hz", "n_blades", "unbalance_grade_mm_s", "blade_clearance_m", "tip_seed", *cfg["randomize"]):
        assert key not in rig, key
    assert rig["disk_mass_kg"] == 6.0 and rig["casing_mass_kg"] == 2.0  # what applied is kept
    bare = _gen(tmp_path / "bare", "~rig.speed_hz", "~rig.n_blades")
    assert _dataset_bytes(bare) == _dataset_bytes(reference)
    assert json.loads((bare / "manifest.json").read_text())["config_sha256"] == manifest["config_sha256"]


def test_a_low_sampling_rate_keeps_the_rigs_integration_step(reference: Path, tmp_path: Path) -> None:
    """The RK4 step is the rig's, not the output rate's (conf/generate.yaml integration_rate_hz): at
    10.24 kHz the factor is 8, the 81920 Hz of 20.48 kHz x 4, where 4 steps 24 us, past the
    stability bound of the rig's ~9 kHz mode (``rubdx generate fs_hz=10240`` stopped there). The
    same records written at half the rate are the same motion: every record's 1X line agrees."""
    from rubdx.datagen.generate import GenerateSpec
    from rubdx.datagen.simulate import integration_factor
    from rubdx.features.extract import line_amplitude
    from rubdx.features.spectral import hann_spectrum
    import scipy.fft as sfft

    assert GenerateSpec.from_config(compose("generate", [f"out={tmp_path}", "fs_hz=10240"])).oversample == 8
    assert GenerateSpec.from_config(compose("generate", [f"out={tmp_path}", "fs_hz=12800"])).oversample == 7
    assert GenerateSpec.from_config(compose("generate", [f"out={tmp_path}", "fs_hz=51200"])).oversample == 4
    assert integration_factor(20480.0, 4, 81920.0) == 4 and integration_factor(10240.0, 4, 0.0) == 4
    low = Dataset(_gen(tmp_path / "low", "fs_hz=10240"))
    high = Dataset(reference)
    assert list(low.records["record_id"]) == list(high.records["record_id"])
    assert list(low.records["label"]) == list(high.records["label"])

    def one_x(data: Dataset) -> np.ndarray:
        x = data.signals().astype(np.float64)
        x -= x.mean(axis=1, keepdims=True)
        spec = hann_spectrum(sfft.rfft(x, axis=1), x.shape[1])
        f = data.records["speed_hz"].to_numpy(float)
        return line_amplitude(spec, data.fs_hz / x.shape[1], f, 0.02 * f)[0]

    # 3 %, and 2 mm/s^2 for the records whose 1X is down at the background (0.25 s: 6-12 revolutions,
    # the sensor noise and background drawn anew for the other number of samples)
    np.testing.assert_allclose(one_x(low), one_x(high), rtol=0.03, atol=2e-3)
