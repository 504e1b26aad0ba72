"""Does the blade count need more training records? The product's contact-fraction regressor fitted
on the rub records of one, two, three ... DATASETs (each clean plus conf/train.yaml's noisy copies,
as ``benchmarks/per_slot_severity.py`` builds its rows), read on test sets clean and noisy
(issue 15: blades within one >= 85 %, which at -5 dB the product misses).

    .venv/bin/python benchmarks/severity_learning_curve.py --work /tmp/curve \\
        --train data/rig data/rig_seed2 data/rig_seed3 --test "seed 7=data/rig_seed7" --snr -5 \\
        [--hgb max_iter=600,learning_rate=0.05,max_leaf_nodes=63]

Prints fraction MAE / blades within one (the fraction's worth of blades, max(1, rint(f x N)), the
label's bounds not applied) per test set and number of training DATASETs (the first k of
``--train``). Inputs are cached in ``--work`` (the same files per_slot_severity.py writes, so its
caches can be given). Not a test: minutes of feature extraction per DATASET.
"""
from __future__ import annotations

import argparse
import ast
from pathlib import Path

import numpy as np
import pandas as pd

from evaluation_protocol import markdown_table
from per_slot_severity import _hgb, inputs_of, regressor_features, training_inputs


def _regressor(settings: str | None):
    """The product's regressor (per_slot_severity._hgb), with ``settings`` ("k=v,k=v") over its own."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    if not settings:
        return _hgb()
    params = _hgb().get_params()
    for kv in settings.split(","):
        k, v = kv.split("=")
        params[k] = ast.literal_eval(v)  # 600, 0.05, True, None
    return HistGradientBoostingRegressor(**params)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--train", type=Path, nargs="+", required=True, help="DATASETs, added one at a time")
    ap.add_argument("--test", action="append", default=[], help="NAME=DATASET, repeatable")
    ap.add_argument("--snr", type=float, nargs="*", default=[], help="also each test set at these SNRs (dB)")
    ap.add_argument("--hgb", default=None, help="regressor settings over the product's, e.g. max_iter=600")
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    feats, keep, fs_hz = regressor_features(a.train[0])
    parts = [training_inputs(p, feats, keep, a.work / ("train.pkl" if i == 0 else f"train_{i}.pkl"), seed=i)
             for i, p in enumerate(a.train)]
    tests = {}
    for spec in a.test:
        name, path = spec.split("=", 1)
        got = inputs_of(Path(path), [None, *a.snr], feats, keep, a.work / f"test_{name.replace(' ', '_')}.pkl", fs_hz)
        for snr, (Xt, _, _, tt) in got.items():
            tests[name if snr is None else f"{name}, {snr:g} dB"] = (Xt, tt)
    table = {}
    for k in range(1, len(parts) + 1):
        X = np.vstack([p[0] for p in parts[:k]])
        y = np.concatenate([p[3]["contact_fraction"].to_numpy() for p in parts[:k]])
        model = _regressor(a.hgb).fit(X, y)
        column = {}
        for name, (Xt, tt) in tests.items():
            f, n = model.predict(Xt), tt["n_blades"].to_numpy()
            hit = np.abs(np.maximum(np.rint(f * n), 1) - tt["blades_in_contact"].to_numpy()) <= 1
            column[name] = f"{np.mean(np.abs(f - tt['contact_fraction'].to_numpy())):.4f} / {100 * hit.mean():.1f} %"
        rubs = sum(p[3]["record_id"].nunique() for p in parts[:k])  # records, each with its noisy copies
        table[f"{k} DATASET{'s' if k > 1 else ''}, {rubs} rubs"] = column
        print(f"fitted on {len(y)} rows", flush=True)
    print(markdown_table(pd.DataFrame(table)))


if __name__ == "__main__":
    main()
