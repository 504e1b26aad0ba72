"""Load a trained rubdx model from an MLflow URI or a local path, with its rubdx metadata."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rubdx.classes import CLASSES
from rubdx.errors import ModelError
from rubdx.models.domain import TrainingDomain

# bump when what predict needs from a model changes (2: the TSA features; 3: one import namespace,
# rubdx.features / rubdx.models, so a format-2 model's pickled type names no longer resolve)
MODEL_FORMAT = 3


@dataclass
class LoadedModel:
    uri: str
    kind: str
    metadata: dict
    estimator: object

    @property
    def domain(self) -> TrainingDomain:
        """What the model was trained on (its metadata's ``domain``)."""
        return TrainingDomain.from_dict(self.metadata["domain"])

    def predict_proba(self, frame: pd.DataFrame) -> np.ndarray:
        """(n, 4) probabilities in CLASSES order for a CasingFeatures-style frame."""
        return np.asarray(self.estimator.predict_proba(frame), dtype=float)


def load_model(uri: str, tracking: str | None = None) -> LoadedModel:
    """Resolve ``uri`` (runs:/, models:/ or a local directory) and check its rubdx format."""
    import mlflow

    from rubdx.models.tracking import tracking_uri

    mlflow.set_tracking_uri(tracking_uri(tracking))
    if not uri.startswith(("runs:/", "models:/")) and not Path(uri).exists():
        raise ModelError(f"model {uri!r}: no such MLflow URI or local path")
    try:
        info = mlflow.models.get_model_info(uri)
    except Exception as exc:  # mlflow raises several types for a missing model
        raise ModelError(f"model {uri!r}: cannot be found ({type(exc).__name__}: {str(exc)[:200]})") from None
    meta = dict(info.metadata or {})
    fmt = meta.get("rubdx_model_format")
    if fmt != MODEL_FORMAT:
        raise ModelError(f"model {uri!r}: rubdx model format {fmt!r}, this rubdx reads format {MODEL_FORMAT} "
                         "(retrain it with this rubdx: rubdx train data=DIR model=M)")
    if list(meta.get("classes", [])) != list(CLASSES):
        raise ModelError(f"model {uri!r}: class order {meta.get('classes')} differs from {list(CLASSES)}")
    kind = meta.get("kind")
    if kind == "sklearn":
        import mlflow.sklearn

        est = mlflow.sklearn.load_model(uri)
    elif kind == "torch":
        import mlflow.pyfunc

        # a pyfunc from code (rubdx/models/cnn_pyfunc.py): weights read with torch.load(weights_only=True)
        est = mlflow.pyfunc.load_model(uri).unwrap_python_model()
    else:
        raise ModelError(f"model {uri!r}: unknown kind {kind!r}")
    return LoadedModel(uri, kind, meta, est)
