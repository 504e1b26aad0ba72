"""The ring rule (``rubdx.features.ring_slots``) on a DATASET: how far healthy records' largest slot
onset reaches (its false alarms), and how many slots ring on the rub records against the truth's
``blades_in_contact``.

    .venv/bin/python benchmarks/ring_slots.py DATASET [--snr-db -5] [--seed 0]

Per record, the casing band's envelope slots (``envelope_slots``, the features' band capped below
Nyquist) at the record's own speed and blade count; with ``--snr-db``, white noise at that SNR
first (``datagen.sensor.add_noise_at_snr``, seeded). Prints the quantiles of the healthy records'
largest onset (RING_ONSET_SD is the 99th of the paper rig's seed 0, rounded up) and the share of
them that ring a slot; per rub class the mean count, the truth's mean, the share within one blade
and the share that ring no slot.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.dataset import Dataset
from rubdx.features.extract import FeatureSettings
from rubdx.features.ring_slots import RING_ONSET_SD, envelope_slots

HEALTHY = ("normal", "unbalance")
RUBS = ("light_rub", "severe_rub")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("--snr-db", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    data = Dataset(args.data)
    rec = data.records
    x = data.signals().astype(np.float64)
    if args.snr_db is not None:
        x = add_noise_at_snr(x, args.snr_db, np.random.default_rng(args.seed))
    lo, hi = FeatureSettings().envelope_band_hz
    band = (min(lo, 0.5 * data.fs_hz), min(hi, 0.5 * data.fs_hz))
    onsets = [envelope_slots(sig, data.fs_hz, float(r.speed_hz), int(r.n_blades), band).onset_sd
              for sig, r in zip(x, rec.itertuples())]
    largest = np.array([o.max() for o in onsets])
    count = np.array([int((o > RING_ONSET_SD).sum()) for o in onsets])
    labels, truth = rec["label"].to_numpy(), rec["blades_in_contact"].to_numpy()
    healthy = np.isin(labels, HEALTHY)
    q = np.quantile(largest[healthy], [0.5, 0.9, 0.99])
    print(f"{data.root}{'' if args.snr_db is None else f' at {args.snr_db:g} dB'}: {healthy.sum()} healthy records, "
          f"largest slot onset (sd) median {q[0]:.2f}, 90 % {q[1]:.2f}, 99 % {q[2]:.2f}, max {largest[healthy].max():.2f}; "
          f"ringing a slot (> {RING_ONSET_SD:g} sd): {np.mean(count[healthy] > 0):.1%}")
    for c in RUBS:
        m = labels == c
        print(f"  {c}: {m.sum()} records, slots ringing {count[m].mean():.2f} for {truth[m].mean():.2f} blades in contact; "
              f"within one {np.mean(np.abs(count[m] - truth[m]) <= 1):.1%}; none ringing {np.mean(count[m] == 0):.1%}")


if __name__ == "__main__":
    main()
