"""The scikit-learn baselines: ``CasingFeatures`` then (scaling and) a classifier, from conf/model.

The models on standardised inputs (logistic regression, the RBF SVM) first hold every feature to
the range it took in training (``MinMaxScaler(clip=True)``, then ``StandardScaler``: inside the
range the two compose to plain standardisation). A linear or kernel decision extrapolates a
feature past the values it learnt from, which a tree never does (a value past the last threshold
falls where the extreme one does) and the CNN's speed basis does not either (``cnn_net.speed_basis``,
held at its end knots). The shaft speed of an unseen machine is where it bit: the SVM trained on
28-42 Hz read 16 of 50 unbalance records at 20-26 Hz as normal (protocol worst case 0.887;
benchmarks/results/speed_feature.md)."""
from __future__ import annotations

from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import MinMaxScaler, StandardScaler
from sklearn.svm import SVC

from rubdx.features.transformer import CasingFeatures

# estimator name in conf/model -> (class, needs standardised inputs: held to the training range first)
ESTIMATORS = {
    "logistic_regression": (LogisticRegression, True),
    "svc": (SVC, True),
    "random_forest": (RandomForestClassifier, False),
    "hist_gradient_boosting": (HistGradientBoostingClassifier, False),
}
SEEDED = {"svc", "random_forest", "hist_gradient_boosting", "logistic_regression"}


def classifier_pipeline(model_cfg: dict, seed: int) -> Pipeline:
    """The part of the baseline after the features (fit on a feature matrix)."""
    name = model_cfg.get("estimator")
    if name not in ESTIMATORS:
        raise ValueError(f"model.estimator: one of {sorted(ESTIMATORS)}, got {name!r}")
    cls, scale = ESTIMATORS[name]
    params = dict(model_cfg.get("params") or {})
    if name in SEEDED:
        params.setdefault("random_state", seed)
    calibration = model_cfg.get("calibration")
    try:
        est = cls(**params)
        if calibration:  # e.g. an SVC's scores made probabilities (Platt scaling, sklearn >= 1.9 way)
            est = CalibratedClassifierCV(est, method=calibration["method"], cv=int(calibration["cv"]))
    except (TypeError, KeyError) as exc:
        raise ValueError(f"model.params / model.calibration: {exc}") from None
    steps = [("hold", MinMaxScaler(clip=True)), ("scale", StandardScaler())] if scale else []
    return Pipeline(steps + [("clf", est)])


def full_pipeline(features: CasingFeatures, model) -> Pipeline:
    """The fitted feature transformer followed by the fitted model: a ``severity.SeverityClassifier``
    (signals in, probabilities and severity out: a baseline), or ``severity.SeverityRegressors``
    (severity only: the CNN's)."""
    return Pipeline([("features", features), ("model", model)])
