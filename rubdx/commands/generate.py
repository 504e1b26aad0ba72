"""``rubdx generate out=DIR n_per_class=N seed=S [workers=W]`` (conf/generate.yaml)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from rubdx.datagen.generate import GenerateSpec, run_generation


def generate(cfg: dict, log: Callable[[str], None] = print) -> Path:
    """Validate ``cfg`` (every key, before any simulation), then run or finish the job."""
    return run_generation(GenerateSpec.from_config(cfg), log=log)
