"""Permutation importance of a trained gradient-boosted classifier: ``models.importance`` (batched;
a batch of 1000 rows or more on every OpenMP thread, a smaller one on one) against
``sklearn.inspection.permutation_importance`` as ``models/train.py`` called it before session 26
(one OpenMP thread, one call per feature and repeat), in one process: the product before and after.

    .venv/bin/python benchmarks/bench_importance.py [--rows 36 300] [--features 170] [--repeat 3]

The classifier is hgb's shape (200 iterations, four classes) on random features; ``--rows`` are the
validation rows read (36: a 240-record ``rubdx adapt``; 300: the paper rig's 2000 records). It
prints each version's median time, their ratio and the largest difference of the importances
(0: the same permutations).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.inspection import permutation_importance as sklearn_importance
from threadpoolctl import threadpool_limits

from rubdx.models.importance import permutation_importance


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[36, 300])
    ap.add_argument("--features", type=int, default=170)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    for n in args.rows:
        X = rng.normal(size=(5 * n, args.features))
        y = (X[:, 0] > 0).astype(int) + 2 * (X[:, 1] > 0)
        model = HistGradientBoostingClassifier(max_iter=200, random_state=0).fit(X, y)
        Xv, yv = X[:n], y[:n]
        old, new, diff = [], [], 0.0
        for _ in range(args.repeat):
            t = time.perf_counter()
            with threadpool_limits(1, user_api="openmp"):
                a = sklearn_importance(model, Xv, yv, scoring="f1_macro", n_repeats=5, random_state=0,
                                       n_jobs=1).importances_mean
            old.append(time.perf_counter() - t)
            t = time.perf_counter()
            b = permutation_importance(model, Xv, yv, n_repeats=5, random_state=0)
            new.append(time.perf_counter() - t)
            diff = max(diff, float(np.abs(a - b).max()))
        o, w = statistics.median(old), statistics.median(new)
        print(f"{n} rows x {args.features} features: scikit-learn {o:.2f} s, batched {w:.2f} s, "
              f"{o / w:.1f}x faster; largest difference {diff:.1e}")


if __name__ == "__main__":
    main()
