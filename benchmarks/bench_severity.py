"""Severity estimates against the truth (issue 15): contact-fraction MAE and rank correlation, the
share of blade counts within one blade, and the rub work per revolution's rank correlation and
median error factor, over the rub records of labelled DATASETs, through
``rubdx predict``'s own path (``models.predict.classify``), clean and with white noise.

    .venv/bin/python benchmarks/bench_severity.py --model URI [--tracking-uri URI] \\
        --data NAME=DIR [NAME=DIR ...] [--snr 10 0 -5] [--against URI] [--without-slot-nets] [--without-count-rule]
        [--out benchmarks/results/severity.md]

Noise is added to each prepared window at the SNR relative to the window's own RMS
(``datagen.sensor.add_noise_at_snr``), seeded, for the first DATASET only (the in-distribution one).
Metrics over the records whose true label is a rub (``metrics.severity_metrics``); a rub record
read as normal or unbalance has an estimate of 0 by the label rule, and counts as such.
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def noisy_preps(preps: list, snr_db: float, seed: int) -> list:
    """Copies of prepared recordings (``models.predict.Prepared``) with white noise ``snr_db`` below
    each window's own RMS (``datagen.sensor.add_noise_at_snr``), seeded by ``seed`` and the SNR."""
    from rubdx.datagen.sensor import add_noise_at_snr

    rng = np.random.default_rng([seed, int(snr_db * 10) + 1000])
    noisy = copy.deepcopy(preps)
    for p in noisy:
        if p.windows is not None:
            p.windows = add_noise_at_snr(p.windows, snr_db, rng)
    return noisy


def rows_metrics(table: pd.DataFrame, truth: pd.DataFrame) -> dict:
    from rubdx.models.metrics import severity_metrics, work_metrics

    m = table.merge(truth[["record_id", "label", "contact_fraction", "blades_in_contact", "n_blades",
                           *[c for c in ("rub_work_j_per_rev",) if c in truth.columns]]],
                    on="record_id", suffixes=("", "_true"))
    rub = m[m["label_true"].isin(["light_rub", "severe_rub"]) & (m["status"] == "ok")]
    truth_f, est_f = rub["contact_fraction"].to_numpy(float), rub["est_contact_fraction"].to_numpy(float)
    truth_b, est_b = rub["blades_in_contact"].to_numpy(float), rub["est_blades_in_contact"].to_numpy(float)
    out = severity_metrics(truth_f, est_f, truth_b, est_b)
    n = rub["n_blades"].to_numpy(float)
    bound = count_follows_fraction(truth_f, est_f, truth_b, n)
    from_fraction = np.where(est_f > 0, np.maximum(1.0, np.rint(est_f * n)), 0.0)  # 0: read as no rub
    within = np.abs(from_fraction - truth_b) <= 1
    out["fraction_count_within_one"] = float(np.mean(within)) if len(rub) else np.nan
    read = rub[rub["est_rub_work_j_per_rev"] > 0] if "rub_work_j_per_rev" in rub.columns else rub.iloc[:0]
    if len(read) > 2:  # over the rub records read as a rub (the others' estimate is 0 by the label rule)
        out.update(work_metrics(read["rub_work_j_per_rev"].to_numpy(float), read["est_rub_work_j_per_rev"].to_numpy(float)))
    return {"n_rub": len(rub), **{k: round(v, 3) for k, v in out.items()},
            **severity_intervals(truth_f, est_f, out["blades_within_one"]), **{k: round(v, 2) for k, v in bound.items()}}


