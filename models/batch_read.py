"""Reading a batch of prepared recordings through a model (``models.predict.classify``): every
window in one frame, and, should the batch fail, each recording alone, so that a file no check
foresaw breaking the features costs its own row only (README "Classifying recordings": every
bad input is an error row and the other files are still classified). ``preps``: the
``models.predict.Prepared`` recordings with windows."""
from __future__ import annotations

import numpy as np
import pandas as pd

from rubdx.models.ensemble import combine
from rubdx.models.loading import LoadedModel

def _frame_of(preps: list, fs_hz: float) -> pd.DataFrame:
    """The model input frame of every window of ``preps`` (at the model's ``fs_hz``), in order."""
    return pd.DataFrame({"signal": [w for p in preps for w in p.windows],
                         "fs_hz": [fs_hz for p in preps for _ in p.windows],
                         "speed_hz": [p.speed_hz for p in preps for _ in p.windows],
                         "n_blades": [p.n_blades for p in preps for _ in p.windows]})


def _read(model: LoadedModel, preps: list) -> tuple:
    """(window probabilities, features, raw severity, the members' probabilities or None) of every
    window of ``preps``, read in one batch."""
    frame = _frame_of(preps, model.domain.fs_hz)
    members = getattr(model, "predict_members", None)
    if members is None:
        return (*model.predict_explained(frame), None)
    member_proba, features, severity = members(frame)
    return combine(member_proba), features, severity, member_proba


def read_isolating_failures(model: LoadedModel, preps: list) -> tuple[list, tuple]:
    """``_read`` of ``preps`` in one batch; should the batch fail, of each recording alone, so that
    one that no check foresaw breaking the features becomes an error row (its ``error`` set, its
    windows dropped) and the others are still classified. Returns the recordings read and their reads."""
    try:
        return preps, _read(model, preps)
    except Exception as exc:  # noqa: BLE001 - reported per recording below
        if len(preps) == 1:
            preps[0].error, preps[0].windows = f"classifying failed: {type(exc).__name__}: {exc}", None
            return [], (None,) * 4
    read, parts = [], []
    for p in preps:
        got, one = read_isolating_failures(model, [p])
        if got:
            read.append(p)
            parts.append(one)
    if not read:
        return [], (None,) * 4
    proba = np.concatenate([q[0] for q in parts])
    features = None if parts[0][1] is None else pd.concat([q[1] for q in parts], ignore_index=True)
    severity = None if parts[0][2] is None else np.concatenate([q[2] for q in parts])
    member_proba = None if parts[0][3] is None else [np.concatenate(m) for m in zip(*(q[3] for q in parts))]
    return read, (proba, features, severity, member_proba)
