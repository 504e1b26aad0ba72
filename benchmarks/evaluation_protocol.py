"""The evaluation protocol: how far the models can be trusted off their training distribution.

    .venv/bin/python benchmarks/evaluation_protocol.py --work /tmp/protocol [--n-train 200] [--n-test 50]
        [--n-test-in-distribution 250] [--models logreg,svm,rf,hgb[,cnn1d,hgb+cnn1d]] [--out benchmarks/results/evaluation_current.md]
        [--readme README.md]
    .venv/bin/python benchmarks/evaluation_protocol.py --compare WORK/predictions/cnn1d.csv WORK/predictions/hgb.csv

A model name ``A+B`` is the ensemble of models A and B trained in the same run (``rubdx predict
model=[A,B]``, ``rubdx.models.ensemble``).

Generates (or reuses, resumably) the datasets below with `rubdx generate`, trains every model with
`rubdx train` on the training set, and scores each condition; every number is logged to MLflow
(experiment ``rubdx-evaluation``, one run per model) and the table is written as Markdown (and,
with ``--readme``, into the README between its evaluation markers). Every record's reading is
kept, per model, in ``WORK/predictions/NAME.csv`` (and in the MLflow run's ``predictions/``):
``--compare A.csv B.csv`` then sets any two models against each other, paired on the same records,
without training or scoring anything again.

Conditions (test sets always drawn with seeds the training never used; every macro-F1 with its 95 %
interval from the test set's size, ``rubdx.models.metrics.macro_f1_interval``):
- in distribution: the training config, another seed, ``--n-test-in-distribution`` records per
  class (250: this set also carries the noise conditions and the estimated speed, and at 50 per class
  a macro-F1 near 0.95 is known to +-0.03 only); macro-F1, per-class F1, the reliability
  table and expected calibration error (10 bins of the top probability) and the share `predict`
  flags out of domain;
- noise: white noise added at SNR 20, 10, 0, -5 dB relative to each record's RMS;
- unseen speeds: a model trained on 28-42 Hz only, tested on 20-26 Hz and 44-50 Hz (and how often
  `predict` flags those records out of domain);
- unseen machines: 9 and 16 blades, a casing mode of 6-8 kHz (training: 2-5 kHz), and records
  sampled at 25.6 kHz (resampled to the model's 20480 Hz), all classified through `predict`, with
  the share it flags out of domain;
- shorter records: 0.25 s and 0.5 s (scored directly: `predict` refuses records shorter than
  the model's window);
- speed estimated: the in-distribution test records through `predict` without their speed, which
  is then read from the signal (``features/speed.py``), as for a recording that comes without one.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from rubdx.commands.generate import generate
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.models.ensemble import EnsembleModel
from rubdx.models.loading import load_model
from rubdx.models.metrics import (classification_metrics, f1_per_class, macro_f1_difference_interval,
                                  macro_f1_interval)
from rubdx.models.predict import classify, prepare_dataset_rows
from rubdx.commands.predict import margins
from rubdx.commands.train import train
from rubdx.models.train import predict_dataset
from rubdx.classes import CLASSES
from rubdx.commands.cli import compose
from rubdx.dataset import Dataset
from rubdx.atomic import write_atomic

SNRS_DB = (20, 10, 0, -5)
NARROW_SPEED = "speed_hz=[28.0,42.0]"


def reliability_table(y: np.ndarray, proba: np.ndarray, bins: int = 10) -> pd.DataFrame:
    """Reliability diagram as a table: per equal-width bin of the top probability, the records in
    it, their mean top probability (confidence) and the share classified right (accuracy)."""
    conf = proba.max(axis=1)
    correct = proba.argmax(axis=1) == y
    edges = np.linspace(0, 1, bins + 1)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (conf > lo) & (conf <= hi)
        rows.append({"bin": f"{lo:.1f}-{hi:.1f}", "n": int(sel.sum()),
                     "confidence": float(conf[sel].mean()) if sel.any() else np.nan,
                     "accuracy": float(correct[sel].mean()) if sel.any() else np.nan})
    return pd.DataFrame(rows)


def expected_calibration_error(y: np.ndarray, proba: np.ndarray, bins: int = 10) -> float:
    """ECE over equal-width bins of the top probability (Guo et al., ICML 2017):
    sum over bins of (records in bin / records) * |accuracy - confidence|."""
    t = reliability_table(y, proba, bins)
    used = t["n"] > 0
    return float((t["n"][used] / len(y) * (t["accuracy"][used] - t["confidence"][used]).abs()).sum())


def markdown_table(frame: pd.DataFrame, index: bool = True) -> str:
    """A pipe table of ``frame`` with floats to 3 decimals (no extra dependency)."""
    frame = frame.reset_index() if index else frame
    def cell(v) -> str:
        return f"{v:.3f}" if isinstance(v, (float, np.floating)) and np.isfinite(v) else ("" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v))
    head = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def publish(text: str, out: Path | None) -> None:
    """Print a benchmark's ``text`` and, with ``out``, write it there atomically."""
    print(text)
    if out:
        from rubdx.atomic import save_text_atomic

        save_text_atomic(out, text)


