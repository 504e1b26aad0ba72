"""Two or more models read as one: the normalised mean of their log-probabilities
(``rubdx predict model=[URI_A,URI_B]``; where they disagree is ``predict``'s ``models_disagree``).

The same rule as a record's windows (``models.pooling``): the members look at the same recording,
so their evidence adds in log space and the result is the normalised geometric mean of their
probabilities, p_k ∝ exp(mean_m log p_mk). A class that one member finds nearly impossible loses
more than under an arithmetic mean; the members weigh alike.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from rubdx.errors import ModelError
from rubdx.models.domain import TrainingDomain
from rubdx.models.pooling import pool_proba


def combine(probas: list[np.ndarray]) -> np.ndarray:
    """(n, k) probabilities of the ensemble of the members' (n, k) probabilities (rows sum to 1):
    ``pooling.pool_proba`` over the members."""
    if not probas:
        raise ValueError("combine: no member probabilities")
    shapes = {p.shape for p in probas}
    if len(shapes) != 1:
        raise ValueError(f"combine: members disagree on the shape of their output {sorted(shapes)}")
    return pool_proba(np.stack(probas), axis=0)


@dataclass
class EnsembleModel:
    """Loaded models (``rubdx.models.loading.LoadedModel``) classified as one by ``combine``.

    The members must have been trained at one sampling rate and record length (the recordings
    are prepared once, for all of them); the first member's training domain flags the rows, and
    the severity estimates and evidence come from the first member that has them (a baseline, or a CNN
    logged since its severity regressors), the rub work too: NaN when that member predates its
    regressor, whatever the later members carry."""

    members: list

    def __post_init__(self):
        if len(self.members) < 2:
            raise ModelError("an ensemble needs two or more models")
        first = self.members[0].domain
        for m in self.members[1:]:
            d = m.domain
            if (d.fs_hz, d.n_samples) != (first.fs_hz, first.n_samples):
                raise ModelError(f"model {m.uri!r}: trained at {d.fs_hz:g} Hz on {d.n_samples}-sample records, "
                                 f"{self.members[0].uri!r} at {first.fs_hz:g} Hz on {first.n_samples}: "
                                 "an ensemble's models must share the rate and record length")

    @property
    def uri(self) -> str:
        return ",".join(m.uri for m in self.members)

    @property
    def kind(self) -> str:
        return "ensemble"

    @property
    def metadata(self) -> dict:
        return {**self.members[0].metadata, "model": "+".join(str(m.metadata.get("model")) for m in self.members)}

    @property
    def names(self) -> list[str]:
        return [str(m.metadata.get("model")) for m in self.members]

    @property
    def domain(self) -> TrainingDomain:
        d = self.members[0].domain
        return replace(d, min_samples=max(m.domain.min_samples for m in self.members))

    @property
    def count_rule(self):
        """The count rule of the member whose severity estimates the ensemble gives (``predict_members``)."""
        return next((m.count_rule for m in self.members if m.severity_steps() is not None), None)

    def predict_members(self, frame: pd.DataFrame) -> tuple[list[np.ndarray], pd.DataFrame | None, np.ndarray | None]:
        """(each member's (n, 4) probabilities, the first features and severity any member gives;
        the members after it are only asked for probabilities). Members with the same feature step
        or severity profiles compute them once (``models.loading``'s ``shared`` inputs)."""
        probas, features, severity, shared = [], None, None, {}
        for m in self.members:
            if features is not None:
                probas.append(m.predict_proba(frame, shared))
                continue
            p, features, severity = m.predict_explained(frame, shared)
            probas.append(p)
        return probas, features, severity

    def predict_explained(self, frame: pd.DataFrame) -> tuple[np.ndarray, pd.DataFrame | None, np.ndarray | None]:
        probas, features, severity = self.predict_members(frame)
        return combine(probas), features, severity

    def predict_proba(self, frame: pd.DataFrame) -> np.ndarray:
        shared: dict = {}
        return combine([m.predict_proba(frame, shared) for m in self.members])