def count_follows_fraction(fraction_true: np.ndarray, fraction_est: np.ndarray, blades_true: np.ndarray,
                           n_blades: np.ndarray) -> dict[str, float]:
    """How far the blade count can be right, given the fraction: ``count_is_fraction``, the share of
    rub records whose true count is the fraction's worth of blades, max(1, rint(f N)) (a steady rub
    on k of N blades has f = k / N); and ``fraction_err_p85_x_n``, the 85th percentile of
    |fraction error| x N. Where the first is near 1, a count within one blade is a fraction within
    about 1.5 / N, so 85 % of counts within one needs the second at or below about 1.5."""
    n = np.asarray(n_blades, float)
    if len(n) == 0:
        return {"count_is_fraction": float("nan"), "fraction_err_p85_x_n": float("nan")}
    steady = np.asarray(blades_true, float) == np.maximum(1.0, np.rint(np.asarray(fraction_true, float) * n))
    err = np.abs(np.asarray(fraction_est, float) - np.asarray(fraction_true, float)) * n
    return {"count_is_fraction": float(steady.mean()), "fraction_err_p85_x_n": float(np.quantile(err, 0.85))}


def paired_difference(table: pd.DataFrame, other: pd.DataFrame, truth: pd.DataFrame, n_boot: int = 2000,
                      seed: int = 0) -> dict[str, str]:
    """``table`` minus ``other`` (two models' predictions of the same records), paired over the rub
    records both read: the fraction's MAE and the share of blade counts within one (points), each
    the difference and its 95 % bootstrap interval (``n_boot`` resamples of the records, seeded)."""
    rub = truth[truth["label"].isin(["light_rub", "severe_rub"])].set_index("record_id")
    a, b = (t[t["status"] == "ok"].set_index("record_id") for t in (table, other))
    ids = rub.index.intersection(a.index).intersection(b.index)
    f, k = rub.loc[ids, "contact_fraction"].to_numpy(float), rub.loc[ids, "blades_in_contact"].to_numpy(float)
    err = [np.abs(t.loc[ids, "est_contact_fraction"].to_numpy(float) - f) for t in (a, b)]
    hit = [100.0 * (np.abs(t.loc[ids, "est_blades_in_contact"].to_numpy(float) - k) <= 1) for t in (a, b)]
    idx = np.random.default_rng(seed).integers(0, len(ids), (n_boot, len(ids)))
    out = {}
    for name, (x, y), fmt in (("d_mae", err, "{:+.4f}"), ("d_within_one", hit, "{:+.1f}")):
        d = x[idx].mean(1) - y[idx].mean(1)
        lo, hi = np.quantile(d, [0.025, 0.975])
        out[name] = f"{fmt.format(x.mean() - y.mean())} [{fmt.format(lo)}, {fmt.format(hi)}]"
    return out


def severity_intervals(fraction_true: np.ndarray, fraction_est: np.ndarray, within_one: float) -> dict[str, str]:
    """95 % intervals from the number of rub records: the fraction's MAE (a mean of independent
    absolute errors: +- 1.96 sd / sqrt(n)) and ``within_one``, the share of blade counts within one
    (``metrics.severity_metrics``), by Wilson's (``models.metrics.proportion_interval``)."""
    from rubdx.models.metrics import proportion_interval

    n = len(fraction_true)
    if n < 2:
        return {"fraction_mae_95": "", "blades_within_one_95": ""}
    err = np.abs(fraction_true - fraction_est)
    half = 1.96 * err.std(ddof=1) / np.sqrt(n)
    low, high = proportion_interval(int(round(within_one * n)), n)
    return {"fraction_mae_95": f"{err.mean() - half:.3f}-{err.mean() + half:.3f}",
            "blades_within_one_95": f"{low:.3f}-{high:.3f}"}


def comparison_conditions(noisy: Path, snr: str, clean: str, domain, seed: int):
    """(folder, SNR in dB or None, truth records, prepared recordings) per condition of the
    comparison benchmarks: ``noisy`` clean and at each SNR of the comma list ``snr``
    (``noisy_preps``), then each folder of the comma list ``clean`` as it is; each DATASET is
    prepared once for the model's ``domain`` (``models.predict.prepare_dataset_rows``)."""
    from rubdx.models.predict import prepare_dataset_rows

    conditions = [(noisy, None)] + [(noisy, float(v)) for v in snr.split(",") if v]
    conditions += [(Path(d), None) for d in clean.split(",") if d]
    prepared: dict[Path, list] = {}
    for folder, db in conditions:
        truth = pd.read_parquet(folder / "records.parquet")
        preps = prepared.setdefault(folder, prepare_dataset_rows(folder, domain))
        yield folder, db, truth, (preps if db is None else noisy_preps(preps, db, seed))