def _dataset(work: Path, name: str, n: int, seed: int, *overrides: str) -> Path:
    out = work / name
    return generate(compose("generate", [f"out={out}", f"n_per_class={n}", f"seed={seed}", "workers=2",
                                         "records_per_part=64", *overrides]), log=print)


def _score(model, data: Dataset, signals: np.ndarray | None = None) -> dict:
    if signals is None:
        proba = predict_dataset(model, data)
    else:
        frame = data.frame()
        frame["signal"] = list(signals)
        proba = np.vstack([model.predict_proba(frame.iloc[i: i + 256]) for i in range(0, len(frame), 256)])
    y = data.records["label_id"].to_numpy()
    m = _metrics(y, proba, data.records["record_id"].to_numpy())
    m["reliability"] = reliability_table(y, proba)
    return m


def _metrics(y: np.ndarray, proba: np.ndarray, record_ids: np.ndarray, refused: np.ndarray | None = None) -> dict:
    """``classification_metrics`` with the macro-F1's 95 % interval and the ECE; the records'
    ids and probabilities kept for ``predictions_frame``. ``refused``: the records `predict` gave
    no label (an error row): read as -1, a miss of their true class in every F1 (their uniform
    probabilities still enter the log-loss and the ECE)."""
    m = classification_metrics(y, proba)
    read = proba.argmax(axis=1)
    if refused is not None and np.any(refused):
        read = np.where(refused, -1, read)
        f1 = f1_per_class(y, read)
        m["macro_f1"] = float(f1.mean())
        m.update({f"f1_{c}": float(v) for c, v in zip(CLASSES, f1)})
    m["refused"] = int(np.sum(read < 0))
    m["macro_f1_low"], m["macro_f1_high"] = macro_f1_interval(y, read)
    m["ece"] = expected_calibration_error(y, proba)
    m["labels"] = (np.asarray(y), read)  # true and read (-1: refused), for the paired comparison
    m["records"] = (np.asarray(record_ids), np.asarray(proba, float))
    return m


def predictions_frame(results: dict[str, dict]) -> pd.DataFrame:
    """One row per condition and record of a model's ``results`` (condition -> ``_metrics``):
    ``condition, record_id, label_id, read_id`` (-1: `predict` gave the record no label) and the
    probabilities ``p_<class>`` (uniform for a refused record)."""
    parts = []
    for cond, m in results.items():
        ids, proba = m["records"]
        y, read = m["labels"]
        parts.append(pd.DataFrame({"condition": cond, "record_id": ids, "label_id": y, "read_id": read,
                                   **{f"p_{c}": proba[:, i] for i, c in enumerate(CLASSES)}}))
    return pd.concat(parts, ignore_index=True)


