"""The CNN's MLflow pyfunc is rubdx's one pyfunc, ``rubdx.models.pyfunc`` (issue 16: every model
takes the same input and gives the same output); this module keeps the names the CNN's trainer
logs its artifacts under. A CNN logged before carries its own copy of the old wrapper."""
from __future__ import annotations

from rubdx.models.pyfunc import SPEC, WEIGHTS, RubdxPyfunc

CNNPyfunc = RubdxPyfunc
__all__ = ["CNNPyfunc", "SPEC", "WEIGHTS"]
