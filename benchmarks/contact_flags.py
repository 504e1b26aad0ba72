"""How often ``signatures.contact_flags`` (a ``normal`` or ``unbalance`` label under the BPF line over
5x its floor and 2 or more blade slots ringing) flags healthy records, and how many of the rubs a
unit error reads as healthy it catches (session 22).

    .venv/bin/python benchmarks/contact_flags.py MODEL_URI DATASET [--tracking-uri URI] [--snr-db DB] [--seed 0]

Every record of the DATASET is read as ``rubdx predict`` reads a recording file of it
(``prepare_dataset_rows``, ``classify``; the flag leaves a DATASET's own rows alone), in m/s^2, in g (divided by 9.80665) and in the volts of a 100 mV/g sensor (divided
by 98.0665), all three with scale 1. With ``--snr-db``, white noise at that SNR is added to every
record first (``datagen.sensor.add_noise_at_snr``, seeded). Prints per unit the healthy records
flagged, the rubs read as healthy, and how many of those are flagged.
"""
from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.dataset import Dataset
from rubdx.models.loading import load_model
from rubdx.models.predict import DomainMargins, classify, prepare_dataset_rows
from rubdx.recordings import STANDARD_GRAVITY_M_S2

UNITS = (("m/s^2", 1.0), ("g", STANDARD_GRAVITY_M_S2), ("V at 100 mV/g", STANDARD_GRAVITY_M_S2 / 0.1))
MARGINS = DomainMargins(0.05, 0.5)  # conf/apply/predict.yaml's speed_margin and level_margin_decades
FLAG = "signatures of contact"  # contact_flags' reason names it
HEALTHY = ("normal", "unbalance")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("data")
    ap.add_argument("--tracking-uri", default=None)
    ap.add_argument("--snr-db", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    model = load_model(a.model, a.tracking_uri)
    truth = Dataset(a.data).records.set_index("record_id")["label"]
    noise = "" if a.snr_db is None else f" at {a.snr_db:g} dB"
    print(f"{a.data}{noise}: {len(truth)} records")
    print(f"{'unit (scale 1)':<16}{'healthy flagged':>18}{'rubs read healthy':>20}{'of them flagged':>17}")
    for unit, factor in UNITS:
        preps = prepare_dataset_rows(a.data, model.domain)
        ids = [p.record_id for p in preps]
        rng = np.random.default_rng(a.seed)
        for p in preps:
            p.record_id = None  # read as recording files are: the flag leaves a DATASET's rows alone
            if p.windows is not None:
                w = p.windows.astype(np.float64)
                if a.snr_db is not None:
                    w = add_noise_at_snr(w, a.snr_db, rng)
                p.windows = (w / factor).astype(np.float32)
        rows = classify(model, preps, MARGINS)
        true = pd.Series(ids).map(truth)
        flagged = rows["ood_reasons"].fillna("").str.contains(FLAG)
        healthy, read_healthy = true.isin(HEALTHY), rows["label"].isin(HEALTHY)
        missed = ~healthy & read_healthy
        print(f"{unit:<16}{f'{int((flagged & healthy).sum())} / {int(healthy.sum())}':>18}"
              f"{int(missed.sum()):>20}{int((flagged & missed).sum()):>17}")


if __name__ == "__main__":
    main()