def compare_predictions(a: pd.DataFrame, b: pd.DataFrame, names: tuple[str, str] = ("A", "B")) -> pd.DataFrame:
    """Two models' ``predictions_frame``s set against each other on the same records, per
    condition (in ``a``'s order; conditions both hold): n, each model's macro-F1, A minus B with its
    paired 95 % interval (``macro_f1_difference_interval``) and the records only one of them reads
    wrong. Refuses frames whose records or true labels differ in a condition, and two equal names."""
    if names[0] == names[1]:
        raise ValueError(f"compare_predictions: two models named {names[0]!r}; name them apart")
    rows = []
    for cond in a["condition"].drop_duplicates():
        x, z = a[a["condition"] == cond], b[b["condition"] == cond]
        if z.empty:
            continue
        if len(x) != len(z) or (x["record_id"].to_numpy() != z["record_id"].to_numpy()).any() \
                or (x["label_id"].to_numpy() != z["label_id"].to_numpy()).any():
            raise ValueError(f"compare_predictions: {cond!r} holds other records or labels in the two frames")
        y, ra, rb = (x["label_id"].to_numpy(), x["read_id"].to_numpy(), z["read_id"].to_numpy())
        fa, fb = (float(f1_per_class(y, r).mean()) for r in (ra, rb))
        low, high = macro_f1_difference_interval(y, ra, rb)
        rows.append({"condition": cond, "n": len(y), names[0]: round(fa, 3), names[1]: round(fb, 3),
                     f"{names[0]} - {names[1]}": f"{fa - fb:+.3f} ({low:+.3f} to {high:+.3f})",
                     f"wrong only by {names[0]}": int(((ra != y) & (rb == y)).sum()),
                     f"wrong only by {names[1]}": int(((rb != y) & (ra == y)).sum())})
    if not rows:
        raise ValueError("compare_predictions: the two frames share no condition")
    return pd.DataFrame(rows).set_index("condition")


def paired_to_best(wide: pd.DataFrame, readings: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]) -> pd.DataFrame:
    """Per condition (rows of ``wide``, macro-F1 per model column) and model: ``best`` for the
    condition's best model, else the model's macro-F1 minus the best's with its paired 95 % interval
    (``macro_f1_difference_interval`` on the same records: ``readings[model][condition]`` = (true,
    read) class ids); a last row counts the conditions where the model is the best or its interval
    reaches 0 (it cannot be told from the best)."""
    frame = pd.DataFrame(index=wide.index, columns=wide.columns, dtype=object)
    level = dict.fromkeys(wide.columns, 0)
    for cond in wide.index:
        best = wide.loc[cond].idxmax()
        y, read_best = readings[best][cond]
        for model in wide.columns:
            if model == best:
                frame.at[cond, model] = "best"
                level[model] += 1
                continue
            low, high = macro_f1_difference_interval(y, readings[model][cond][1], read_best)
            frame.at[cond, model] = f"{wide.at[cond, model] - wide.at[cond, best]:+.3f} ({low:+.3f} to {high:+.3f})"
            level[model] += high >= 0.0
    counts = pd.DataFrame([{m: f"{level[m]} of {len(wide.index)}" for m in wide.columns}],
                          index=["**level with the best**"])
    out = pd.concat([frame, counts])
    out.index.name = "condition"
    return out


def _predict_table(model, data_dir: Path, speed: str = "given") -> pd.DataFrame:
    cfg = compose("predict", ["model=unused", f"input={data_dir}", "out=unused.csv"])  # predict's default margins
    return classify(model, prepare_dataset_rows(data_dir, model.domain, speed), margins(cfg))


def _predict_score(model, data_dir: Path, speed: str = "given") -> tuple[dict, float]:
    """Metrics of `predict` on a DATASET (resampled to the model's rate; with the records' speeds
    or, ``speed="estimated"``, speeds estimated from the signals) and the share flagged."""
    table = _predict_table(model, data_dir, speed)
    y = Dataset(data_dir).records["label_id"].to_numpy()
    proba = np.nan_to_num(table[[f"p_{c}" for c in CLASSES]].to_numpy(), nan=0.25)  # error rows: uniform...
    m = _metrics(y, proba, table["record_id"].to_numpy(), (table["status"] != "ok").to_numpy())  # ...and wrong
    flagged = float(table["out_of_domain"].astype(bool).mean())
    return m, flagged


