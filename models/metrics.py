"""Classification metrics in the class order of docs/contract.md, their sampling intervals, the severity
estimates' metrics (contact fraction, blade count, rub work: issue 15), and the
confusion-matrix figure."""
from __future__ import annotations

import numpy as np
from sklearn.metrics import accuracy_score, confusion_matrix, f1_score, log_loss, precision_recall_fscore_support

from rubdx.classes import CLASSES

WORK_FLOOR_J = 1e-9  # rub work per revolution read as at least this (J) before its log10: the simulated rubs' 1st
#                      percentile is 8e-5 J (paper_rig draw), so the floor only keeps a zero finite


def classification_metrics(y_true: np.ndarray, proba: np.ndarray) -> dict:
    """Per-class precision/recall/F1, macro-F1, accuracy, log-loss and the confusion matrix.

    y_true: class ids (0..3); proba: (n, 4) probabilities in CLASSES order."""
    y_true = np.asarray(y_true, dtype=int)
    proba = np.asarray(proba, dtype=float)
    labels = np.arange(len(CLASSES))
    y_pred = proba.argmax(axis=1)
    p, r, f, support = precision_recall_fscore_support(y_true, y_pred, labels=labels, zero_division=0)
    out = {
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "macro_f1": float(f1_score(y_true, y_pred, labels=labels, average="macro", zero_division=0)),
        "log_loss": float(log_loss(y_true, np.clip(proba, 1e-15, 1.0), labels=labels)),
        "n": int(len(y_true)),
    }
    for i, name in enumerate(CLASSES):
        out[f"precision_{name}"] = float(p[i])
        out[f"recall_{name}"] = float(r[i])
        out[f"f1_{name}"] = float(f[i])
        out[f"support_{name}"] = int(support[i])
    out["confusion_matrix"] = confusion_matrix(y_true, y_pred, labels=labels).tolist()
    return out


def f1_per_class(y_true: np.ndarray, y_pred: np.ndarray) -> np.ndarray:
    """F1 of each of CLASSES (0 for a class neither true nor read); a read of -1 is a record given
    no label, a miss of its true class and no false alarm of another (``macro_f1_interval``). Its
    mean is the macro-F1."""
    return f1_score(y_true, y_pred, labels=np.arange(len(CLASSES)), average=None, zero_division=0)


def macro_f1_interval(y_true: np.ndarray, y_pred: np.ndarray, level: float = 0.95, n_boot: int = 2000,
                      seed: int = 0) -> tuple[float, float]:
    """(low, high): the percentile interval of macro-F1 over CLASSES (F1 0 for a class neither true nor
    predicted, as ``classification_metrics``) by the bootstrap stratified by true class (Efron &
    Tibshirani, An Introduction to the Bootstrap, 1993, Ch. 13): each class's records are redrawn
    with replacement to their own count, so every replicate keeps the test set's class balance, as
    the datasets' ``n_per_class`` does. What the test set's size alone leaves uncertain: on 200
    records at 0.93 it is about +-0.035, on 1000 at 0.97 about +-0.01 (benchmarks/results/evaluation_current.md).

    y_true, y_pred: class ids (0..3); a read of -1 is a record given no label (refused: a miss of
    its true class, no false alarm of another, as sklearn's ``f1_score`` with ``labels=0..3``
    counts it); ``n_boot`` replicates, seeded."""
    return _percentiles(_bootstrap_macro_f1(y_true, [y_pred], n_boot, seed)[:, 0], level)


def macro_f1_difference_interval(y_true: np.ndarray, y_pred_a: np.ndarray, y_pred_b: np.ndarray,
                                 level: float = 0.95, n_boot: int = 2000, seed: int = 0) -> tuple[float, float]:
    """(low, high): the percentile interval of macro-F1(a) - macro-F1(b) for two models read on the
    same records, by the paired bootstrap (``macro_f1_interval``'s redraws, the same records for
    both in every replicate): what the records both models got right or wrong alike cancels, so the
    interval is far narrower than either model's own. An interval that holds 0 does not tell the
    two apart."""
    f1 = _bootstrap_macro_f1(y_true, [y_pred_a, y_pred_b], n_boot, seed)
    return _percentiles(f1[:, 0] - f1[:, 1], level)


