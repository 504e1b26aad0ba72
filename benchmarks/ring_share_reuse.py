"""What reading the ringing-slot share off the severity inputs' pass saves ``predict_explained``
(session 21): the model's read of a DATASET's records as predict does it, against the same read
plus the second envelope pass it made before (``severity.slots_ringing``), interleaved in one
process; the two shares must be identical.

    .venv/bin/python benchmarks/ring_share_reuse.py MODEL_URI DATASET [--tracking-uri URI] [--records 400] [--reps 3]

MODEL_URI must be a model with per-slot networks (rubdx train since session 18); prints ms per
record of each and their ratio (best of ``--reps``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rubdx.dataset import Dataset
from rubdx.models.loading import load_model
from rubdx.models.severity import slots_ringing
from rubdx.models.signatures import SLOTS_RINGING


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("data")
    ap.add_argument("--tracking-uri", default=None)
    ap.add_argument("--records", type=int, default=400)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    model = load_model(a.model, a.tracking_uri)
    if not model.severity_steps()[1].reads_slots:
        raise SystemExit(f"{a.model}: no per-slot networks, so no shared pass to read the share from")
    data = Dataset(a.data)
    frame = data.frame(data.records.iloc[: a.records])
    band = tuple(model.severity_steps()[0].envelope_band_hz)
    shared, twice = [], []
    for _ in range(a.reps):
        t = time.perf_counter()
        named = model.predict_explained(frame)[1]
        shared.append(time.perf_counter() - t)
        t = time.perf_counter()
        model.predict_explained(frame)
        again = slots_ringing(frame, band)
        twice.append(time.perf_counter() - t)
        if not np.array_equal(named[SLOTS_RINGING].to_numpy(), again):
            raise SystemExit("the shared pass's ring share differs from slots_ringing's")
    n = len(frame)
    print(f"{n} records of {a.data}: read with the share from the severity pass {min(shared) * 1e3 / n:.2f} ms a "
          f"record; with a second ring pass {min(twice) * 1e3 / n:.2f} ms; ratio {min(twice) / min(shared):.3f}")


if __name__ == "__main__":
    main()
