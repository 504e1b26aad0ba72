"""A per-slot (DeepSets) contact-fraction model against the product's regressor, on the same rows
(issue 15; design and first figures: benchmarks/results/severity.md, "Tried, not yet built").

The product's regressor reads each band's slot statistics sorted and squeezed into 10 slot
quantiles (``features.envelope_slots``), a fixed length for any blade count. This model reads
every blade slot with one shared network (``features.slot_inputs``, unsorted) and
pools over the slots (Zaheer et al. 2017, "Deep Sets"), so it needs no squeeze. Both train on the
same rows: the rub records of ``--train`` (every one, not a 70 % split), each clean plus the
noisy copies of conf/train.yaml (4 at U(-10, 20) dB, 2 more at U(-10, 0) dB), with the same noise.
Reported per test set: fraction MAE, Spearman, blades within one, for the regressor, the per-slot
model (mean of ``--seeds`` networks) and the mean of their fractions; paired bootstrap intervals of
the differences against the regressor.

    .venv/bin/python benchmarks/per_slot_severity.py --work /tmp/ps --train data/rig \\
        --test "seed 7=data/rig_seed7" --test "16 blades=data/b16" --snr 0 -5

Not a test: minutes of feature extraction and training (inputs cached in ``--work``).
"""
from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from rubdx.cores import usable_cores
from rubdx.dataset import Dataset
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.features.envelope_slots import profile_and_slots
from rubdx.features.slot_inputs import slot_inputs_of
from rubdx.features.transformer import CasingFeatures
from rubdx.models.metrics import severity_metrics
from rubdx.models.severity import RUB_IDS, UNREAD_FEATURES
from rubdx.models.slot_net import EPOCHS, SlotNet, fit_slot_net, mean_estimate

BAND_HZ = (1000.0, 8000.0)  # conf/features/default.yaml envelope_band_hz: the regressors' casing band
COPIES = ((4, (-10.0, 20.0), 7), (2, (-10.0, 0.0), 8))  # conf/train.yaml augment: (copies, SNR dB, stream)


def record_inputs(signals, fs_hz, speed_hz, n_blades, feats: CasingFeatures, keep: np.ndarray):
    """Per record: the regressor's inputs (features without UNREAD_FEATURES, then the severity profile
    with readings) and the per-slot inputs; threads over the cores (FFTs and numba release the GIL)."""
    frame = pd.DataFrame({"signal": list(signals), "fs_hz": fs_hz, "speed_hz": speed_hz, "n_blades": n_blades})
    F = feats.transform(frame)[:, keep]

    def one(i: int):
        x, fs, sp, n = np.asarray(signals[i], float), float(fs_hz[i]), float(speed_hz[i]), int(n_blades[i])
        band = (BAND_HZ[0], min(BAND_HZ[1], 0.5 * fs))
        profile, sr = profile_and_slots(x, fs, sp, n, band)
        return profile, slot_inputs_of(sr, n)

    with ThreadPoolExecutor(usable_cores()) as pool:
        got = list(pool.map(one, range(len(frame))))
    return (np.column_stack([F, np.stack([g[0] for g in got])]), [g[1][0] for g in got],
            np.stack([g[1][1] for g in got]))


def rub_rows(path: Path) -> tuple[Dataset, pd.DataFrame]:
    data = Dataset(path)
    rows = data.records[data.records["label_id"].isin(RUB_IDS)]
    return data, rows


def inputs_of(path: Path, snr_db: list[float | None], feats, keep, cache: Path, fs_hz: float,
              seed: int = 0) -> dict:
    """{snr or None: (X, slots, record, truth frame)} of the rub records of ``path``, resampled to
    ``fs_hz`` (the training records' rate, as ``rubdx predict`` does) and noisy at each SNR (one
    draw per SNR, seeded), cached in ``cache``."""
    from rubdx.models.predict import _resample

    if cache.exists():
        return pd.read_pickle(cache)
    data, rows = rub_rows(path)
    frame = data.frame(rows)
    clean = np.stack([_resample(np.asarray(x, float), float(fs), fs_hz)
                      for x, fs in zip(frame["signal"], frame["fs_hz"])])
    frame["fs_hz"] = fs_hz
    out = {}
    for snr in snr_db:
        rng = np.random.default_rng([seed, 2000 + int(snr or 0)])
        sig = clean if snr is None else add_noise_at_snr(clean, float(snr), rng)
        out[snr] = (*record_inputs(sig, frame["fs_hz"].to_numpy(), frame["speed_hz"].to_numpy(),
                                   frame["n_blades"].to_numpy(), feats, keep), rows.reset_index(drop=True))
    pd.to_pickle(out, cache)
    return out


