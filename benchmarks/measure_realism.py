"""Realism figures of issue 13 (written to benchmarks/results/realism.md by hand from its output).

    .venv/bin/rubdx generate out=/tmp/realism400 n_per_class=100 seed=0 workers=2 hydra.run.dir=/tmp/h
    .venv/bin/rubdx generate out=/tmp/realism35_12 n_per_class=10 seed=1 speed_hz=35.0 n_blades=12 workers=2 hydra.run.dir=/tmp/h
    .venv/bin/rubdx generate out=/tmp/realism35_9 n_per_class=10 seed=1 speed_hz=35.0 n_blades=9 workers=2 hydra.run.dir=/tmp/h
    .venv/bin/python benchmarks/measure_realism.py /tmp/realism400 /tmp/realism35_12 /tmp/realism35_9
"""
from __future__ import annotations

import sys

import numpy as np
from scipy.stats import kurtosis

from rubdx.dataset import Dataset
from rubdx.features.spectral import amplitude_spectrum, band_max, band_median, real_cepstrum

FLOOR_FACTOR = 5.0  # a line "over the floor": this many times the median of its +-3 f_r neighbourhood


def kurtosis_shares(path: str) -> None:
    d = Dataset(path)
    rec, sig = d.records, d.signals()
    k = kurtosis(sig.astype(np.float64), axis=1)
    print(f"{path}: {len(rec)} records")
    for label in ("normal", "unbalance", "light_rub", "severe_rub"):
        m = (rec["label"] == label).to_numpy()
        print(f"  {label:<11} excess kurtosis < 3: {np.mean(k[m] < 3):.3f} (max {k[m].max():.2f}, "
              f"median {np.median(k[m]):.2f}); draw_attempts mean {rec.loc[m, 'draw_attempts'].mean():.2f}")
    rub = rec["label"].isin(["light_rub", "severe_rub"]).to_numpy()
    print(f"  max_interference_m over rubs: median {rec.loc[rub, 'max_interference_m'].median():.3g}, "
          f"max {rec.loc[rub, 'max_interference_m'].max():.3g}; transient_s median {rec['transient_s'].median():.2f}, "
          f"max {rec['transient_s'].max():.2f}; min loaded balls {rec['bearing_min_loaded_balls'].min()}")


def signatures(path: str) -> None:
    d = Dataset(path)
    rec, sig = d.records, d.signals()
    fs = d.fs_hz
    hits = {"strongest_in_family": [], "bpf_over_floor": [], "sidebands_over_floor": [], "rahmonic": []}
    quiet = []
    for i, r in rec.iterrows():
        fr, n = float(r["speed_hz"]), int(r["n_blades"])
        bpf = n * fr
        f, a = amplitude_spectrum(sig[i], fs)
        floor = band_median(f, a, bpf - 3 * fr, bpf + 3 * fr)
        if r["label"] in ("normal", "unbalance"):
            quiet.append(band_max(f, a, bpf, 1.0) < FLOOR_FACTOR * floor)
            continue
        band = (f >= bpf - 2.5 * fr) & (f <= bpf + 2.5 * fr)
        top = f[band][np.argmax(a[band])]
        hits["strongest_in_family"].append(min(abs(top - (bpf + k * fr)) for k in range(-2, 3)) <= 1.0)
        hits["bpf_over_floor"].append(band_max(f, a, bpf, 1.0) > FLOOR_FACTOR * floor)
        hits["sidebands_over_floor"].append(all(band_max(f, a, bpf + s * fr, 1.0) > FLOOR_FACTOR * floor
                                                for s in (-1, 1)))
        q, c = real_cepstrum(sig[i], fs)
        sel = (q > 0.005) & (q < 0.1)
        hits["rahmonic"].append(abs(q[sel][np.argmax(c[sel])] - 1 / fr) <= 2 / fs)
    print(f"{path}: {len(rec)} records, n_blades {rec['n_blades'].iloc[0]}, speed {rec['speed_hz'].iloc[0]} Hz")
    for k, v in hits.items():
        print(f"  rub records with {k}: {np.sum(v)}/{len(v)}")
    print(f"  records without contact with no BPF line over {FLOOR_FACTOR:g}x floor: {np.sum(quiet)}/{len(quiet)}")


if __name__ == "__main__":
    kurtosis_shares(sys.argv[1])
    for p in sys.argv[2:]:
        signatures(p)
