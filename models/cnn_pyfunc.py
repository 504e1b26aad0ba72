"""The MLflow pyfunc wrapper of the CNN: weights (torch state_dict) and spec (JSON) as artifacts.

Logged as a model from code (``mlflow.pyfunc.log_model(python_model=<this file>)``): MLflow copies
this file into the model and runs it when loading, so nothing is unpickled: the weights are read
with ``torch.load(weights_only=True)`` and the architecture and preprocessing from JSON. The
network and preprocessing code is ``rubdx.models.cnn_inference`` (with ``cnn_net`` and
``cnn_input``) of the installed rubdx.
``rubdx.models.loading.load_model`` unwraps the python model and calls ``predict_proba``.
"""
from __future__ import annotations

import json
import warnings

import mlflow.pyfunc
import numpy as np

WEIGHTS = "weights"  # artifact keys
SPEC = "spec"


# MLflow checks predict's type hints when the class is created and warns that there are none:
# the model has a signature (logged with an input example), which is what it validates against.
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*[Tt]ype hint", category=UserWarning)

    class CNNPyfunc(mlflow.pyfunc.PythonModel):
        """Frame with columns signal, fs_hz, speed_hz, n_blades -> (n, 4) probabilities, CLASSES order."""

        def load_context(self, context) -> None:
            from rubdx.models.cnn_inference import CNNPredictor

            with open(context.artifacts[SPEC]) as fh:
                spec = json.load(fh)
            self.predictor = CNNPredictor.load(context.artifacts[WEIGHTS], spec)

        def predict_proba(self, frame) -> np.ndarray:
            return self.predictor.predict_proba(frame)

        def predict(self, context, model_input, params=None) -> np.ndarray:
            return self.predict_proba(model_input)


if __name__.startswith("code_model_"):  # run by MLflow as the model's code, not on a plain import
    mlflow.models.set_model(CNNPyfunc())
