"""The per-slot networks' five folds fitted one after another (``fit_fold_nets(workers=1)``, the
product before session 27) against side by side (this process and ``fold_workers`` - 1 spawned
ones, the default), in one process: the product before and after.

    .venv/bin/python benchmarks/bench_slot_nets.py [--shapes 2450x18 4900x12] [--repeat 1] [--adapt WORK]

A shape is rub rows x blade slots: 2450 x 18 is a default ``rubdx adapt`` of an 18-blade machine
(250 records a class, 0.7 of them trained on, the rub half with their 4 + 2 noisy copies), 4900 x 12
``rubdx train`` on the paper rig's 2000 records. The rows are random (the time depends on the shapes
alone) and the folds are ``severity``'s five. It prints each version's median time, their ratio and
whether every weight is the same bits. ``--adapt WORK``: then ``rubdx adapt`` of fan20
(``benchmarks/adapt_machines.py``) with its defaults, once to make the matched dataset in WORK, then
trained again on it with the folds one after another and side by side.
"""
from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from rubdx.features.slot_inputs import RECORD_SIZE, SLOT_SIZE
from rubdx.models.rub_split import SPLIT_FOLDS as FOLDS
import rubdx.models.slot_net as slot_net
from rubdx.models.slot_net import fit_fold_nets, fold_workers


def adapt_walls(work: Path) -> None:
    """``rubdx adapt`` of fan20 in ``work``: the matched dataset made once, then trained on again
    with the folds one after another and side by side (wall times, the two models' URIs)."""
    spec = importlib.util.spec_from_file_location("adapt_machines", Path(__file__).parent / "adapt_machines.py")
    machines = importlib.util.module_from_spec(spec)
    sys.modules["adapt_machines"] = machines
    spec.loader.exec_module(machines)
    from rubdx.commands.adapt import adapt
    from rubdx.commands.cli import compose

    work.mkdir(parents=True, exist_ok=True)
    healthy, _ = machines.make_machine(machines.MACHINES["fan20"], work, n_healthy=5, n_test_per_class=5)
    args = [f"healthy={healthy}", f"meta={healthy / 'meta.csv'}", f"out={work / 'fan20_adapted'}",
            f"tracking_uri=sqlite:///{(work / 'mlflow.db').resolve()}"]
    walls = {}
    default = slot_net.fold_workers
    try:
        for name, workers in (("making the matched dataset", default), ("one after another", lambda w, n: 1),
                              ("side by side", default)):
            slot_net.fold_workers = workers
            t = time.perf_counter()
            uri = adapt(compose("adapt", args))
            walls[name] = time.perf_counter() - t
            print(f"adapt, {name}: {walls[name]:.1f} s ({uri})", flush=True)
    finally:
        slot_net.fold_workers = default
    old, new = walls["one after another"], walls["side by side"]
    print(f"adapt trained again: one after another {old:.1f} s, side by side {new:.1f} s, {old / new:.2f}x faster")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shapes", nargs="+", default=["2450x18", "4900x12"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--adapt", type=Path, default=None, metavar="WORK", help="also time rubdx adapt of fan20 here")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{fold_workers(None, FOLDS)} fold processes by default")
    for shape in args.shapes:
        n, n_slots = (int(v) for v in shape.split("x"))
        slots = [rng.normal(size=(n_slots, SLOT_SIZE)) for _ in range(n)]
        records, fraction = rng.normal(size=(n, RECORD_SIZE)), rng.uniform(size=n)
        blades = rng.integers(1, n_slots + 1, n).astype(float)
        rows = np.arange(n)
        tasks = [(rows[rows % FOLDS != k], 7 + k) for k in range(FOLDS)]
        old, new, same = [], [], True
        for _ in range(args.repeat):
            t = time.perf_counter()
            a = fit_fold_nets(slots, records, fraction, blades, tasks, workers=1)
            old.append(time.perf_counter() - t)
            t = time.perf_counter()
            b = fit_fold_nets(slots, records, fraction, blades, tasks)
            new.append(time.perf_counter() - t)
            same &= all(np.array_equal(u, v) for p, q in zip(a, b) for lp, lq in zip(p.layers, q.layers)
                        for u, v in zip(lp, lq))
        o, w = statistics.median(old), statistics.median(new)
        print(f"{n} rows x {n_slots} slots: one after another {o:.1f} s, side by side {w:.1f} s, "
              f"{o / w:.2f}x faster; the same weights: {same}")
    if args.adapt is not None:
        adapt_walls(args.adapt)


if __name__ == "__main__":
    main()