def table_macro_f1(table: pd.DataFrame, truth: pd.DataFrame) -> float:
    """Macro-F1 of a predictions table (``models.predict.classify``) against the DATASET's labels;
    a refused record counts as wrong."""
    from sklearn.metrics import f1_score

    from rubdx.classes import CLASSES

    t = table.merge(truth[["record_id", "label_id"]], on="record_id")
    proba = np.nan_to_num(t[[f"p_{c}" for c in CLASSES]].to_numpy(float), nan=0.25)
    return float(f1_score(t["label_id"], proba.argmax(1), average="macro", labels=np.arange(len(CLASSES))))


def main() -> None:
    from rubdx.commands.predict import margins
    from rubdx.commands.cli import compose
    from rubdx.models.loading import load_model
    from rubdx.models.predict import classify, prepare_dataset_rows

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--tracking-uri")
    ap.add_argument("--data", nargs="+", required=True, metavar="NAME=DIR")
    ap.add_argument("--snr", type=float, nargs="*", default=[10.0, 0.0, -5.0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--without-slot-nets", action="store_true",
                    help="read the model with its fraction regressor alone (its per-slot networks dropped)")
    ap.add_argument("--without-count-rule", action="store_true",
                    help="read the model's count as the fraction's worth of blades (its count rule dropped)")
    ap.add_argument("--against", metavar="URI", help="another model (a URI in the same store, or its directory) "
                    "read on the same records and noise (prepared for the first model's domain): the paired "
                    "differences of MAE and within one, this model minus that one")
    a = ap.parse_args()
    model = load_model(a.model, a.tracking_uri)
    other = None if a.against is None else load_model(a.against, a.tracking_uri)
    parts = model.severity_steps()
    if parts is not None and a.without_slot_nets:
        parts[1].slot_nets = None
    if parts is not None and a.without_count_rule:
        parts[1].count_rule = None
    limits = margins(compose("predict", ["model=x", "input=x", "out=x.csv"]))
    rows = []
    for k, item in enumerate(a.data):
        name, folder = item.split("=", 1)
        truth = pd.read_parquet(Path(folder) / "records.parquet")
        preps = prepare_dataset_rows(Path(folder), model.domain)
        for snr in [None] + ([] if k else a.snr):
            read = preps if snr is None else noisy_preps(preps, snr, a.seed)
            table = classify(model, read, limits)
            rows.append({"condition": name if snr is None else f"{name}, SNR {snr:g} dB",
                         **rows_metrics(table, truth)})
            if other is not None:
                rows[-1].update(paired_difference(table, classify(other, read, limits), truth))
            print(rows[-1], flush=True)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from evaluation_protocol import markdown_table, publish

    text = (f"`{' '.join(sys.argv)}`\n\n{markdown_table(pd.DataFrame(rows), index=False)}\n\n"
            "Over the rub records of each set; targets (issue 15): rank correlation >= 0.9, MAE <= 0.08, "
            "blades within one >= 85 %. `count_is_fraction`: the share whose true count is max(1, rint(fraction x "
            "blades)); `fraction_err_p85_x_n`: the 85th percentile of |fraction error| x blades (85 % within one "
            "needs about 1.5 or less: `count_follows_fraction`); `fraction_count_within_one`: the count read as the "
            "estimated fraction's worth of blades, max(1, rint(f x blades)), within one; `work_spearman`, "
            "`work_median_factor`: the rub work per revolution's rank correlation and median error factor over the rub "
            "records read as a rub (models since session 16).\n")
    publish(text, a.out)


if __name__ == "__main__":
    main()