def _percentiles(values: np.ndarray, level: float) -> tuple[float, float]:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    low, high = np.quantile(values, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(low), float(high)


def _bootstrap_macro_f1(y_true: np.ndarray, preds: list[np.ndarray], n_boot: int, seed: int) -> np.ndarray:
    """(n_boot, len(preds)) macro-F1 of each prediction on the same stratified redraws of the records
    (a prediction of -1: no label, ``macro_f1_interval``)."""
    y_true = np.asarray(y_true, dtype=int)
    preds = [np.asarray(p, dtype=int) for p in preds]
    if y_true.ndim != 1 or y_true.size == 0 or any(p.shape != y_true.shape for p in preds):
        raise ValueError(f"y_true and y_pred must be equal non-empty 1-D arrays, got {y_true.shape} and "
                         f"{[p.shape for p in preds]}")
    k = len(CLASSES)
    if y_true.min() < 0 or y_true.max() >= k or min(p.min() for p in preds) < -1 or max(p.max() for p in preds) >= k:
        raise ValueError(f"class ids must lie in 0..{k - 1} (a read of -1: no label)")
    preds = [np.where(p < 0, k, p) for p in preds]  # no label: a read column of its own
    rng = np.random.default_rng(seed)
    conf = np.zeros((len(preds), n_boot, k, k + 1), dtype=np.int64)  # prediction, replicate, true, read
    rows = np.arange(n_boot)[:, None]
    for c in np.unique(y_true):
        members = np.flatnonzero(y_true == c)
        drawn = members[rng.integers(0, members.size, (n_boot, members.size))]
        for j, p in enumerate(preds):
            conf[j, :, c, :] = np.bincount((rows * (k + 1) + p[drawn]).ravel(),
                                           minlength=n_boot * (k + 1)).reshape(n_boot, k + 1)
    tp = np.diagonal(conf[..., :k], axis1=2, axis2=3)
    denominator = conf[..., :k].sum(axis=2) + conf.sum(axis=3)  # (tp + fp) + (tp + fn, refused included)
    f1 = np.divide(2.0 * tp, denominator, out=np.zeros(tp.shape), where=denominator > 0)
    return f1.mean(axis=2).T


def proportion_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """(low, high): the Wilson score interval of a share ``successes / n`` (Wilson, JASA 22, 1927;
    Brown, Cai & DasGupta, Statistical Science 16, 2001, recommend it over the normal one): on 500
    records at 85 % about +-3 points."""
    from scipy.stats import norm

    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1, got {successes} of {n}")
    z = float(norm.ppf((1.0 + level) / 2.0))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(max(centre - half, 0.0)), float(min(centre + half, 1.0))


def scalar_metrics(metrics: dict, prefix: str) -> dict[str, float]:
    """The numeric entries, prefixed (for mlflow.log_metrics)."""
    return {f"{prefix}{k}": float(v) for k, v in metrics.items() if isinstance(v, (int, float))}


def confusion_figure(matrix: list[list[int]], title: str):
    """A labelled confusion-matrix figure (rows true, columns predicted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = np.asarray(matrix)
    fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=100)
    ax.imshow(m, cmap="Blues")
    ax.set_xticks(range(len(CLASSES)), CLASSES, rotation=30, ha="right")
    ax.set_yticks(range(len(CLASSES)), CLASSES)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title)
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            ax.text(j, i, str(m[i, j]), ha="center", va="center",
                    color="white" if m[i, j] > m.max() / 2 else "black")
    fig.tight_layout()
    return fig


def work_metrics(work_true: np.ndarray, work_est: np.ndarray) -> dict[str, float]:
    """Spearman rank correlation of the rub work estimates and their median error factor,
    10 ** median |log10(est / true)| (both floored at WORK_FLOOR_J)."""
    from scipy.stats import spearmanr

    t = np.log10(np.maximum(np.asarray(work_true, float), WORK_FLOOR_J))
    e = np.log10(np.maximum(np.asarray(work_est, float), WORK_FLOOR_J))
    rho = spearmanr(t, e).statistic if len(t) > 2 else float("nan")
    return {"work_spearman": float(rho), "work_median_factor": float(10 ** np.median(np.abs(e - t)))}


def severity_metrics(fraction_true: np.ndarray, fraction_est: np.ndarray, blades_true: np.ndarray,
                     blades_est: np.ndarray) -> dict[str, float]:
    """MAE and Spearman rank correlation of the fraction; share of blade counts within one blade."""
    from scipy.stats import spearmanr

    rho = spearmanr(fraction_true, fraction_est).statistic if len(fraction_true) > 2 else float("nan")
    return {"fraction_mae": float(np.mean(np.abs(fraction_true - fraction_est))),
            "fraction_spearman": float(rho),
            "blades_within_one": float(np.mean(np.abs(np.rint(blades_est) - blades_true) <= 1))}