def _reliability_wide(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per bin, one column per model: "accuracy / confidence (n)"."""
    out = pd.DataFrame({"top probability": next(iter(tables.values()))["bin"]})
    for name, t in tables.items():
        out[name] = [f"{a:.2f} / {c:.2f} ({n})" if n else "" for a, c, n in
                     zip(t["accuracy"], t["confidence"], t["n"])]
    return out


README_BEGIN = "<!-- evaluation-protocol:begin -->"
README_END = "<!-- evaluation-protocol:end -->"


def _interval_text(low: float, high: float) -> str:
    return f"{low:.3f}-{high:.3f}"


def macro_f1_frame(wide: pd.DataFrame, intervals: pd.DataFrame | None = None,
                   sizes: pd.Series | None = None) -> pd.DataFrame:
    """Conditions x models as text, and each model's worst case; with ``intervals`` (the same shape,
    ``_interval_text`` cells) each value followed by its 95 % interval, with ``sizes`` (records per
    condition) an ``n`` column first."""
    def cell(cond: str, model: str) -> str:
        return f"{wide.at[cond, model]:.3f}" + (f" ({intervals.at[cond, model]})" if intervals is not None else "")

    frame = pd.DataFrame({m: [cell(c, m) for c in wide.index] for m in wide.columns}, index=wide.index)
    if sizes is not None:
        frame.insert(0, "n", [str(int(sizes[c])) for c in wide.index])
    worst = {m: f"**{wide[m].min():.3f}** ({wide[m].idxmin()})" for m in wide.columns}
    frame = pd.concat([frame, pd.DataFrame([worst], index=["**worst case**"])]).fillna("")
    frame.index.name = "condition"
    return frame


PAIRED_HEADING = ("Each model against the condition's best, on the same records (macro-F1 difference, paired "
                  "bootstrap 95 % interval; an interval that reaches 0 cannot tell the model from the best):")


def readme_table(wide: pd.DataFrame, command: str, intervals: pd.DataFrame | None = None,
                 sizes: pd.Series | None = None, paired: pd.DataFrame | None = None) -> str:
    """The macro-F1 table for the README (``macro_f1_frame``) under the command that measured it,
    and with ``paired`` (``paired_to_best``) the models against each condition's best."""
    lines = [f"`{command}`:", "", markdown_table(macro_f1_frame(wide, intervals, sizes))]
    return "\n".join(lines + (["", PAIRED_HEADING, "", markdown_table(paired)] if paired is not None else []))


def write_readme_block(path: Path, text: str) -> None:
    """Replace what lies between the README's evaluation markers with ``text`` (atomically)."""
    from rubdx.atomic import save_text_atomic

    doc = path.read_text()
    if doc.count(README_BEGIN) != 1 or doc.count(README_END) != 1:
        raise SystemExit(f"{path}: needs one {README_BEGIN} and one {README_END} line")
    head, rest = doc.split(README_BEGIN)
    _, tail = rest.split(README_END)
    save_text_atomic(path, f"{head}{README_BEGIN}\n{text}\n{README_END}{tail}")


TORCH_PINNED = "model.threads=1"  # a torch model's sums differ in their last bits between thread counts,
#                                  which moved the CNN's figures by up to 0.005 (session 14): one thread
#                                  unless --train-override says otherwise, so the table reproduces anywhere


def _overrides_for(model: str, overrides: list[str], kind: str = "sklearn") -> list[str]:
    """The ``--train-override`` items for ``model`` of conf/model ``kind``: plain ones, and
    ``MODEL:KEY=VALUE`` ones of its name; for a torch model, TORCH_PINNED unless they set its key."""
    out = []
    for o in overrides:
        name, sep, rest = o.partition(":")
        if sep and "=" not in name:
            if name == model:
                out.append(rest)
        else:
            out.append(o)
    key = TORCH_PINNED.split("=")[0] + "="
    if kind == "torch" and not any(o.startswith(key) for o in out):
        out.append(TORCH_PINNED)
    return out