def training_inputs(path: Path, feats, keep, cache: Path, seed: int = 0):
    """The rub records of ``path`` clean and with COPIES' noisy copies: (X, slots, record, truth)."""
    if cache.exists():
        return pd.read_pickle(cache)
    data, rows = rub_rows(path)
    frame = data.frame(rows)
    clean = np.stack(frame["signal"].to_numpy())
    meta = [frame[c].to_numpy() for c in ("fs_hz", "speed_hz", "n_blades")]
    parts = [record_inputs(clean, *meta, feats, keep)]
    for copies, (lo, hi), stream in COPIES:
        rng = np.random.default_rng([seed, stream])
        for _ in range(copies):
            noisy = add_noise_at_snr(clean, rng.uniform(lo, hi, len(clean)), rng)
            parts.append(record_inputs(noisy, *meta, feats, keep))
    truth = pd.concat([rows.reset_index(drop=True)] * len(parts), ignore_index=True)
    out = (np.vstack([p[0] for p in parts]), [s for p in parts for s in p[1]], np.vstack([p[2] for p in parts]), truth)
    pd.to_pickle(out, cache)
    return out


def regressor_features(path: Path) -> tuple[CasingFeatures, np.ndarray, float]:
    """(the casing features, fitted on a rub record of the DATASET ``path``; the columns the
    regressor reads, without UNREAD_FEATURES; the records' rate in Hz)."""
    feats = CasingFeatures(envelope_band_hz=BAND_HZ, speed=True)
    data, rows = rub_rows(path)
    feats.fit(data.frame(rows.iloc[:1]))
    names = list(feats.get_feature_names_out())
    return feats, np.array([i for i, nm in enumerate(names) if nm not in UNREAD_FEATURES]), float(rows["fs_hz"].iloc[0])


def train_net(slots, record, truth: pd.DataFrame, seed: int, epochs: int = EPOCHS) -> SlotNet:
    """One network on the training rows (``models.slot_net.fit_slot_net``)."""
    return fit_slot_net(slots, record, truth["contact_fraction"].to_numpy(), truth["blades_in_contact"].to_numpy(),
                        seed, epochs)


def _metrics(truth: pd.DataFrame, fraction: np.ndarray, count: np.ndarray) -> dict:
    return severity_metrics(truth["contact_fraction"].to_numpy(), fraction, truth["blades_in_contact"].to_numpy(),
                            np.maximum(np.rint(count), 1))


def _bootstrap(truth, a, b, n_boot: int = 2000, seed: int = 0) -> dict:
    """Paired bootstrap over the records of (b - a): fraction MAE and share within one, 95 % interval.
    ``a`` and ``b``: (fraction, count) estimates."""
    rng = np.random.default_rng(seed)
    f, k = truth["contact_fraction"].to_numpy(), truth["blades_in_contact"].to_numpy()
    err = [np.abs(e[0] - f) for e in (a, b)]
    hit = [np.abs(np.maximum(np.rint(e[1]), 1) - k) <= 1 for e in (a, b)]
    idx = rng.integers(0, len(f), (n_boot, len(f)))
    d_mae = err[1][idx].mean(1) - err[0][idx].mean(1)
    d_hit = hit[1][idx].mean(1) - hit[0][idx].mean(1)
    q = lambda v: (float(v.mean()), *np.quantile(v, [0.025, 0.975]))  # noqa: E731
    return {"d_mae": q(d_mae), "d_within_one": q(100 * d_hit)}


def _hgb():
    from sklearn.ensemble import HistGradientBoostingRegressor

    return HistGradientBoostingRegressor(max_iter=200, min_samples_leaf=5, random_state=0)  # severity.fit_regressors'


