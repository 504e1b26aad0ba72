"""MLflow tracking shared by train and evaluate: store, experiment, dataset input, figures."""
from __future__ import annotations

import json
import logging
import shutil
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import mlflow
import numpy as np
import pandas as pd

from rubdx.dataset import Dataset
from rubdx.models.loading import DEFAULT_STORE, tracking_uri  # noqa: F401  (the one definition: loading.py)

# the distributions a logged model's code imports (besides the standard library), pinned to the
# versions that trained it; the CNN adds torch
RUNTIME = ("numpy", "scipy", "numba", "pandas", "scikit-learn", "skops", "threadpoolctl", "pyyaml", "mlflow")
STAGES = ("datagen", "features", "models")  # rubdx's subpackages that travel with a model (not commands, report)


def start(configured_uri: str | None, experiment: str) -> None:
    """Point MLflow at the store and the experiment, creating it if needed. With a SQLite store
    the experiment's artifacts go to ``mlartifacts/`` beside the database (as ``mlflow server``
    does), not to ``./mlruns`` of whatever directory the job happens to run in."""
    uri = tracking_uri(configured_uri)
    mlflow.set_tracking_uri(uri)
    with quiet_mlflow():  # a new SQLite store narrates its table creation
        if uri.startswith("sqlite:///") and mlflow.get_experiment_by_name(experiment) is None:
            db = Path(uri[len("sqlite:///"):])
            location = (db.parent / "mlartifacts").resolve().as_uri()
            try:
                mlflow.create_experiment(experiment, artifact_location=location)
            except mlflow.exceptions.MlflowException:
                pass  # created meanwhile by another process
        mlflow.set_experiment(experiment)


def flatten(cfg: dict, prefix: str = "") -> dict[str, str]:
    """Nested config -> {"a.b": "value"} for mlflow.log_params (values as strings, 500 chars max)."""
    out: dict[str, str] = {}
    for k, v in cfg.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = str(v)[:500]
    return out


# MLflow's advice that does not apply to rubdx's inputs: a dataset path that two registered source
# classes (the same local-artifact class) both accept, and integer columns in a signature whose
# inputs never carry missing values (blade counts, record parts)
_BENIGN = (r"The specified dataset source can be interpreted in multiple ways",
           r"Hint: Inferred schema contains integer column")


# MLflow's loggers whose INFO lines narrate routine work (a new SQLite store's tables, the input
# example checked against the signature): only their warnings and errors are shown
_CHATTY = ("mlflow.store.db.utils", "mlflow.pyfunc", "mlflow.models", "alembic")


@contextmanager
def quiet_mlflow() -> Iterator[None]:
    """Silence MLflow's benign warnings (``_BENIGN``) and routine INFO lines (``_CHATTY``) while
    logging; other warnings still show."""
    loggers = [logging.getLogger(name) for name in _CHATTY]
    levels = [lg.level for lg in loggers]
    with warnings.catch_warnings():
        for message in _BENIGN:
            warnings.filterwarnings("ignore", message=message, category=UserWarning)
        for lg in loggers:
            lg.setLevel(max(lg.getEffectiveLevel(), logging.WARNING))
        try:
            yield
        finally:
            for lg, level in zip(loggers, levels):
                lg.setLevel(level)


def log_dataset(data: Dataset, context: str) -> None:
    """Log the DATASET as an MLflow dataset input named by its path and manifest hash."""
    ident = data.identity()
    # list columns (the tip errors, the background table) give mlflow no schema: left out of it
    rec = data.records
    lists = [c for c in rec.columns
             if rec[c].dtype == object and len(rec) and isinstance(rec[c].iloc[0], (list, np.ndarray))]
    frame = rec.drop(columns=lists)
    with quiet_mlflow():
        ds = mlflow.data.from_pandas(frame, source=ident["path"], name=Path(ident["path"]).name,
                                     digest=ident["manifest_sha256"][:16])
        mlflow.log_input(ds, context=context)
    mlflow.log_params({f"{context}.dataset.{k}": str(v) for k, v in ident.items()})


def log_evaluation(metrics: dict, prefix: str, title: str) -> None:
    """Metrics, the confusion matrix as a figure and the full metrics as JSON."""
    import matplotlib.pyplot as plt

    from rubdx.models.metrics import confusion_figure, scalar_metrics

    mlflow.log_metrics(scalar_metrics(metrics, prefix))
    fig = confusion_figure(metrics["confusion_matrix"], title)
    mlflow.log_figure(fig, f"{prefix}confusion_matrix.png")
    plt.close(fig)
    mlflow.log_text(json.dumps(metrics, indent=2), f"{prefix}metrics.json")


