"""Load a trained rubdx model from an MLflow URI or a local path, with its rubdx metadata."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import numpy as np
import pandas as pd

from rubdx.classes import CLASSES
from rubdx.errors import ModelError
from rubdx.models.domain import TrainingDomain

# bump when what predict needs from a model changes (2: the TSA features; 3: one import namespace,
# rubdx.features / rubdx.models, so a format-2 model's pickled type names no longer resolve;
# 4: CasingFeatures' level and baseline, the domain's min_samples)
MODEL_FORMAT = 4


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

    def predict_explained(self, frame: pd.DataFrame) -> tuple[np.ndarray, pd.DataFrame | None, np.ndarray | None]:
        """(probabilities, the features the model read as a named frame, raw severity estimates
        (n, 2): contact fraction and blades in contact). Features and severity are None for a
        model without them (the CNN)."""
        steps = getattr(self.estimator, "steps", None)
        if not steps or not hasattr(steps[-1][1], "severity"):
            return self.predict_proba(frame), None, None
        features, model = steps[0][1], steps[-1][1]
        F = features.transform(frame)
        proba = np.asarray(model.predict_proba(F), dtype=float)
        severity = np.column_stack(model.severity(F))
        return proba, pd.DataFrame(F, columns=list(features.get_feature_names_out())), severity


def resolve_model_dir(uri: str, tracking: str | None = None) -> Path:
    """The local directory holding the model's ``MLmodel`` file.

    A local path is used as it is, without any tracking store, so a model directory copied to
    another folder or machine loads there. ``runs:/`` and ``models:/`` URIs are looked up in the
    tracking store (``tracking``, default ``./mlflow.db``); a SQLite store that does not exist is
    refused, never created. A store whose artifacts are local files is read in place."""
    from rubdx.models.tracking import tracking_uri

    if not uri.startswith(("runs:/", "models:/")):
        path = Path(uri)
        if not (path / "MLmodel").is_file():
            what = "is a directory without an MLmodel file" if path.is_dir() else "does not exist"
            raise ModelError(f"model {uri!r}: no such MLflow URI or model directory (the path {what})")
        return path
    store = tracking_uri(tracking)
    if store.startswith("sqlite:///") and not Path(store[len("sqlite:///"):]).is_file():
        raise ModelError(f"model {uri!r}: the tracking store {store} does not exist (the default is "
                         "mlflow.db in the directory rubdx starts in); run from the folder that holds the "
                         "mlflow.db that logged the model, or give tracking_uri=sqlite:////path/to/mlflow.db "
                         "or tracking_uri=http://host:port, or model=<the model's local directory>")
    import mlflow

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # no bars for a local copy
    mlflow.set_tracking_uri(store)
    try:
        info = mlflow.models.get_model_info(uri)
        location = info.artifact_path if "://" in str(info.artifact_path) else None
        if location is None or not location.startswith("file://"):
            return Path(mlflow.artifacts.download_artifacts(artifact_uri=uri))
    except Exception as exc:  # mlflow raises several types for a missing run or model
        raise ModelError(f"model {uri!r}: cannot be found in the tracking store {store} "
                         f"({type(exc).__name__}: {str(exc)[:200]}); give tracking_uri= to search another") from None
    return Path(url2pathname(urlparse(location).path))


def load_model(uri: str, tracking: str | None = None) -> LoadedModel:
    """Load a rubdx model from ``uri`` (runs:/, models:/ or a local model directory), after
    checking its rubdx format and class order (before anything is unpickled or imported)."""
    from mlflow.models import Model

    path = resolve_model_dir(uri, tracking)
    try:
        meta = dict(Model.load(str(path)).metadata or {})
    except Exception as exc:
        raise ModelError(f"model {uri!r}: unreadable MLmodel ({type(exc).__name__}: {str(exc)[:200]})") from None
    fmt = meta.get("rubdx_model_format")
    if fmt != MODEL_FORMAT:
        raise ModelError(f"model {uri!r}: rubdx model format {fmt!r}, this rubdx reads format {MODEL_FORMAT} "
                         "(retrain it with this rubdx: rubdx train data=DIR model=M)")
    if list(meta.get("classes", [])) != list(CLASSES):
        raise ModelError(f"model {uri!r}: class order {meta.get('classes')} differs from {list(CLASSES)}")
    kind = meta.get("kind")
    if kind == "sklearn":
        import mlflow.sklearn

        est = mlflow.sklearn.load_model(str(path))
    elif kind == "torch":
        import mlflow.pyfunc

        # a pyfunc from code (rubdx/models/cnn_pyfunc.py): weights read with torch.load(weights_only=True)
        est = mlflow.pyfunc.load_model(str(path)).unwrap_python_model()
    else:
        raise ModelError(f"model {uri!r}: unknown kind {kind!r}")
    return LoadedModel(uri, kind, meta, est)
