"""How often ``rubdx predict``'s check of a given speed flags a record: false alarms on records given
their own speed, hits on speeds given a few per cent off, clean and under white noise.

    .venv/bin/python benchmarks/speed_check.py DATASET [--off 0.05] [--snr-db -5] [--seed 0]

Each record of DATASET (its own ``speed_hz``, the simulator's mean shaft speed) is checked by
``rubdx.models.predict.check_given_speed`` in a 20-50 Hz training domain (the paper rig's draw,
conf/dataset/paper_rig.yaml), given its own speed and that speed times 1 +- ``--off``; clean and
with white noise at ``--snr-db`` (``datagen.sensor.add_noise_at_snr``, seeded). Prints the share
flagged per class.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rubdx.classes import CLASSES
from rubdx.dataset import Dataset
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.models.domain import TrainingDomain
from rubdx.models.prepared import Prepared
from rubdx.models.row_flags import check_given_speed

TRAINED_SPEEDS_HZ = (20.0, 50.0)  # the paper rig's speed draw (conf/dataset/paper_rig.yaml)


def flagged(signals: np.ndarray, speeds: np.ndarray, domain: TrainingDomain) -> np.ndarray:
    """(records,) True where ``check_given_speed`` flags the record given ``speeds`` (Hz)."""
    out = np.zeros(len(speeds), bool)
    for i, (x, v) in enumerate(zip(signals, speeds)):
        p = Prepared(file=str(i), windows=x[None, :].astype(np.float32), speed_hz=float(v), speed_source="given")
        check_given_speed(p, domain)
        out[i] = np.isfinite(p.signal_speed_hz)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("--off", type=float, default=0.05, help="relative error of the wrong given speeds")
    ap.add_argument("--snr-db", type=float, default=-5.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    data = Dataset(args.data)
    rec = data.records
    x = data.signals().astype(np.float64)
    domain = TrainingDomain(data.fs_hz, data.n_samples, TRAINED_SPEEDS_HZ, (12,), (-3.0, 2.0))
    speed, labels = rec["speed_hz"].to_numpy(float), rec["label"].to_numpy()
    print(f"{data.root}: {len(rec)} records; share flagged (all / per class {', '.join(CLASSES)})")
    for snr in (None, args.snr_db):
        sig = x if snr is None else add_noise_at_snr(x, snr, np.random.default_rng(args.seed))
        for factor in (1.0, 1.0 + args.off, 1.0 - args.off):
            f = flagged(sig, speed * factor, domain)
            per = " / ".join(f"{f[labels == c].mean():.3f}" for c in CLASSES)
            print(f"  {'clean' if snr is None else f'{snr:g} dB':>7}, given x {factor:<5g}: {f.mean():.3f}  ({per})",
                  flush=True)


if __name__ == "__main__":
    main()