def log_importances(names: list[str], values: np.ndarray, label: str) -> None:
    """Feature importances as JSON and a horizontal bar figure of the top 20."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = np.argsort(values)[::-1]
    mlflow.log_dict({names[i]: float(values[i]) for i in order}, "feature_importances.json")
    top = order[:20][::-1]
    fig, ax = plt.subplots(figsize=(6.5, 5.5), dpi=100)
    ax.barh([names[i] for i in top], values[top])
    ax.set_xlabel(label)
    ax.set_title("feature importances (top 20)")
    fig.tight_layout()
    mlflow.log_figure(fig, "feature_importances.png")
    plt.close(fig)


def requirements(torch: bool = False) -> list[str]:
    """The model's pip requirements (``RUNTIME``, and torch for the CNN), pinned to this process's
    versions and given, so MLflow does not infer them by re-loading the model in a subprocess.
    rubdx itself is not one: its code travels in the model's ``code`` directory."""
    from importlib.metadata import version

    names = RUNTIME + (("torch",) if torch else ())
    return [f"{p}=={version(p).split('+')[0]}" for p in names]


def _stage_code(dest: Path) -> Path:
    """A copy of the running rubdx package (its ``.py`` files: the ground, ``STAGES``) at ``dest/rubdx``,
    laid out as it is imported (``rubdx.models`` in ``rubdx/models``), for a model's ``code_paths``."""
    import importlib

    import rubdx

    root = dest / "rubdx"
    root.mkdir(parents=True)
    for f in Path(rubdx.__file__).parent.glob("*.py"):
        shutil.copy2(f, root / f.name)
    for stage in STAGES:
        src = Path(importlib.import_module(f"rubdx.{stage}").__file__).parent
        shutil.copytree(src, root / stage, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return root


@contextmanager
def keep_own_code() -> Iterator[None]:
    """Keep this process on its own rubdx. Loading a model with a ``code/`` folder through MLflow
    (``mlflow.pyfunc.load_model``, and ``save_model``'s check of the input example, which loads a
    temporary copy) puts that folder first on ``sys.path`` for good: rubdx modules imported after
    it, and every process spawned later (a dask cluster's workers), would run the model's copy,
    often a deleted temporary one (a dataset generated afterwards diverged). On exit ``sys.path``
    is restored and every rubdx module imported from outside this installation is dropped, so the
    next import finds the real one."""
    import sys

    import rubdx

    home = [Path(m.__file__).resolve().parent for m in (rubdx, *(sys.modules[f"rubdx.{s}"] for s in STAGES
                                                                   if f"rubdx.{s}" in sys.modules))]
    path = list(sys.path)
    try:
        yield
    finally:
        sys.path[:] = path
        for name, module in list(sys.modules.items()):
            file = getattr(module, "__file__", None)
            if (name == "rubdx" or name.startswith("rubdx.")) and file and not any(
                    Path(file).resolve().is_relative_to(h) for h in home):
                del sys.modules[name]


def log_model(artifacts: dict[str, str], example: pd.DataFrame, metadata: dict, pip_requirements: list[str]) -> None:
    """Log rubdx's pyfunc (``rubdx.models.pyfunc``, from code) with ``artifacts`` (key -> local
    file), the rubdx code and one input row, as the active run's artifacts at ``model``: so
    ``runs:/ID/model`` is the run's own folder and ``mlflow.register_model`` registers it as it is."""
    import os

    from rubdx.models import pyfunc

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # its check of the example: a local copy
    tmp = Path(tempfile.mkdtemp(prefix="rubdx-model-"))
    try:
        row = example.iloc[:1][list(pyfunc.INPUT_COLUMNS)].reset_index(drop=True)
        row["signal"] = [np.asarray(v, dtype=np.float64) for v in row["signal"]]
        row = row.astype({"fs_hz": float, "speed_hz": float, "n_blades": float})
        with quiet_mlflow(), keep_own_code():
            mlflow.pyfunc.save_model(str(tmp / "model"), python_model=str(Path(pyfunc.__file__)), artifacts=artifacts,
                                     signature=pyfunc.model_signature(), input_example=row, metadata=metadata,
                                     pip_requirements=pip_requirements, code_paths=[str(_stage_code(tmp / "src"))])
        mlflow.log_artifacts(str(tmp / "model"), "model")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
