"""`rubdx --help` and `rubdx SUBCOMMAND --help` (issue 16, item 11): each command's own groups and
config file with its comments; one speed and one blade count for `generate`."""
from __future__ import annotations

import re
import subprocess
import sys

RUBDX = [sys.executable, "-m", "rubdx"]


def _help(*args: str) -> str:
    res = subprocess.run([*RUBDX, *args, "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_generate_help_shows_one_speed_and_one_blade_count() -> None:
    text = _help("generate")
    assert text.startswith("usage: rubdx generate out=DIR n_per_class=N seed=S")
    assert len(re.findall(r"^speed_hz:", text, re.M)) == 1 and len(re.findall(r"^n_blades:", text, re.M)) == 1
    assert "rig.speed_hz" not in text and "rig.n_blades" not in text
    groups = re.findall(r"^  (\w+): ", text.split("Config groups")[1].split("\n\n")[0], re.M)
    assert groups == ["rig", "dataset"]  # its own groups, not every folder of conf/
    assert "rig.KEY=value" in text and "sets top-level keys" in text
    assert "# dataset seed" in text  # the config's comments are its documentation


def test_predict_help_keeps_the_comments_and_has_no_groups() -> None:
    text = _help("predict")
    assert text.startswith("usage: rubdx predict model=URI input=PATH")
    assert "conf/apply/predict.yaml" in text and "Config groups" not in text
    assert "# MLflow model URI" in text and "hydra:" not in text
    assert re.search(r"^input: \?\?\? +#", text, re.M)  # every key says what it is


def test_top_level_help_names_both_config_folders() -> None:
    text = _help()
    assert "conf/SUBCOMMAND.yaml" in text and "conf/apply/SUBCOMMAND.yaml" in text
    for sub in ("generate", "train", "evaluate", "predict", "report", "adapt"):
        assert re.search(rf"^  {sub} ", text, re.M), sub


def test_hydra_options_after_the_overrides_still_work(tmp_path) -> None:
    """``rubdx SUBCOMMAND key=value ... --cfg job`` (the usage line's order): rubdx's own hydra
    override goes among the user's, so hydra's parser still takes them in one run."""
    res = subprocess.run([*RUBDX, "generate", f"out={tmp_path / 'd'}", "n_per_class=3", "--cfg", "job"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "n_per_class: 3" in res.stdout and not (tmp_path / "d").exists()


def test_options_written_with_dashes_are_refused_with_the_command_line_as_it_should_read(capsys) -> None:
    """``--key value`` and ``--key=value`` (argparse habits) exit 2 before any work, naming them and
    giving the key=value command line; hydra's own flags (--cfg job, -m) are not touched."""
    import pytest

    from rubdx.commands.cli import _dashed_options, main

    with pytest.raises(SystemExit) as done:
        main(["predict", "--model", "runs:/abc/model", "--input=rec/", "out=p.csv"])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "--model --input=rec/: options are key=value" in err
    assert "rubdx predict model=runs:/abc/model input=rec/ out=p.csv" in err
    assert _dashed_options("train", ["data=d", "--fast"]).endswith(
        "rubdx train data=d fast=VALUE (rubdx train --help lists the keys)")
    assert _dashed_options("generate", ["out=x", "--cfg", "job"]) == ""
    assert _dashed_options("generate", ["-m", "n_blades=9,16", "--multirun", "run_name=--x"]) == ""
    assert _dashed_options("generate", ["--multi", "n_blades=9,16", "--"]) == ""  # argparse's prefixes
    said = _dashed_options("train", ["--run_name", "my run", "--n-per-class", "3", "--offset", "-1"])
    assert "rubdx train 'run_name=my run' n_per_class=3 offset=-1 (" in said
