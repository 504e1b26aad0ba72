"""Machines unlike the paper's rig, built with rubdx's simulator, for testing ``rubdx adapt``.

Each machine is one rig: its blade count, speeds, sampling rate, record length, casing, masses,
critical speed and transfer path are fixed (the randomisation of those keys narrowed to the
machine's value), while what varies from record to record on a real machine still varies (phases,
tip errors, friction, contact stiffness, speed wander, noise). ``make_machine`` writes a folder of
healthy recordings (``.npy`` and a metadata CSV, as an acquisition system would) and a labelled
test DATASET of the same machine (another seed). Used by tests/test_adapt.py and
benchmarks/bench_adapt.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rubdx.commands.cli import compose
from rubdx.commands.generate import generate
from rubdx.dataset import Dataset

# randomised keys that belong to the machine, not to the record: fixed per machine
MACHINE_KEYS = ("casing_mode_hz", "casing_damping_ratio", "pedestal_stiffness_n_m", "sensor_gain",
                "background_mode_a_hz", "background_mode_b_hz", "background_damping_ratio", "mains_hz",
                "shaft_damping_ratio", "bearing_clearance_m", "bearing_cage_slip")


@dataclass(frozen=True)
class Machine:
    """One machine: record shape and the rig values that differ from conf/rig/paper_rig.yaml."""

    name: str
    n_blades: int
    speed_hz: tuple[float, float]
    fs_hz: float
    duration_s: float
    rig: dict = field(default_factory=dict)


MACHINES = {
    # a 20-blade fan, fast, heavy disk, stiff casing, a loud mounting position
    "fan20": Machine("fan20", 20, (40.0, 55.0), 25600.0, 0.5,
                     {"disk_mass_kg": 12.0, "casing_mode_hz": 6000.0, "sensor_gain": 3.0,
                      "pedestal_stiffness_n_m": 5.0e7, "block_half_width_deg": 5.0,
                      "background_mode_a_hz": 1200.0, "background_mode_b_hz": 5000.0, "mains_hz": 60.0}),
    # an 8-blade slow compressor stage: low critical, soft casing, long records, a quiet sensor
    "comp8": Machine("comp8", 8, (12.0, 18.0), 12800.0, 2.0,
                     {"shaft_stiffness_n_m": 6.0e4, "casing_mode_hz": 2200.0, "sensor_gain": 0.4,
                      "pedestal_stiffness_n_m": 1.3e7, "background_mode_a_hz": 450.0,
                      "background_mode_b_hz": 1800.0, "mains_hz": 50.0}),
    # a 24-blade blisk at high sampling rate, casing mode at 9 kHz
    "blisk24": Machine("blisk24", 24, (25.0, 35.0), 51200.0, 1.0,
                       {"casing_mode_hz": 9000.0, "sensor_gain": 1.8, "block_half_width_deg": 4.0,
                        "disk_mass_kg": 4.0, "background_mode_a_hz": 900.0, "background_mode_b_hz": 7000.0,
                        "mains_hz": 50.0}),
}
# held out of every choice made while building adapt (its figures were measured once, at the end)
HELD_OUT = {
    # a 16-blade ring at 55-70 Hz, far above its critical, 32.768 kHz, 0.75 s records
    "ring16": Machine("ring16", 16, (55.0, 70.0), 32768.0, 0.75,
                      {"shaft_stiffness_n_m": 2.5e5, "disk_mass_kg": 8.0, "casing_mode_hz": 4500.0,
                       "sensor_gain": 0.8, "pedestal_stiffness_n_m": 3.0e7, "block_half_width_deg": 6.0,
                       "background_mode_a_hz": 700.0, "background_mode_b_hz": 3500.0, "mains_hz": 50.0}),
}


def machine_config(m: Machine, out: Path, n_per_class: int, seed: int, workers: int = 2) -> dict:
    """The ``rubdx generate`` config of machine ``m``."""
    cfg = compose("generate", [f"out={out}", f"n_per_class={n_per_class}", f"seed={seed}", f"workers={workers}",
                               f"fs_hz={m.fs_hz}", f"duration_s={m.duration_s}", f"n_blades={m.n_blades}",
                               f"speed_hz=[{m.speed_hz[0]},{m.speed_hz[1]}]"])
    cfg["rig"] = {**cfg["rig"], **m.rig, "n_blades": m.n_blades}
    for key in MACHINE_KEYS:
        value = float(cfg["rig"][key])
        cfg["randomize"][key] = [value, value]
    return cfg


def make_machine(m: Machine, root: Path, n_healthy: int, n_test_per_class: int, seed: int = 100,
                 workers: int = 2) -> tuple[Path, Path]:
    """(folder of ``n_healthy`` healthy recordings with meta.csv, labelled test DATASET) of ``m``."""
    quiet = lambda _msg: None  # noqa: E731
    pool = generate(machine_config(m, root / f"{m.name}_healthy_pool", n_healthy, seed, workers), log=quiet)
    test = generate(machine_config(m, root / f"{m.name}_test", n_test_per_class, seed + 1, workers), log=quiet)
    data = Dataset(pool)
    healthy = root / f"{m.name}_healthy"
    healthy.mkdir(parents=True, exist_ok=True)
    rows = []
    for _, r in data.records[data.records["label"] == "normal"].head(n_healthy).iterrows():
        name = f"{r['record_id']}.npy"
        np.save(healthy / name, data.signal(r["record_id"]).astype(np.float64))
        rows.append({"file": name, "fs_hz": m.fs_hz, "speed_hz": r["speed_hz"], "n_blades": m.n_blades})
    pd.DataFrame(rows).to_csv(healthy / "meta.csv", index=False)
    return healthy, test
