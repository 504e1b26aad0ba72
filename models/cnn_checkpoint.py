"""The CNN trainer's checkpoint pieces: every random stream's state, saved and restored, so a
resumed run ends where an unbroken one does (bitwise; tests/test_cnn.py), and atomic saves."""
from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import torch

from rubdx.atomic import write_atomic


def rng_state(g: torch.Generator) -> dict:
    """torch's, the run's generator ``g``'s, Python's and numpy's random states, as tensors and
    plain values a ``torch.load(weights_only=True)`` reads back."""
    st = np.random.get_state()
    return {"torch": torch.get_rng_state(), "generator": g.get_state(), "python": random.getstate(),
            "numpy": (st[0], torch.from_numpy(st[1].astype(np.int64)), int(st[2]), int(st[3]), float(st[4]))}


def set_rng_state(state: dict, g: torch.Generator) -> None:
    """Restore what ``rng_state`` saved (``g``: the run's generator)."""
    torch.set_rng_state(state["torch"])
    g.set_state(state["generator"])
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    n = state["numpy"]
    np.random.set_state((n[0], n[1].numpy().astype(np.uint32), n[2], n[3], n[4]))


def save_atomic(obj, path: Path) -> None:
    """``torch.save`` under a temporary name, renamed into place (``rubdx.atomic``)."""
    write_atomic(path, lambda tmp: torch.save(obj, tmp))


def fresh_start_note(resume: bool, checkpoint: Path, run_file: Path, run_dir: Path) -> str:
    """What a run that starts afresh says: with ``resume``, that there was nothing to resume;
    without, which unfinished run's checkpoint it discards (its ``run_file`` without a model URI)
    and after which epoch; '' when it discards nothing."""
    import json

    if resume:
        return f"{run_dir}: no checkpoint to resume; starting afresh"
    if not checkpoint.is_file() or (run_file.is_file() and json.loads(run_file.read_text()).get("model_uri")):
        return ""
    epoch = torch.load(checkpoint, map_location="cpu", weights_only=True).get("epoch")
    return (f"{run_dir}: starting afresh, discarding its unfinished run's checkpoint after epoch {epoch} "
            "(model.resume=true continues it)")
