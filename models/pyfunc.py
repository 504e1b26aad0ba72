"""The one MLflow pyfunc of every rubdx model (the baselines and the CNN), logged from code.

``mlflow.pyfunc.log_model(python_model=<this file>)`` copies this file into the model and runs it
when the model loads, so nothing is unpickled: ``load_context`` reads the model's directory with
``rubdx.models.loading.load_model`` (the baselines' pipeline with skops and an explicit list of
trusted types, the CNN's weights with ``torch.load(weights_only=True)``). The rubdx code itself
travels with the model (its ``code`` directory, ``rubdx.models.tracking.log_model``), so a fresh
environment needs only the model's requirements.

Input (docs/contract.md, "Models"): one row per recording, columns ``signal`` (list of float,
m/s^2), ``fs_hz`` (its sampling rate, Hz), ``speed_hz`` (shaft speed, Hz; optional, missing or NaN
estimated from the signal by ``features.speed.estimate_record_speed``, as ``rubdx predict`` does),
``n_blades`` (a whole number; a float column, as ``Dataset.frame`` gives, is taken). Each recording is resampled to the model's rate and cut into its windows exactly as
``rubdx predict`` does (``rubdx.models.predict``). Output: ``p_normal``, ``p_unbalance``,
``p_light_rub``, ``p_severe_rub`` (CLASSES order) and ``label``.
"""
from __future__ import annotations

from pathlib import Path

import mlflow.pyfunc
import numpy as np
import pandas as pd

PIPELINE = "pipeline"  # artifact keys: the baselines' skops file; the CNN's weights and spec
WEIGHTS = "weights"
SPEC = "spec"
INPUT_COLUMNS = ("signal", "fs_hz", "speed_hz", "n_blades")


def model_signature():
    """The signature every rubdx model is logged with (the module docstring's input and output;
    ``n_blades`` of any type, as MLflow refuses both int -> float and float -> int in a column,
    and blade counts come as 12 and as 12.0; ``predict_recordings`` checks it)."""
    from mlflow.models import ModelSignature
    from mlflow.types.schema import AnyType, Array, ColSpec, Schema

    from rubdx.classes import CLASSES

    inputs = Schema([ColSpec(Array("double"), "signal"), ColSpec("double", "fs_hz"),
                     ColSpec("double", "speed_hz", required=False), ColSpec(AnyType(), "n_blades")])
    outputs = Schema([*(ColSpec("double", f"p_{c}") for c in CLASSES), ColSpec("string", "label")])
    return ModelSignature(inputs=inputs, outputs=outputs)


def predict_recordings(model, frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` (the input above) -> probabilities and label per row, as ``rubdx predict`` gives
    them; a row that cannot be classified (too short, no speed given nor estimable) is refused."""
    from rubdx.classes import CLASSES
    from rubdx.models.predict import DomainMargins, check_revolutions, classify, fit_to_model
    from rubdx.models.prepared import Prepared
    from rubdx.models.row_flags import estimate_speed

    missing = [c for c in ("signal", "fs_hz", "n_blades") if c not in frame.columns]
    if missing:
        raise ValueError(f"input lacks the columns {missing} (needs {list(INPUT_COLUMNS)}; docs/contract.md)")
    domain = model.domain
    speeds = frame["speed_hz"] if "speed_hz" in frame.columns else [None] * len(frame)
    preps = []
    for i, (signal, fs, speed, blades) in enumerate(zip(frame["signal"], frame["fs_hz"], speeds, frame["n_blades"])):
        if not float(blades).is_integer() or blades < 1:
            raise ValueError(f"row {i}: n_blades must be a whole number >= 1, got {blades!r}")
        p = fit_to_model(Prepared(file=str(i), n_blades=int(blades)), np.asarray(signal, dtype=np.float64),
                         float(fs), domain)
        if not p.error:
            if speed is not None and not pd.isna(speed):
                p.speed_hz, p.speed_source = float(speed), "given"
            elif not estimate_speed(p, domain):
                p.error = "no speed_hz given and none could be estimated from the signal"
        p.error = p.error or check_revolutions(p, domain)
        if p.error:
            raise ValueError(f"row {i}: {p.error}")
        preps.append(p)
    table = classify(model, preps, DomainMargins(0.0, 0.0))
    failed = table[table["status"] == "error"]
    if len(failed):  # a row the model could not read (models.batch_read) is refused, as a bad input is
        raise ValueError(f"row {failed['file'].iloc[0]}: {failed['error'].iloc[0]}")
    return table[[*(f"p_{c}" for c in CLASSES), "label"]].reset_index(drop=True)


class RubdxPyfunc(mlflow.pyfunc.PythonModel):
    """Recordings in (signal, fs_hz, speed_hz, n_blades), four probabilities and the label out.
    ``predict``'s input is typed as a DataFrame, which MLflow takes as "validate against the
    logged signature" (without a type hint it warns at class creation)."""

    def load_context(self, context) -> None:
        from rubdx.models.loading import load_model

        # every artifact lies in <model directory>/artifacts/
        self.model = load_model(str(Path(next(iter(context.artifacts.values()))).parents[1]))

    def predict(self, context, model_input: pd.DataFrame, params=None) -> pd.DataFrame:
        return predict_recordings(self.model, pd.DataFrame(model_input))


if __name__.startswith("code_model_"):  # run by MLflow as the model's code, not on a plain import
    mlflow.models.set_model(RubdxPyfunc())
