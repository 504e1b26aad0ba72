"""Light and severe parted by the estimated contact fraction (``models.rub_split``) against the
classifier's own split, on the same trained models.

    .venv/bin/python benchmarks/rub_split.py --model NAME=URI [NAME=URI ...] [--tracking-uri URI] \\
        --noisy DIR [--snr 0,-5] [--clean DIR,DIR,...] [--seed 0] [--out FILE.md]

Each model (trained by ``rubdx train``, so its severity regressors carry ``rub_split``) is read two
ways through ``rubdx predict``'s path (``models.predict.classify``): as trained, and with its
``rub_split`` removed (the classifier's probabilities, as before the split). ``--noisy`` is scored
clean and with white noise at each ``--snr`` (dB re. the window's RMS, seeded:
``bench_severity.noisy_preps``), each ``--clean`` dataset as it is. One Markdown row per model and
condition: macro-F1 and the severity metrics over the rub records (``bench_severity.rows_metrics``)
both ways.
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import pandas as pd

from rubdx.atomic import save_text_atomic
from rubdx.commands.cli import compose
from rubdx.commands.predict import margins
from rubdx.models.loading import load_model
from rubdx.models.predict import classify

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_severity import rows_metrics, table_macro_f1, comparison_conditions  # noqa: E402


def without_split(model):
    """A copy of a loaded model whose regressors carry no ``rub_split``: the classifier's split."""
    out = copy.deepcopy(model)
    parts = out.severity_steps()
    if parts is None or getattr(parts[1], "rub_split", None) is None:
        raise SystemExit(f"{model.uri}: no rub_split to compare against (trained before models.rub_split)")
    parts[1].rub_split = None
    return out


def scores(model, preps: list, truth: pd.DataFrame, limits) -> dict:
    table = classify(model, preps, limits)
    sev = rows_metrics(table, truth)
    return {"f1": table_macro_f1(table, truth), "mae": sev["fraction_mae"], "rank": sev["fraction_spearman"],
            "within": sev["blades_within_one"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", nargs="+", required=True, metavar="NAME=URI")
    ap.add_argument("--tracking-uri", default=None)
    ap.add_argument("--noisy", required=True, type=Path)
    ap.add_argument("--snr", default="0,-5")
    ap.add_argument("--clean", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    limits = margins(compose("predict", ["model=x", "input=x", "out=x.csv"]))
    lines = ["| model | test set | records | noise | macro-F1 classifier's split -> by fraction | "
             "fraction MAE | rank | blades within one |", "|---|---|---:|---|---|---|---|---|"]
    for item in args.model:
        name, uri = item.split("=", 1)
        split = load_model(uri, args.tracking_uri)
        both = {"before": without_split(split), "split": split}
        for folder, snr, truth, preps in comparison_conditions(args.noisy, args.snr, args.clean, split.domain, args.seed):
            b, a = (scores(m, preps, truth, limits) for m in both.values())
            lines.append(f"| {name} | {folder.name} | {len(truth)} | {'clean' if snr is None else f'{snr:g} dB'} | "
                         f"{b['f1']:.3f} -> **{a['f1']:.3f}** ({a['f1'] - b['f1']:+.3f}) | "
                         f"{b['mae']:.3f} -> {a['mae']:.3f} | {b['rank']:.3f} -> {a['rank']:.3f} | "
                         f"{b['within']:.1%} -> {a['within']:.1%} |")
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        save_text_atomic(args.out, text)


if __name__ == "__main__":
    main()
