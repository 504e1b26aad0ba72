"""What ``rubdx SUBCOMMAND --help`` prints, and the messages for a missing or misspelt key.

Hydra's own help shows the composed config without its comments and every config group under
``conf/``; rubdx's help shows the command's config file as written (its comments are the
documentation of each key) and only the groups that command uses.
"""
from __future__ import annotations

import difflib
from pathlib import Path

# a value to show for a required key, per command (the key alone when the command has none)
EXAMPLES = {
    "out": {"generate": "out=data/smoke", "predict": "out=predictions.csv", "report": "out=reports/rec1"},
    "data": {"train": "data=data/smoke", "evaluate": "data=data/rig_seed1"},
    "model": {"evaluate": "model=runs:/RUN_ID/model", "predict": "model=runs:/RUN_ID/model",
              "report": "model=runs:/RUN_ID/model"},
    "input": {"predict": "input=recordings/", "report": "input=recording.wav"},
}


def config_file(conf_dir: Path, sub: str) -> Path:
    return conf_dir / f"{sub}.yaml"


def _package(conf_dir: Path, group: str, entry_key: str, chosen: str) -> str:
    """Where a group's keys land in the command's config: ``_global_`` (top level) or a key path."""
    option = conf_dir / group / f"{chosen}.yaml"
    head = option.read_text().splitlines()[:3] if option.is_file() else []
    for line in head:
        if line.startswith("# @package "):
            return line.split("@package", 1)[1].strip()
    return entry_key.split("@")[1] if "@" in entry_key else group


def groups_of(conf_dir: Path, sub: str) -> list[str]:
    """One line per config group of the command's ``defaults`` list: its options, the default and
    where its keys land (a key path to override them under, or the top level)."""
    from omegaconf import OmegaConf

    defaults = OmegaConf.load(config_file(conf_dir, sub)).get("defaults") or []
    out = []
    for entry in defaults:
        if not isinstance(entry, dict) and not hasattr(entry, "items"):
            continue
        for key, chosen in entry.items():
            group = str(key).split("@")[0]
            folder = conf_dir / group
            if folder.is_dir():
                options = " | ".join(sorted(p.stem for p in folder.glob("*.yaml")))
                package = _package(conf_dir, group, str(key), str(chosen))
                where = "sets top-level keys" if package == "_global_" else f"its keys: {package}.KEY=value"
                out.append(f"{group}: {options} (default {chosen}, conf/{group}/{chosen}.yaml); {where}")
    return out


def command_help(conf_dir: Path, sub: str, usage_line: str) -> str:
    """The command's usage, its groups and its config file with the comments, hydra section cut.
    ``usage_line``: the command's line of ``rubdx --help``, "NAME   what it does: rubdx NAME ARGS"."""
    path = config_file(conf_dir, sub)
    body = path.read_text().split("\nhydra:")[0].rstrip()
    what, _, args = usage_line.strip().split(None, 1)[1].partition(": rubdx ")
    lines = [f"usage: rubdx {args}" if args else f"usage: rubdx {sub}", "", what[:1].upper() + what[1:] + ".", "",
             f"Config: {path} (override any key as key=value; nested keys as a.b=value)."]
    groups = groups_of(conf_dir, sub)
    if groups:
        lines += ["", "Config groups (choose one option with group=option):"]
        lines += [f"  {g}" for g in groups]
    lines += ["", body, "",
              f"`rubdx {sub} --cfg job` prints the resolved config; `rubdx {sub} --hydra-help` hydra's own flags;",
              "hydra writes its run folder (the resolved config in .hydra/) under outputs/ (hydra.run.dir=DIR moves it)."]
    return "\n".join(lines) + "\n"


def missing_key_message(sub: str, key: str) -> str:
    example = EXAMPLES.get(key, {}).get(sub, f"{key}=...")
    return f"{key}: required; give it on the command line, e.g. rubdx {sub} {example}"


def dotted_keys(cfg: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in cfg.items():
        out.append(f"{prefix}{k}")
        if isinstance(v, dict):
            out += dotted_keys(v, f"{prefix}{k}.")
    return out


def unknown_key_message(key: str, known: list[str]) -> str:
    """A key the config does not have, with the closest real keys (by spelling)."""
    close = difflib.get_close_matches(key, known, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(close)}?" if close else "; `--help` lists the keys"
    return f"{key}: no such key{hint}"
