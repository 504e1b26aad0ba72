"""Start time of `rubdx predict` on one file against a bare ``python -c "import sklearn, mlflow"``.

    .venv/bin/python benchmarks/bench_predict_start.py [--model URI --tracking-uri URI] [--repeat 5] [--workdir DIR]

issue 16 item 5: a one-file predict must take at most 2x the bare import on the same machine.
Without ``--model`` it makes a small dataset and trains the hgb baseline (1200 trees: the slowest
baseline to load and run) into a SQLite store in ``--workdir``. Then, in this one run, it times
``--repeat`` times, alternately, the bare import and a one-file `rubdx predict` (the command line,
default settings: ``workers=2``), each in a fresh subprocess, and prints the medians and their ratio.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RUBDX = [sys.executable, "-m", "rubdx"]


def _timed(cmd: list[str], cwd: Path) -> float:
    t = time.perf_counter()
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])}... failed ({res.returncode}):\n{res.stderr[-2000:]}")
    return elapsed


def _setup(work: Path) -> tuple[str, str]:
    """(model URI, tracking URI) of an hgb baseline trained on a small dataset in ``work``."""
    data = work / "data"
    if not (data / "manifest.json").is_file():
        subprocess.run([*RUBDX, "generate", f"out={data}", "n_per_class=12", "duration_s=1.0", "seed=3",
                        "records_per_part=16", "workers=2", f"hydra.run.dir={work / 'h'}"], check=True, cwd=work)
    store = f"sqlite:///{work / 'mlflow.db'}"
    res = subprocess.run([*RUBDX, "train", f"data={data}", "model=hgb", f"tracking_uri={store}",
                          f"hydra.run.dir={work / 'h'}"], check=True, cwd=work, capture_output=True, text=True)
    return res.stdout.strip().splitlines()[-1], store


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="model URI (default: train hgb in --workdir)")
    ap.add_argument("--tracking-uri", help="the store of --model")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", type=Path, help="default: a temporary directory")
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="rubdx-bench-start-"))
    work.mkdir(parents=True, exist_ok=True)
    uri, store = (args.model, args.tracking_uri) if args.model else _setup(work)
    rng = np.random.default_rng(0)
    t = np.arange(20480) / 20480.0
    np.save(work / "one.npy", np.sin(2 * np.pi * 35.0 * t) + 0.05 * rng.standard_normal(t.size))
    bare = [sys.executable, "-c", "import sklearn, mlflow"]
    predict = [*RUBDX, "predict", f"model={uri}", f"input={work / 'one.npy'}", "fs_hz=20480",
               f"out={work / 'pred.csv'}", f"hydra.run.dir={work / 'h'}", *([f"tracking_uri={store}"] if store else [])]
    _timed(bare, work), _timed(predict, work)  # warm the file cache and the bytecode
    times: dict[str, list[float]] = {"bare": [], "predict": []}
    for _ in range(args.repeat):
        times["bare"].append(_timed(bare, work))
        times["predict"].append(_timed(predict, work))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"model: {uri}")
    for k, v in times.items():
        print(f"{k:8s} median {med[k]:.2f} s  (runs: {', '.join(f'{x:.2f}' for x in v)})")
    print(f"ratio predict / bare import: {med['predict'] / med['bare']:.2f} (target <= 2)")


if __name__ == "__main__":
    main()
