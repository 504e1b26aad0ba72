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


@pytest.fixture(scope="session")
def train_dataset(tmp_path_factory) -> Path:
    """A small labelled DATASET (12 records per class, 1 s) shared by the training tests."""
    from rubdx.commands.generate import generate
    from rubdx.commands.cli import compose

    out = tmp_path_factory.mktemp("data") / "train"
    return generate(compose("generate", [f"out={out}", "n_per_class=12", "duration_s=1.0", "seed=3",
                                         "records_per_part=16", "workers=2"]), log=lambda _: None)


@pytest.fixture(scope="session")
def other_seed_dataset(tmp_path_factory) -> Path:
    """Records of the same distribution drawn with another seed (a test set no model saw)."""
    from rubdx.commands.generate import generate
    from rubdx.commands.cli import compose

    out = tmp_path_factory.mktemp("data") / "other"
    return generate(compose("generate", [f"out={out}", "n_per_class=6", "duration_s=1.0", "seed=4",
                                         "records_per_part=16", "workers=2"]), log=lambda _: None)


@pytest.fixture(scope="session")
def logreg_model(train_dataset, tmp_path_factory) -> tuple[str, str]:
    """(model URI, tracking store): logistic regression trained once on ``train_dataset``
    (``rubdx train data=... model=logreg``), for the tests of that run (test_train) and those that
    need a trained baseline (predict, report, serve, the ensemble's member). A test that adds runs
    to this store must not count its runs."""
    from rubdx.commands.cli import compose
    from rubdx.commands.train import train

    store = f"sqlite:///{tmp_path_factory.mktemp('mlflow') / 'mlflow.db'}"
    return train(compose("train", [f"data={train_dataset}", "model=logreg", f"tracking_uri={store}"])), store


@pytest.fixture(autouse=True)
def _own_rubdx():
    """Every test ends on this checkout's rubdx: a model loaded in-process with
    ``mlflow.pyfunc.load_model`` puts the model's ``code/`` copy first on ``sys.path`` for the
    rest of the process, and processes spawned later (a dask cluster's workers) would import
    rubdx from that copy (``rubdx.models.tracking.keep_own_code``)."""
    from rubdx.models.tracking import keep_own_code

    with keep_own_code():
        yield
