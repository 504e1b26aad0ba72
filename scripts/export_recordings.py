"""Write records of a DATASET out as recording files, the way an acquisition system would.

    .venv/bin/python scripts/export_recordings.py DATASET OUTDIR [--per-class 2] [--formats wav,csv,npy,mat,tdms,parquet]

Each chosen record becomes one file, the formats taken in turn (WAV float32 with its rate; TDMS with
wf_increment; CSV with a time column and an acceleration column; NPY; MAT; Parquet), plus ``meta.csv`` (file,
fs_hz, speed_rpm, n_blades, channel, scale), and ``OUTDIR_truth.csv`` beside OUTDIR (file, record_id,
label; outside OUTDIR so that `rubdx predict input=OUTDIR` does not take it for a recording). Used by
scripts/main.sh to feed `rubdx predict` and by the predict benchmark.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.io
import scipy.io.wavfile

from rubdx.dataset import Dataset

FORMATS = ("wav", "csv", "npy", "mat", "tdms", "parquet")


def write_recording(path: Path, x: np.ndarray, fs_hz: float) -> dict:
    """Write ``x`` (m/s^2) at ``fs_hz`` in the format of ``path``'s extension; return its meta row."""
    ext = path.suffix.lower()
    # scale left empty: the values are m/s^2 already, and a scale given (1 too) says what the raw values are,
    # which clears the flag on a column naming another unit; a user's copy of this sheet fills it for its own files
    row = {"file": path.name, "fs_hz": fs_hz, "channel": "", "scale": ""}
    if ext == ".wav":
        scipy.io.wavfile.write(path, int(round(fs_hz)), x.astype(np.float32))
        row["fs_hz"] = ""  # the file carries it
    elif ext == ".csv":
        pd.DataFrame({"time_s": np.arange(x.size) / fs_hz, "acc_x_m_s2": x}).to_csv(path, index=False)
        row["channel"] = "acc_x_m_s2"
    elif ext == ".npy":
        np.save(path, x)
    elif ext == ".mat":
        scipy.io.savemat(path, {"acc_x": x, "fs": fs_hz})
        row["channel"] = "acc_x"
    elif ext == ".tdms":
        from nptdms import ChannelObject, TdmsWriter

        with TdmsWriter(path) as w:
            w.write_segment([ChannelObject("casing", "acc_x", x, properties={"wf_increment": 1.0 / fs_hz})])
        row["fs_hz"] = ""
    elif ext == ".parquet":
        pd.DataFrame({"acc_x_m_s2": x}).to_parquet(path)
    else:
        raise ValueError(f"unknown format {ext}")
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--per-class", type=int, default=2)
    ap.add_argument("--formats", default=",".join(FORMATS))
    args = ap.parse_args()
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    data = Dataset(args.dataset)
    args.out.mkdir(parents=True, exist_ok=True)
    chosen = data.records.groupby("label", sort=False).head(args.per_class)
    meta, truth = [], []
    for i, (_, r) in enumerate(chosen.iterrows()):
        x = data.signal(r["record_id"]).astype(np.float64)
        fmt = formats[i % len(formats)]
        path = args.out / f"{r['record_id']}.{fmt}"
        row = write_recording(path, x, float(r["fs_hz"]))
        meta.append({**row, "speed_rpm": float(r["speed_hz"]) * 60.0, "n_blades": int(r["n_blades"])})
        truth.append({"file": path.name, "record_id": r["record_id"], "label": r["label"]})
    pd.DataFrame(meta, columns=["file", "fs_hz", "speed_rpm", "n_blades", "channel", "scale"]).to_csv(
        args.out / "meta.csv", index=False)
    truth_path = args.out.parent / f"{args.out.name}_truth.csv"
    pd.DataFrame(truth).to_csv(truth_path, index=False)
    print(f"{args.out}: {len(meta)} recordings ({', '.join(formats)}) and meta.csv; truth in {truth_path}")


if __name__ == "__main__":
    main()