def main() -> None:
    sys.stdout.reconfigure(line_buffering=True)  # progress lines reach a redirected log as they happen
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, help="where the datasets, the MLflow store and predictions/ live")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("A_CSV", "B_CSV"), help="set two models' "
                    "WORK/predictions/NAME.csv against each other, paired, and print the table (nothing else runs)")
    ap.add_argument("--n-train", type=int, default=200)
    ap.add_argument("--n-test", type=int, default=50)
    ap.add_argument("--n-test-in-distribution", type=int, default=250, help="records per class of the "
                    "in-distribution set, which the noise conditions and the estimated speed reuse")
    ap.add_argument("--models", default="logreg,svm,rf,hgb")
    ap.add_argument("--out", type=Path, default=None, help="the results table (default WORK/evaluation.md; the "
                    "README's run writes benchmarks/results/evaluation_current.md)")
    ap.add_argument("--train-override", nargs="*", default=[], help="extra `rubdx train` overrides, e.g. "
                    "augment.noise_copies=2; NAME:KEY=VALUE applies to model NAME only (cnn1d:model.threads=1)")
    ap.add_argument("--readme", type=Path, default=None, help="also write the macro-F1 table between the "
                    f"{README_BEGIN} / {README_END} lines of this file (README.md)")
    args = ap.parse_args()
    if args.compare:
        a, b = args.compare
        names = (a.stem, b.stem) if a.stem != b.stem else (str(a.with_suffix("")), str(b.with_suffix("")))
        print(markdown_table(compare_predictions(pd.read_csv(a), pd.read_csv(b), names)))
        return
    if args.work is None:
        ap.error("--work is needed (or --compare A_CSV B_CSV)")
    work = args.work
    if args.out is None:
        args.out = work / "evaluation.md"
    work.mkdir(parents=True, exist_ok=True)
    store = f"sqlite:///{(work / 'mlflow.db').resolve()}"
    t0 = time.perf_counter()
    train_dir = _dataset(work, "train", args.n_train, 0)
    narrow_dir = _dataset(work, "train_narrow_speed", args.n_train, 10, NARROW_SPEED)
    tests = {
        "in distribution": _dataset(work, "test", args.n_test_in_distribution, 1),
        "speed 20-26 Hz (trained 28-42)": _dataset(work, "test_slow", args.n_test, 2, "speed_hz=[20.0,26.0]"),
        "speed 44-50 Hz (trained 28-42)": _dataset(work, "test_fast", args.n_test, 3, "speed_hz=[44.0,50.0]"),
        "9 blades": _dataset(work, "test_9_blades", args.n_test, 4, "n_blades=9"),
        "16 blades": _dataset(work, "test_16_blades", args.n_test, 5, "n_blades=16"),
        "casing mode 6-8 kHz": _dataset(work, "test_casing_6_8k", args.n_test, 6,
                                        "randomize.casing_mode_hz=[6000.0,8000.0]"),
        "25.6 kHz via predict": _dataset(work, "test_25k6", args.n_test, 7, "fs_hz=25600.0"),
        "0.5 s records": _dataset(work, "test_0s5", args.n_test, 8, "duration_s=0.5"),
        "0.25 s records": _dataset(work, "test_0s25", args.n_test, 9, "duration_s=0.25"),
    }
    print(f"datasets ready in {time.perf_counter() - t0:.0f} s")
    rows = []
    readings: dict[str, dict] = {}
    reliability: dict[str, pd.DataFrame] = {}
    mlflow.set_tracking_uri(store)
    trained: dict[str, tuple[str, str]] = {}

    def trained_uris(name: str) -> tuple[str, str]:
        """(model URI, narrow-speed model URI) of a conf/model name, trained once per run."""
        if name not in trained:
            kind = compose("train", [f"model={name}"])["model"]["kind"]
            trained[name] = tuple(train(compose("train", [f"data={d}", f"model={name}", f"tracking_uri={store}",
                                                          "experiment=rubdx-evaluation-train",
                                                          *_overrides_for(name, args.train_override, kind)]))
                                  for d in (train_dir, narrow_dir))
        return trained[name]

    for name in args.models.split(","):
        if "+" in name:  # an ensemble of models trained here (rubdx predict model=[A,B])
            members = [trained_uris(m) for m in name.split("+")]
            uri, narrow_uri = (",".join(u[i] for u in members) for i in (0, 1))
            model = EnsembleModel([load_model(u[0], store) for u in members])
            narrow = EnsembleModel([load_model(u[1], store) for u in members])
        else:
            uri, narrow_uri = trained_uris(name)
            model, narrow = load_model(uri, store), load_model(narrow_uri, store)
        results: dict[str, dict] = {}
        data = Dataset(tests["in distribution"])
        results["in distribution"] = _score(model, data)
        results["in distribution"]["ood_flagged"] = _predict_score(model, tests["in distribution"])[1]
        rng = np.random.default_rng(2024)
        clean = data.signals()
        for snr in SNRS_DB:
            results[f"noise SNR {snr} dB"] = _score(model, data, add_noise_at_snr(clean, snr, rng))
        for cond in ("speed 20-26 Hz (trained 28-42)", "speed 44-50 Hz (trained 28-42)"):
            results[cond], flagged = _predict_score(narrow, tests[cond])
            results[cond]["ood_flagged"] = flagged
        for cond in ("9 blades", "16 blades", "casing mode 6-8 kHz"):  # through predict, for its flag
            results[cond], flagged = _predict_score(model, tests[cond])
            results[cond]["ood_flagged"] = flagged
        for cond in ("0.5 s records", "0.25 s records"):  # shorter than predict's window: scored directly
            results[cond] = _score(model, Dataset(tests[cond]))
        results["25.6 kHz via predict"], flagged = _predict_score(model, tests["25.6 kHz via predict"])
        results["25.6 kHz via predict"]["ood_flagged"] = flagged
        results["speed estimated by predict"], flagged = _predict_score(model, tests["in distribution"], "estimated")
        results["speed estimated by predict"]["ood_flagged"] = flagged
        mlflow.set_experiment("rubdx-evaluation")
        with mlflow.start_run(run_name=f"protocol {name}"):
            mlflow.log_params({"model": name, "model_uri": uri, "train_overrides": " ".join(args.train_override), "narrow_speed_model_uri": narrow_uri,
                               "train": str(train_dir), "n_train_per_class": args.n_train,
                               "n_test_per_class": args.n_test,
                               "n_test_in_distribution_per_class": args.n_test_in_distribution})
            reliability[name] = results["in distribution"]["reliability"]
            mlflow.log_table(reliability[name], artifact_file="reliability_in_distribution.json")
            predictions = work / "predictions" / f"{name}.csv"
            write_atomic(predictions, lambda tmp: predictions_frame(results).to_csv(tmp, index=False))
            mlflow.log_artifact(str(predictions), artifact_path="predictions")
            for cond, m in results.items():
                key = "".join(ch if ch.isalnum() else "_" for ch in cond).strip("_")
                mlflow.log_metrics({f"{key}.macro_f1": m["macro_f1"], f"{key}.macro_f1_low": m["macro_f1_low"],
                                    f"{key}.macro_f1_high": m["macro_f1_high"],
                                    **{f"{key}.f1_{c}": m[f"f1_{c}"] for c in CLASSES},
                                    **({f"{key}.ece": m["ece"]} if "ece" in m else {}),
                                    **({f"{key}.ood_flagged": m["ood_flagged"]} if "ood_flagged" in m else {}),
                                    f"{key}.refused": m["refused"]})
        for cond, m in results.items():
            rows.append({"model": name, "condition": cond, "n": m["n"], "macro_f1": m["macro_f1"],
                         "interval_95": _interval_text(m["macro_f1_low"], m["macro_f1_high"]),
                         **{f"f1_{c}": m[f"f1_{c}"] for c in CLASSES}, "ece": m.get("ece", np.nan),
                         "ood_flagged": m.get("ood_flagged", np.nan), "refused": m["refused"]})
        readings[name] = {cond: m["labels"] for cond, m in results.items()}
        print(pd.DataFrame(rows).tail(len(results)).to_string(index=False))
    table = pd.DataFrame(rows)
    wide = table.pivot(index="condition", columns="model", values="macro_f1").reindex(list(results))
    wide = wide[args.models.split(",")]
    intervals = table.pivot(index="condition", columns="model", values="interval_95").reindex(list(results))
    sizes = table.drop_duplicates("condition").set_index("condition")["n"].reindex(list(results))
    paired = paired_to_best(wide, readings) if len(wide.columns) > 1 else None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    command = (f".venv/bin/python benchmarks/evaluation_protocol.py --work {work} --n-train {args.n_train} "
               f"--n-test {args.n_test} --n-test-in-distribution {args.n_test_in_distribution} --models {args.models}"
               + (f" --train-override {' '.join(args.train_override)}" if args.train_override else ""))
    lines = ["# Evaluation protocol", "", f"`{command}` ({time.perf_counter() - t0:.0f} s).", "",
             "Macro-F1 per condition (rows) and model (columns), each with its 95 % interval from the test "
             "set's size (stratified bootstrap) and the records it was scored on:", "",
             markdown_table(macro_f1_frame(wide, intervals, sizes)), "",
             *([PAIRED_HEADING, "", markdown_table(paired), ""] if paired is not None else []),
             "Every number, with per-class F1, calibration (ECE, in distribution) and the share of records "
             "`predict` flags out of the training domain:", "", markdown_table(table, index=False), "",
             "Reliability in distribution: per bin of the top probability, accuracy / mean confidence "
             "(records in the bin); a calibrated model has accuracy = confidence:", "",
             markdown_table(_reliability_wide(reliability), index=False), ""]
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    if args.readme:
        write_readme_block(args.readme, readme_table(wide, command, intervals, sizes, paired))
        print(f"wrote the table into {args.readme}")


if __name__ == "__main__":
    main()
