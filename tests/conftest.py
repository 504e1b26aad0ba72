"""Shared fixtures: the project's own configs, loaded the way the command line loads them."""
from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

CONF = Path(__file__).resolve().parents[1] / "conf"


def load_conf(group: str, name: str) -> dict:
    return OmegaConf.to_container(OmegaConf.load(CONF / group / f"{name}.yaml"), resolve=True)


@pytest.fixture(scope="session")
def rig_cfg() -> dict:
    return load_conf("rig", "paper_rig")
