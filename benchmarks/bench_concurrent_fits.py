"""Two jobs at once on this machine's cores: three ``HistGradientBoostingRegressor`` fits (hgb's
size in ``models.severity``: 200 iterations, leaves of 5) of random 1200 x 170 rows, timed alone
and as two processes at once, with OpenMP's default threads and with ``OMP_NUM_THREADS=1``.

    .venv/bin/python benchmarks/bench_concurrent_fits.py [--rows 1200] [--fits 3]

It prints each case's wall time per job and its ratio to the default run alone (the baseline, in
the same invocation). OpenMP's threads spin while they wait, so two jobs that each take every core
slow each other far more than twice (README, Development).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

FIT = """
import sys, time
import numpy as np
from sklearn.ensemble import HistGradientBoostingRegressor
rows, fits = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
X = rng.normal(size=(rows, 170)); y = X[:, 0] + 0.1 * rng.normal(size=rows)
t = time.perf_counter()
for k in range(fits):
    HistGradientBoostingRegressor(max_iter=200, min_samples_leaf=5, random_state=k).fit(X, y)
print(time.perf_counter() - t)
"""


def jobs(n: int, rows: int, fits: int, env: dict) -> list[float]:
    """Seconds of each of ``n`` jobs started together."""
    procs = [subprocess.Popen([sys.executable, "-c", FIT, str(rows), str(fits)], env=env, stdout=subprocess.PIPE,
                              text=True) for _ in range(n)]
    return [float(p.communicate()[0]) for p in procs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=1200)
    ap.add_argument("--fits", type=int, default=3)
    a = ap.parse_args()
    default = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    one = {**default, "OMP_NUM_THREADS": "1"}
    base = None
    for name, n, env in (("alone, default threads  [BASELINE]", 1, default), ("two at once, default threads", 2, default),
                         ("alone, OMP_NUM_THREADS=1", 1, one), ("two at once, OMP_NUM_THREADS=1", 2, one)):
        started = time.perf_counter()
        walls = jobs(n, a.rows, a.fits, env)
        base = base or max(walls)
        print(f"{name}: {', '.join(f'{w:.1f}' for w in walls)} s a job ({max(walls) / base:.2f}x the baseline; "
              f"{time.perf_counter() - started:.1f} s for all)", flush=True)


if __name__ == "__main__":
    main()
