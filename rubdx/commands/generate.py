"""``rubdx generate out=DIR n_per_class=N seed=S [workers=W]`` (conf/generate.yaml)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from rubdx.datagen.generate import GenerateSpec, open_output, run_generation, unapplied_rig_keys
from rubdx.errors import ConfigError


def generate(cfg: dict, log: Callable[[str], None] = print) -> Path:
    """Validate ``cfg`` (every key, before any simulation), then run or finish the job."""
    return run_generation(GenerateSpec.from_config(cfg), log=log)


def check_generation(cfg: dict) -> GenerateSpec:
    """``cfg`` validated, and its ``out`` checked as the job would check it (nothing written)."""
    spec = GenerateSpec.from_config(cfg)
    open_output(spec)
    return spec


def check_overrides(overrides: list[str], cfg: dict) -> None:
    """Refuse a command-line override of a rig value that cannot apply to a dataset (the rig
    preset's own ``speed_hz`` and ``n_blades``, the values drawn per record), naming the key that
    does apply: otherwise it would be silently ignored (``rubdx.datagen.generate.unapplied_rig_keys``)."""
    unused = unapplied_rig_keys(cfg)
    for override in overrides:
        if override.startswith("~") or "=" not in override:
            continue
        key, value = override.lstrip("+").split("=", 1)
        name = key[len("rig."):] if key.startswith("rig.") else None
        if name in unused:
            hint = (f"; give {name}={value}" if name in ("speed_hz", "n_blades") else
                    f"; give randomize.{name}={value} (one value) or a [low, high] range"
                    if name in (cfg.get("randomize") or {}) else "")
            raise ConfigError(f"{key}: does not apply to a dataset: {unused[name]}{hint}")
