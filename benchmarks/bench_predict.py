"""Files per second of `rubdx predict` on 1 s, 20480 Hz recordings (CSV and NPY), 2 workers.

    .venv/bin/python benchmarks/bench_predict.py [--files 1000] [--model URI [--tracking-uri URI]] [--workdir DIR]

Makes a small dataset, writes ``--files`` recordings of each format from its records, trains a
logistic-regression baseline unless ``--model`` is given, then times `predict` on each folder.
Model loading is timed apart (once per run). The baseline in the same process is a bare ``pandas.read_csv`` / ``np.load`` loop over the same
files on one core: the ratio shows what the reading, resampling, features and model add. Each
format is read twice with the given speeds checked against the signal's (``speed_check=true``, the
default) and twice without, interleaved; the best of each and the check's share of the time are printed.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd


def _make_files(data_dir: Path, root: Path, n_files: int) -> dict[str, Path]:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from export_recordings import write_recording

    from rubdx.dataset import Dataset

    data = Dataset(data_dir)
    out = {}
    for fmt in ("csv", "npy"):
        folder = root / fmt
        folder.mkdir(parents=True, exist_ok=True)
        meta = []
        for i in range(n_files):
            r = data.records.iloc[i % len(data.records)]
            x = data.signal(r["record_id"]).astype(np.float64)
            row = write_recording(folder / f"f{i:06d}.{fmt}", x, float(r["fs_hz"]))
            meta.append({**row, "file": f"{fmt}/{row['file']}", "speed_hz": float(r["speed_hz"]),
                         "n_blades": int(r["n_blades"])})
        pd.DataFrame(meta).to_csv(root / f"meta_{fmt}.csv", index=False)
        out[fmt] = folder
    return out


def _bare_read(folder: Path) -> float:
    files = sorted(folder.iterdir())
    t0 = time.perf_counter()
    for f in files:
        if f.suffix == ".csv":
            pd.read_csv(f)["acc_x_m_s2"].to_numpy()
        else:
            np.load(f, allow_pickle=False)
    return len(files) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=1000)
    ap.add_argument("--model", default=None)
    ap.add_argument("--tracking-uri", default=None, help="the store of --model (default: the workdir's mlflow.db)")
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from rubdx.commands.generate import generate
    from rubdx.models.loading import load_model
    from rubdx.commands.predict import predict_with
    from rubdx.commands.train import train
    from rubdx.commands.cli import compose

    work = args.workdir or Path(tempfile.mkdtemp(prefix="bench_predict_"))
    store = args.tracking_uri or f"sqlite:///{work / 'mlflow.db'}"
    data = generate(compose("generate", [f"out={work / 'data'}", "n_per_class=10", "seed=0", "workers=2"]),
                    log=lambda _: None)
    uri = args.model or train(compose("train", [f"data={data}", "model=logreg", f"tracking_uri={store}"]))
    folders = _make_files(data, work / "files", args.files)
    t0 = time.perf_counter()
    model = load_model(uri, store)
    print(f"\nmodel load (once per run, not in the rates below): {time.perf_counter() - t0:.1f} s")
    print(f"{args.files} files of 1 s at 20480 Hz per format, workers={args.workers}, model {uri}")
    print(f"{'format':<8}{'predict files/s':>17}{'bare read files/s':>20}{'predict / bare':>16}"
          f"{'speed_check=false files/s':>27}{'check cost':>12}")
    for fmt, folder in folders.items():
        bare = _bare_read(folder)
        rates = {}
        for check in ("false", "true", "false", "true"):  # interleaved: the given speeds checked or not
            cfg = compose("predict", [f"model={uri}", f"input={folder}", f"meta={work / 'files' / f'meta_{fmt}.csv'}",
                                      f"out={work / f'pred_{fmt}.csv'}", f"tracking_uri={store}",
                                      f"workers={args.workers}", f"speed_check={check}"])
            t0 = time.perf_counter()
            code = predict_with(model, cfg)
            if code:  # 3: some files failed; the rate still counts them
                print(f"predict exited {code}")
            rates.setdefault(check, []).append(args.files / (time.perf_counter() - t0))
        rate, unchecked = max(rates["true"]), max(rates["false"])
        print(f"{fmt:<8}{rate:17.1f}{bare:20.1f}{rate / bare:16.2f}{unchecked:27.1f}{1 - rate / unchecked:12.1%}")


if __name__ == "__main__":
    main()
