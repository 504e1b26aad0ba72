"""Load a trained rubdx model from an MLflow URI or a local path, with its rubdx metadata."""
from __future__ import annotations

import importlib
import os
import sqlite3
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import numpy as np
import pandas as pd

from rubdx.classes import CLASSES
from rubdx.errors import ModelError
from rubdx.models.domain import TrainingDomain
from rubdx.models.severity import slots_ringing
from rubdx.models.signatures import SLOTS_RINGING

# bump when what predict needs from a model changes (2: the TSA features; 3: one import namespace,
# rubdx.features / rubdx.models, so a format-2 model's pickled type names no longer resolve;
# 4: CasingFeatures' level and baseline, the domain's min_samples; 5: severity regressors that read
# the severity profile, which a format-4 rubdx would feed onsets; 6: light and severe parted by the
# estimated contact fraction, models.rub_split, which a format-5 rubdx would leave to the classifier;
# 7: per-slot networks beside the fraction's regressor, models.slot_net, whose type a format-6 rubdx
# would refuse to load)
MODEL_FORMAT = 8
READABLE_FORMATS = frozenset({4, 5, 6, 7, MODEL_FORMAT})  # format 4 and 5: the classifier's own light/severe split;
#                                                        format 4's regressors read onsets or features only; 4-6: no
#                                                        per-slot networks; 4-7: no count rule
DEFAULT_STORE = "mlflow.db"  # SQLite store in the directory rubdx starts in (docs/contract.md)
# rubdx's own types in a skops pipeline (a baseline's, the CNN's severity); with scikit-learn's classes the only ones trusted
RUBDX_TYPES = frozenset({"rubdx.features.transformer.CasingFeatures", "rubdx.models.severity.SeverityClassifier",
                         "rubdx.models.severity.SeverityRegressors", "rubdx.models.slot_net.SlotNet",
                         "rubdx.models.blade_count.CountRule"})