def oof_disagreement(X, slots, record, truth: pd.DataFrame, seeds, epochs: int, folds: int = 5) -> np.ndarray:
    """|per-slot - regressor| fraction of every training row from models fitted without its record
    (``folds`` folds grouped by ``record_id``: a record and its noisy copies held out together)."""
    from sklearn.model_selection import GroupKFold

    out = np.empty(len(truth))
    for fit, held in GroupKFold(folds).split(X, groups=truth["record_id"].to_numpy()):
        f_h = _hgb().fit(X[fit], truth["contact_fraction"].to_numpy()[fit]).predict(X[held])
        sub = truth.iloc[fit].reset_index(drop=True)
        nets = [train_net([slots[i] for i in fit], record[fit], sub, s, epochs) for s in seeds]
        f_s = mean_estimate(nets, [slots[i] for i in held], record[held])[0]
        out[held] = np.abs(f_s - f_h)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--train", type=Path, required=True, help="DATASET whose rub records train both models")
    ap.add_argument("--test", action="append", default=[], help="NAME=DATASET, repeatable")
    ap.add_argument("--snr", type=float, nargs="*", default=[], help="also each test set at these SNRs (dB)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--epochs", type=int, default=EPOCHS)
    ap.add_argument("--guard-quantile", type=float, default=None,
                    help="also a guarded mean: the regressor alone where the two disagree by more than this "
                         "quantile of their out-of-fold disagreement on the training rows (e.g. 0.99)")
    a = ap.parse_args()

    a.work.mkdir(parents=True, exist_ok=True)
    feats, keep, fs_hz = regressor_features(a.train)
    X, slots, record, truth = training_inputs(a.train, feats, keep, a.work / "train.pkl")
    print(f"training rows {len(truth)} ({len(truth) // 7} rub records x 7)", flush=True)
    hgb = _hgb().fit(X, truth["contact_fraction"].to_numpy())
    t0 = time.perf_counter()
    nets = [train_net(slots, record, truth, s, a.epochs) for s in a.seeds]
    print(f"{len(nets)} networks trained in {time.perf_counter() - t0:.0f} s (one thread each, one after another)")
    methods = ["per-slot", "mean of both"]
    limit = None
    if a.guard_quantile is not None:
        d = oof_disagreement(X, slots, record, truth, a.seeds, a.epochs)
        limit = float(np.quantile(d, a.guard_quantile))
        print(f"guard: out-of-fold disagreement median {np.median(d):.4f}, quantile {a.guard_quantile:g} "
              f"{limit:.4f}", flush=True)
        methods.append("guarded mean")
    print("| test set | n | regressor | " + " | ".join(methods) + " | "
          + " | ".join(f"{m} - regressor: MAE, within one" for m in methods) + " |")
    print("|---|---:|" + "---|" * (1 + 2 * len(methods)))
    for spec in a.test:
        name, path = spec.split("=", 1)
        sets = inputs_of(Path(path), [None, *a.snr], feats, keep, a.work / f"test_{name.replace(' ', '_')}.pkl",
                         fs_hz)
        for snr, (Xt, st, rt, tt) in sets.items():
            n = tt["n_blades"].to_numpy()
            f_h = hgb.predict(Xt)
            f_s, c_s = mean_estimate(nets, st, rt)
            f_m = 0.5 * (f_h + f_s)
            estimates = [(f_s, c_s), (f_m, f_m * n)]
            if limit is not None:
                f_g = np.where(np.abs(f_s - f_h) <= limit, f_m, f_h)
                estimates.append((f_g, f_g * n))
            h = (f_h, f_h * n)
            cells = []
            for e in (h, *estimates):
                r = _metrics(tt, *e)
                cells.append(f"{r['fraction_mae']:.4f} / {r['fraction_spearman']:.3f} / "
                             f"{100 * r['blades_within_one']:.1f} %")
            for e in estimates:
                bs = _bootstrap(tt, h, e)
                cells.append("{:+.4f} [{:+.4f}, {:+.4f}], {:+.1f} [{:+.1f}, {:+.1f}]".format(
                    *bs["d_mae"], *bs["d_within_one"]))
            label = name if snr is None else f"{name}, {snr:g} dB"
            print(f"| {label} | {len(tt)} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
