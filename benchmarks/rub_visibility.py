"""How visible a dataset's rubs are, and which of them a model misses.

    .venv/bin/python benchmarks/rub_visibility.py DATASET PREDICTIONS.csv [--out results.md]

Every rub record of DATASET (a ``rubdx generate`` dataset) is simulated again with its blades clear
of the block (its twin: the same draw and noise streams) and its rub's power in the casing band is
divided by the background's there (``datagen.visibility.rub_band_ratio``). PREDICTIONS is ``rubdx
predict``'s table of the same dataset. The light rubs are binned by that ratio, each bin with how
many the model read as a rub and how many as normal or unbalance: where a model's missed light
rubs lie in the ratio is whether they are misses of the model or of the sensor.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rubdx.atomic import save_text_atomic
from rubdx.classes import RUB_CLASSES
from rubdx.dataset import Dataset
from rubdx.datagen.rig import rig_params, rig_values_of_row
from rubdx.datagen.simulate import dataset_simulate_kwargs
from rubdx.datagen.visibility import twin_band_ratios

BIN_EDGES = (0.0, 0.1, 1.0, 10.0, 100.0, np.inf)  # rub / background power in the casing band, decades from -10 dB


def rub_ratios(data: Dataset, batch: int = 32) -> pd.DataFrame:
    """record_id, label, contact_fraction and rub_band_ratio of every rub record of ``data``."""
    rows = data.records[data.records["label"].isin(RUB_CLASSES)]
    if rows.empty:
        raise SystemExit(f"{data.root}: no rub records")
    kwargs = {**dataset_simulate_kwargs(data.manifest["config"], data.fs_hz, float(rows["duration_s"].iloc[0])),
              "raise_on_divergence": False}
    ratios = []
    for a in range(0, len(rows), batch):
        chunk = rows.iloc[a: a + batch]
        params = [rig_params(rig_values_of_row(r)[0]) for _, r in chunk.iterrows()]
        ratios.append(twin_band_ratios(params, [int(s) for s in chunk["noise_seed"]], data.signals(chunk), **kwargs))
    return rows[["record_id", "label", "contact_fraction"]].assign(rub_band_ratio=np.concatenate(ratios))


def table(ratios: pd.DataFrame, predictions: pd.DataFrame) -> str:
    """The markdown table of the light rubs by ratio bin, read as a rub / as no contact."""
    m = ratios.merge(predictions[["record_id", "label"]].rename(columns={"label": "read"}), on="record_id")
    unread = len(ratios) - int(m["read"].isin(["normal", "unbalance", *RUB_CLASSES]).sum())
    light = m[m["label"] == "light_rub"]
    lines = ["| rub / background power, casing band | light rubs | read as a rub | read normal or unbalance |",
             "|---|---:|---:|---:|"]
    for lo, hi in zip(BIN_EDGES[:-1], BIN_EDGES[1:]):
        g = light[(light["rub_band_ratio"] >= lo) & (light["rub_band_ratio"] < hi)]
        lines.append(f"| {lo:g} - {hi:g} | {len(g)} | {int(g['read'].isin(RUB_CLASSES).sum())} | "
                     f"{int(g['read'].isin(['normal', 'unbalance']).sum())} |")
    severe = m[m["label"] == "severe_rub"]["rub_band_ratio"]
    lines.append(f"\nSevere rubs: {len(severe)}, the least ratio {severe.min():.3g}. Twins that diverged (no "
                 f"ratio): {int(ratios['rub_band_ratio'].isna().sum())}; rub records without a label in the "
                 f"predictions: {unread}.")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("predictions", type=Path)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    started = time.perf_counter()
    ratios = rub_ratios(Dataset(args.dataset))
    text = (f"{args.dataset}, {args.predictions.name}: {len(ratios)} rub records, twins simulated in "
            f"{time.perf_counter() - started:.0f} s\n\n" + table(ratios, pd.read_csv(args.predictions)))
    print(text)
    if args.out:
        save_text_atomic(args.out, text + "\n")


if __name__ == "__main__":
    main()