SMALL_BATCH = 1000  # rows below which the baselines predict on one OpenMP thread
SEVERITY = "severity"  # the CNN's artifact of features and severity regressors (a skops pipeline)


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

    def predict_proba(self, frame: pd.DataFrame, shared: dict | None = None) -> np.ndarray:
        """(n, 4) probabilities in CLASSES order for a CasingFeatures-style frame: the classifier's
        (or the CNN's network's), with light and severe parted by the estimated contact fraction in
        a model whose regressors carry the split (``severity.SeverityRegressors.split_proba``).
        ``shared``: the inputs computed for this ``frame`` by other models (``_inputs``)."""
        parts = self.severity_steps()
        if parts is not None and getattr(parts[1], "rub_split", None) is not None:
            return self._read(frame, parts, shared)[0]
        return self._classifier_proba(frame)

    def _classifier_proba(self, frame: pd.DataFrame) -> np.ndarray:
        steps = getattr(self.estimator, "steps", None)
        if not steps:
            return np.asarray(self.estimator.predict_proba(frame), dtype=float)
        F = self.estimator[:-1].transform(frame)  # the features (numba's threads) ...
        with small_batch_threads(len(frame)):  # ... then the classifier (OpenMP's)
            return np.asarray(steps[-1][1].predict_proba(F), dtype=float)

    def severity_steps(self) -> tuple[object, object] | None:
        """(features, severity estimator) of the model: a baseline's own pipeline, whose last step
        is a ``severity.SeverityClassifier``, or the pipeline of ``severity.SeverityRegressors``
        logged beside the CNN's network; None for a model without them (a CNN from before)."""
        pipe = self.estimator.severity if isinstance(self.estimator, CNNModel) else self.estimator
        steps = getattr(pipe, "steps", None)
        if not steps or not hasattr(steps[-1][1], "severity"):
            return None
        return steps[0][1], steps[-1][1]

    @property
    def count_rule(self):
        """The severity regressors' ``blade_count.CountRule`` (None for a model without one), which
        reads a recording's count from its fraction over the windows it is read from (``predict.classify``)."""
        parts = self.severity_steps()
        return None if parts is None else getattr(parts[1], "count_rule", None)

    def _read(self, frame: pd.DataFrame, parts: tuple[object, object],
              shared: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(probabilities after the light/severe split, features, raw severity (n, 3): contact
        fraction, blades in contact, rub work per revolution in J, NaN for a model without its
        regressor) of a model with severity steps ``parts``."""
        features, model = parts
        F, profiles, slots = _inputs(frame, features, model, {} if shared is None else shared)
        proba = None if hasattr(model, "predict_proba") else self._classifier_proba(frame)  # the CNN's network
        with small_batch_threads(len(frame)):
            if proba is None:
                proba = np.asarray(model.predict_proba(F), dtype=float)
            fraction, blades = model.severity(F, frame["n_blades"].to_numpy(float), profiles)
            work = model.rub_work(F, profiles) if hasattr(model, "rub_work") else None
        proba = model.split_proba(proba, fraction)  # the regressor's own fraction parts light from severe
        fraction, blades = model.final_estimates(fraction, blades, frame["n_blades"].to_numpy(float), slots)
        severity = np.column_stack([fraction, blades, np.full(len(fraction), np.nan) if work is None else work])
        return proba, F, severity

    def predict_explained(self, frame: pd.DataFrame, shared: dict | None = None,
                          ) -> tuple[np.ndarray, pd.DataFrame | None, np.ndarray | None]:
        """(probabilities, the features the model read as a named frame plus the share of blade
        slots that ring, ``signatures.SLOTS_RINGING``, raw severity estimates (n, 3): contact
        fraction, blades in contact and rub work per revolution, J). The CNN reads its features beside its network (its
        probabilities are the network's, parted as ``predict_proba`` does). Features and severity
        are None for a model without them (``severity_steps``). ``shared`` as ``predict_proba``'s."""
        parts = self.severity_steps()
        if parts is None:
            return self.predict_proba(frame), None, None
        shared = {} if shared is None else shared
        proba, F, severity = self._read(frame, parts, shared)
        named = pd.DataFrame(F, columns=list(parts[0].get_feature_names_out()))
        rkey = _ringing_key(parts[0].envelope_band_hz)  # left by the severity inputs' pass in the same band
        if rkey not in shared:
            shared[rkey] = slots_ringing(frame, rkey[1])
        named[SLOTS_RINGING] = shared[rkey]
        return proba, named, severity


@dataclass
class CNNModel:
    """The CNN's estimator: its ``cnn_inference.CNNPredictor``, and the features and
    ``severity.SeverityRegressors`` logged beside it (a pipeline; None in a CNN from before them)."""

    predictor: object
    severity: object | None = None

    def predict_proba(self, frame: pd.DataFrame) -> np.ndarray:
        return self.predictor.predict_proba(frame)


def _inputs(frame: pd.DataFrame, features, regressors, shared: dict) -> tuple[np.ndarray, np.ndarray | None,
                                                                              list | None]:
    """(feature matrix, the regressors' profiles and slots, ``inputs_of``) of ``frame``, each taken from ``shared`` when
    a model read the same frame with an identical feature step (the same pickled state: settings
    and anything fitted, e.g. a machine's healthy baseline) or the same profiles, and left there
    for the next: an ensemble's members (``models.ensemble``) compute them once. The same pass of a
    model with per-slot networks leaves the rows' share of ringing slots there too (``_ringing_key``,
    read by ``predict_explained``). ``shared`` belongs to one frame."""
    import pickle

    if shared.setdefault("frame", frame) is not frame:
        raise ValueError("shared inputs belong to one frame: pass a new dict for another")
    key = ("features", pickle.dumps(features))
    if key not in shared:
        shared[key] = features.transform(frame)
    if not regressors.reads_profiles:
        return shared[key], None, None
    pkey = ("profiles", bool(getattr(regressors, "profile", False)), tuple(regressors.onset_band_hz))
    skey = ("slots", tuple(regressors.onset_band_hz)) if getattr(regressors, "reads_slots", False) else None
    if pkey not in shared or (skey is not None and skey not in shared):
        profiles, slots, ringing = regressors.inputs_of(frame)  # one pass for all three
        shared.setdefault(pkey, profiles)
        if skey is not None:
            shared[skey] = slots
        if ringing is not None:
            shared.setdefault(_ringing_key(regressors.onset_band_hz), ringing)
    return shared[key], shared[pkey], None if skey is None else shared[skey]


def _ringing_key(band_hz) -> tuple[str, tuple[float, ...]]:
    """The ``shared`` key of the rows' share of ringing slots in ``band_hz`` (Hz; ``severity.slots_ringing``)."""
    return "ringing", tuple(float(b) for b in band_hz)


def small_batch_threads(n_rows: int):
    """One OpenMP thread for scikit-learn's estimators on a small batch: a gradient-boosted model
    enters one parallel region per tree (1600 for hgb), and waking the threads for each costs more
    than the trees themselves (measured: 7.8 s against 0.03 s for one recording on a busy 2-core
    machine)."""
    from contextlib import nullcontext

    if n_rows >= SMALL_BATCH:
        return nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="openmp")


def tracking_uri(configured: str | None) -> str:
    """``configured`` or the default SQLite store ``./mlflow.db`` of the current directory."""
    if configured:
        return str(configured)
    return f"sqlite:///{(Path.cwd() / DEFAULT_STORE).resolve()}"


def resolve_model_dir(uri: str, tracking: str | None = None) -> Path:
    """The local directory holding the model's ``MLmodel`` file.

    A local path is used as it is, without any tracking store, so a model directory copied to
    another folder or machine loads there. ``runs:/`` and ``models:/`` URIs are looked up in the
    tracking store (``tracking``, default ``./mlflow.db``); a SQLite store that does not exist is
    refused, never created. A store whose artifacts are local files is read in place: a SQLite
    store is read directly (read-only) for the run's or model version's location, without
    starting MLflow; anything else is asked of MLflow."""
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
    if store.startswith("sqlite:///"):
        for location in _sqlite_sources(Path(store[len("sqlite:///"):]), uri):
            local = _local_dir(location)
            if local is not None:
                return local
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


def _local_dir(location: str | None) -> Path | None:
    """The local model directory at ``location`` (file:// URI or path), None if it is not one."""
    if not location or ("://" in location and not location.startswith("file://")):
        return None
    path = Path(url2pathname(urlparse(location).path)) if location.startswith("file://") else Path(location)
    return path if (path / "MLmodel").is_file() else None


def _sqlite_sources(db: Path, uri: str, depth: int = 0) -> list[str]:
    """Where ``uri`` (runs:/ID/PATH, models:/NAME/VERSION, models:/NAME@ALIAS) may lie, read from
    MLflow's SQLite tables in read-only mode: a run's artifacts at PATH, then its logged models
    named PATH (MLflow 3 logs a model there unless it is logged as run artifacts, as rubdx does
    since issue 16), or a model version's source. Empty when the tables do not say: MLflow then
    looks the URI up and names what fails."""
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.Error:
        return []
    try:
        if uri.startswith("runs:/"):
            run_id, _, sub = uri[len("runs:/"):].partition("/")
            row = con.execute("SELECT artifact_uri FROM runs WHERE run_uuid = ?", (run_id,)).fetchone()
            found = [f"{row[0].rstrip('/')}/{sub}"] if row and row[0] else []
            try:  # the table of MLflow 3's logged models
                found += [r[0] for r in con.execute(
                    "SELECT artifact_location FROM logged_models WHERE source_run_id = ? AND name = ? AND "
                    "lifecycle_stage = 'active' ORDER BY creation_timestamp_ms DESC", (run_id, sub))]
            except sqlite3.Error:
                pass
            return found
        rest = uri[len("models:/"):]
        if "@" in rest:
            name, alias = rest.rsplit("@", 1)
            row = con.execute("SELECT version FROM registered_model_aliases WHERE name = ? AND alias = ?",
                              (name, alias)).fetchone()
            version = str(row[0]) if row else None
        else:
            name, _, version = rest.partition("/")
        if not version or not version.isdigit():
            return []
        row = con.execute("SELECT source FROM model_versions WHERE name = ? AND version = ? AND "
                          "current_stage != 'Deleted_Internal'", (name, int(version))).fetchone()
        source = row[0] if row else None
        if source and source.startswith("models:/m-"):  # a version of a logged model
            row = con.execute("SELECT artifact_location FROM logged_models WHERE model_id = ?",
                              (source[len("models:/"):],)).fetchone()
            source = row[0] if row else None
    except sqlite3.Error:
        return []
    finally:
        con.close()
    if source and source.startswith("runs:/") and depth == 0:
        return _sqlite_sources(db, source, 1)
    return [source] if source else []


def _skops_io():
    """``skops.io``, imported without building its default list of trusted types from every
    scikit-learn estimator (``sklearn.utils.all_estimators`` imports all of scikit-learn, torch
    with it: 4.4 s). Its default list then lacks scikit-learn's estimators, which only makes it
    stricter: ``load_pipeline`` names each type it trusts."""
    if "skops.io" in sys.modules:
        return sys.modules["skops.io"]
    import sklearn.utils

    every = sklearn.utils.all_estimators
    sklearn.utils.all_estimators = lambda *args, **kwargs: []
    try:
        import skops.io
    finally:
        sklearn.utils.all_estimators = every
    return skops.io


def _trusted(name: str) -> bool:
    """rubdx's own pipeline types and scikit-learn's classes (never a function: a function could
    be handed attacker-chosen arguments)."""
    if name in RUBDX_TYPES:
        return True
    module, _, attr = name.rpartition(".")
    if module != "sklearn" and not module.startswith("sklearn."):
        return False
    try:
        return isinstance(getattr(importlib.import_module(module), attr, None), type)
    except ImportError:
        return False


def load_pipeline(path: Path, uri: str):
    """A pipeline (a baseline's, or the CNN's severity) from its skops file, refusing any type besides skops' defaults
    (builtins, numpy) and ``_trusted``'s; nothing is unpickled."""
    sio = _skops_io()
    untrusted = sio.get_untrusted_types(file=path)
    refused = [t for t in untrusted if not _trusted(t)]
    if refused:
        raise ModelError(f"model {uri!r}: its pipeline holds types rubdx does not load: {refused[:5]}")
    return sio.load(path, trusted=untrusted)


def _artifact(model_dir: Path, flavors: dict, key: str) -> Path:
    return model_dir / flavors["python_function"]["artifacts"][key]["path"]


def load_model(uri: str, tracking: str | None = None) -> LoadedModel:
    """Load a rubdx model from ``uri`` (runs:/, models:/ or a local model directory), after
    checking its rubdx format and class order (before anything is deserialised or imported).
    The model's files are read directly (the MLmodel file as YAML), not through MLflow's loaders."""
    import yaml

    path = resolve_model_dir(uri, tracking)
    try:
        mlmodel = yaml.safe_load((path / "MLmodel").read_text())
        meta, flavors = dict(mlmodel.get("metadata") or {}), dict(mlmodel["flavors"])
    except Exception as exc:
        raise ModelError(f"model {uri!r}: unreadable MLmodel ({type(exc).__name__}: {str(exc)[:200]})") from None
    fmt = meta.get("rubdx_model_format")
    if fmt not in READABLE_FORMATS:
        raise ModelError(f"model {uri!r}: rubdx model format {fmt!r}, this rubdx reads formats {sorted(READABLE_FORMATS)} "
                         "(retrain it with this rubdx: rubdx train data=DIR model=M)")
    if list(meta.get("classes", [])) != list(CLASSES):
        raise ModelError(f"model {uri!r}: class order {meta.get('classes')} differs from {list(CLASSES)}")
    kind = meta.get("kind")
    try:
        if kind == "sklearn":
            # logged as rubdx's pyfunc (artifact "pipeline"), or before issue 16 with MLflow's sklearn flavor
            sk = flavors.get("sklearn")
            if sk is not None and sk.get("serialization_format") != "skops":
                raise ModelError(f"model {uri!r}: a {sk.get('serialization_format')} file; rubdx loads skops only")
            est = load_pipeline(_artifact(path, flavors, "pipeline") if sk is None else path / sk["pickled_model"], uri)
        elif kind == "torch":
            import json

            from rubdx.models.cnn_inference import CNNPredictor

            spec = json.loads(_artifact(path, flavors, "spec").read_text())
            severity = (load_pipeline(_artifact(path, flavors, SEVERITY), uri)
                        if SEVERITY in flavors["python_function"].get("artifacts", {}) else None)
            est = CNNModel(CNNPredictor.load(_artifact(path, flavors, "weights"), spec), severity)  # weights_only=True
        else:
            raise ModelError(f"model {uri!r}: unknown kind {kind!r}")
    except (KeyError, TypeError, OSError) as exc:
        raise ModelError(f"model {uri!r}: its files do not match its MLmodel ({type(exc).__name__}: {exc})") from None
    return LoadedModel(uri, kind, meta, est)
