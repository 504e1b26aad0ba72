"""How many blades touch and how hard: severity regressors beside a baseline classifier, and the
evidence behind a label (issue 15).

``SeverityClassifier`` is the last step of a baseline's pipeline: the fitted classifier (its
``predict_proba`` is the model's) and two regressors fitted on the same features of the training
split's rub records, for ``contact_fraction`` and ``blades_in_contact`` (docs/contract.md,
Dataset layout). ``consistent_severity`` makes an estimate agree with the label: 0 for a record
read as normal or unbalance, a fraction of at most 0.5 for a light rub and above 0.5 for a severe
one (the contract's boundary).
"""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from rubdx.classes import CLASS_ID

RUB_IDS = (CLASS_ID["light_rub"], CLASS_ID["severe_rub"])
SYNC_EVIDENCE = 0.1  # slots are named only when a tenth of the band repeats every revolution (else noise)
SEVERE_FLOOR = 0.5  # the contract's light/severe boundary: severe has more than half the passes


class SeverityClassifier(ClassifierMixin, BaseEstimator):
    """A fitted classifier plus fitted severity regressors over the same feature matrix."""

    def __init__(self, classifier=None, fraction_regressor=None, blades_regressor=None):
        self.classifier = classifier
        self.fraction_regressor = fraction_regressor
        self.blades_regressor = blades_regressor

    def __sklearn_is_fitted__(self) -> bool:
        return self.classifier is not None and self.fraction_regressor is not None

    @property
    def classes_(self) -> np.ndarray:
        return self.classifier.classes_

    def fit(self, X, y):  # the parts are fitted by fit_severity; refitting the whole is not offered
        raise NotImplementedError("SeverityClassifier is assembled from fitted parts (fit_severity)")

    def predict_proba(self, X) -> np.ndarray:
        return self.classifier.predict_proba(X)

    def predict(self, X) -> np.ndarray:
        return self.classifier.predict(X)

    def severity(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Raw (contact fraction, blades in contact) estimates per row, before the label's bounds."""
        return (np.asarray(self.fraction_regressor.predict(X), float),
                np.asarray(self.blades_regressor.predict(X), float))


def fit_severity(classifier, F: np.ndarray, labels: np.ndarray, fraction: np.ndarray, blades: np.ndarray,
                 seed: int) -> SeverityClassifier:
    """Regressors for contact fraction and blades in contact, fitted on the rub rows of ``F``."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    rub = np.isin(labels, RUB_IDS)
    regs = []
    for target in (fraction, blades):
        reg = HistGradientBoostingRegressor(max_iter=200, min_samples_leaf=5, random_state=seed)
        regs.append(reg.fit(F[rub], np.asarray(target, float)[rub]))
    return SeverityClassifier(classifier, regs[0], regs[1])


def consistent_severity(label_id: int, fraction: float, blades: float, n_blades: int) -> tuple[float, float]:
    """(fraction, blades) bounded by the label: 0 off the rub classes; a light rub at most half
    the passes and at least one blade; a severe rub above half the passes and more than half
    the blades' worth (a steady rub on k of N blades has fraction k/N)."""
    if label_id not in RUB_IDS:
        return 0.0, 0.0
    eps = 1.0 / (2 * n_blades)
    if label_id == CLASS_ID["light_rub"]:
        f = float(np.clip(fraction, 0.0, SEVERE_FLOOR))
        b = float(np.clip(np.rint(blades), 1, n_blades))
    else:
        f = float(np.clip(fraction, SEVERE_FLOOR + eps, 1.0))
        b = float(np.clip(np.rint(blades), n_blades // 2 + 1, n_blades))
    return f, b


def severity_metrics(fraction_true: np.ndarray, fraction_est: np.ndarray, blades_true: np.ndarray,
                     blades_est: np.ndarray) -> dict[str, float]:
    """MAE and Spearman rank correlation of the fraction; share of blade counts within one blade."""
    from scipy.stats import spearmanr

    rho = spearmanr(fraction_true, fraction_est).statistic if len(fraction_true) > 2 else float("nan")
    return {"fraction_mae": float(np.mean(np.abs(fraction_true - fraction_est))),
            "fraction_spearman": float(rho),
            "blades_within_one": float(np.mean(np.abs(np.rint(blades_est) - blades_true) <= 1))}


def evidence(features: dict[str, float], n_blades: int) -> str:
    """The paper's signatures on one recording, short (Sec. 4: BPF and its +-k f_r sidebands, the
    shaft-period rahmonic, 2X/3X, the synchronous share, blade slots ringing, 1X level)."""
    parts = []
    if "log_bpf_to_floor" in features:
        parts.append(f"BPF {10 ** features['log_bpf_to_floor']:.0f}x floor")
    if "sideband_count" in features:
        parts.append(f"{int(round(features['sideband_count']))} sidebands over floor")
    if "ceps_shaft_r1" in features:
        parts.append(f"rahmonic {features['ceps_shaft_r1']:.1f} sd")
    one = features.get("log_amp_1x", features.get("log_amp_1x_re_healthy_1x"))
    two = features.get("log_amp_2x", features.get("log_amp_2x_re_healthy_1x"))
    if one is not None and two is not None:
        parts.append(f"2X/1X {10 ** (two - one):.2g}")
    if "tsa_sync_fraction" in features:
        parts.append(f"sync {features['tsa_sync_fraction']:.0%}")
    if "tsa_blades_above_tenth" in features and features.get("tsa_sync_fraction", 0.0) >= SYNC_EVIDENCE:
        parts.append(f"{int(round(features['tsa_blades_above_tenth'] * n_blades))}/{n_blades} slots ring")
    if "log_amp_1x_re_healthy_1x" in features:
        parts.append(f"1X {10 ** features['log_amp_1x_re_healthy_1x']:.2g}x healthy")
    elif "log_amp_1x" in features:
        parts.append(f"1X {10 ** features['log_amp_1x']:.2g} m/s^2")
    return "; ".join(parts)
