"""The CNN's record head against the mean of its windows' log-probabilities, on one network.

    .venv/bin/python benchmarks/cnn_aggregation.py --model URI [--tracking-uri URI] --train DATA \\
        --noisy DIR [--snr 0,-5] [--clean DIR,DIR,...] [--seed 0] [--set KEY=VALUE ...] [--out FILE.md]

Takes a CNN trained by ``rubdx train model=cnn1d`` on DATA and reads its network two ways:
"pooled", the mean of the windows' log-probabilities (``aggregation: mean_log_proba``), and
"record head", a head fitted anew by ``models.cnn_record_head.fit_record_head`` on DATA's training
split: the split, noisy copies, augmentation and C of conf/train.yaml with ``model=cnn1d``,
``--seed`` and the ``--set`` overrides (what ``rubdx train`` fits). Both are scored through
``rubdx predict``'s path (``models.predict.classify``): ``--noisy`` clean and with white noise at
each ``--snr`` (dB re. the record's RMS, on the prepared windows, seeded), each ``--clean`` dataset
as it is. Prints (and with ``--out`` writes) one Markdown row per condition: macro-F1 pooled, with
the head, and the change.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import pandas as pd

from rubdx.atomic import save_text_atomic
from rubdx.commands.cli import compose
from rubdx.commands.predict import margins
from rubdx.commands.train import cnn_settings
from rubdx.dataset import Dataset
from rubdx.models.cnn_inference import CNNPredictor
from rubdx.models.cnn_net import MEAN_LOG_PROBA, build_network
from rubdx.models.cnn_record_head import fit_record_head
from rubdx.models.loading import CNNModel, load_model
from rubdx.models.predict import classify
from rubdx.models.splits import split_records

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_severity import comparison_conditions, table_macro_f1  # noqa: E402  (the conditions and score rub_split.py uses)


def pooled_predictor(predictor: CNNPredictor) -> CNNPredictor:
    """The same network read by the mean of its windows' log-probabilities (no record head)."""
    spec = {**predictor.spec, "aggregation": MEAN_LOG_PROBA}
    net = build_network(spec)
    net.load_state_dict({k: v for k, v in predictor.net.state_dict().items() if not k.startswith("record_head.")})
    return CNNPredictor(net, spec)


def macro_f1(model, preps, truth: pd.DataFrame, limits) -> float:
    return table_macro_f1(classify(model, preps, limits), truth)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--tracking-uri", default=None)
    ap.add_argument("--train", required=True, type=Path)
    ap.add_argument("--noisy", required=True, type=Path)
    ap.add_argument("--snr", default="0,-5")
    ap.add_argument("--clean", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="train overrides for the head's fit")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    model = load_model(args.model, args.tracking_uri)
    s = cnn_settings(compose("train", [f"data={args.train}", "model=cnn1d", f"seed={args.seed}", *args.set]))
    data = Dataset(args.train)
    rows = split_records(data.records, s.val_fraction, s.test_fraction, s.seed)["train"]
    base = model.estimator.predictor
    t0 = time.perf_counter()
    head, head_c = fit_record_head(base, data, rows, s.augment, s.baseline.noise_copies, s.baseline.noise_snr_db,
                                   s.record_head_cs or (1.0,), s.seed, s.record_head_speed_knots)
    fit_s = time.perf_counter() - t0
    print(f"record head: C = {head_c:g}, fitted in {fit_s:.0f} s", flush=True)
    models = {name: dataclasses.replace(model, estimator=CNNModel(p, model.estimator.severity))
              for name, p in (("pooled", pooled_predictor(base)), ("record head", head))}
    limits = margins(compose("predict", ["model=x", "input=x", "out=x.csv"]))
    lines = ["| test set | records | noise | pooled | record head | change |", "|---|---:|---|---:|---:|---:|"]
    for folder, snr, truth, preps in comparison_conditions(args.noisy, args.snr, args.clean, model.domain, args.seed):
        f = {name: macro_f1(m, preps, truth, limits) for name, m in models.items()}
        lines.append(f"| {folder.name} | {len(truth)} | {'clean' if snr is None else f'{snr:g} dB'} | "
                     f"{f['pooled']:.3f} | {f['record head']:.3f} | {f['record head'] - f['pooled']:+.3f} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + f"\n\nRecord head fitted in {fit_s:.0f} s on {len(rows)} training records " \
                              f"x {s.baseline.noise_copies + 1} copies; C = {head_c:g}.\n"
    if args.out:
        save_text_atomic(args.out, text)


if __name__ == "__main__":
    main()
