"""What the severity regressors' inputs cost per record: ``severity_profile`` with and without the
onset readings (``features.envelope_slots``), against the classifier's features on the same records.

    .venv/bin/python benchmarks/bench_severity_profile.py [--data DIR] [--records 200] [--repeats 3]

One core, one thread (numba and scipy.fft), in one process: ``--repeats`` rounds over the three
cases in turn on the first ``--records`` records of ``--data`` (default: 64 records of
``rubdx generate``'s defaults, made in a temporary folder); the fastest round of each, in ms per
record, and the ratios against the features (the machine is noisy: only ratios compare across
runs). Nothing asserts on time.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

BAND_HZ = (1000.0, 8000.0)  # the features' casing band (conf/features/default.yaml envelope_band_hz)


def _dataset(tmp: Path) -> Path:
    from rubdx.commands.cli import compose
    from rubdx.commands.generate import generate

    return generate(compose("generate", [f"out={tmp / 'data'}", "n_per_class=16", "seed=5", "workers=1"]),
                    log=lambda _: None)


def main() -> None:
    import numba

    from rubdx.dataset import Dataset
    from rubdx.features.envelope_slots import severity_profile
    from rubdx.features.transformer import CasingFeatures

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path)
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    numba.set_num_threads(1)
    with tempfile.TemporaryDirectory(prefix="rubdx-bench-") as tmp:
        data = Dataset(a.data or _dataset(Path(tmp)))
        rows = data.records.head(a.records)
        frame = data.frame(rows)
        signals = [np.asarray(x, np.float64) for x in frame["signal"]]
        shape = list(zip(frame["fs_hz"], frame["speed_hz"], frame["n_blades"]))
        feats = CasingFeatures(workers=1).fit(frame.iloc[:1])

        def profiles(readings: bool) -> None:
            for x, (fs, speed, n) in zip(signals, shape):
                severity_profile(x, float(fs), float(speed), int(n), (BAND_HZ[0], min(BAND_HZ[1], fs / 2)), readings)

        cases = {"features (CasingFeatures, 1 worker)": lambda: feats.transform(frame),
                 "severity_profile": lambda: profiles(False),
                 "severity_profile, readings=True": lambda: profiles(True)}
        for run in cases.values():  # warm-up: numba's compiled kernels, scipy's FFT plans
            run()
        best = {k: np.inf for k in cases}
        for _ in range(a.repeats):
            for name, run in cases.items():
                t0 = time.perf_counter()
                run()
                best[name] = min(best[name], time.perf_counter() - t0)
    base = best["features (CasingFeatures, 1 worker)"]
    print(f"{len(rows)} records of {data.root}, one thread, fastest of {a.repeats}:")
    for name, t in best.items():
        print(f"  {name:38s} {1e3 * t / len(rows):7.2f} ms/record   x{t / base:5.2f} the features")
    print(f"  readings / without: x{best['severity_profile, readings=True'] / best['severity_profile']:.2f}")


if __name__ == "__main__":
    main()
