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
    "model": {"evaluate": "model=runs:/<run_id>/model", "predict": "model=runs:/<run_id>/model",
              "report": "model=runs:/<run_id>/model"},
    "input": {"predict": "input=recordings/", "report": "input=recording.wav"},
}


def config_file(conf_dir: Path, sub: str) -> Path:
    return conf_dir / f"{sub}.yaml"


def groups_of(conf_dir: Path, sub: str) -> dict[str, list[str]]:
    """The config groups of the command's ``defaults`` list and the options each offers."""
    from omegaconf import OmegaConf

    defaults = OmegaConf.load(config_file(conf_dir, sub)).get("defaults") or []
    out = {}
    for entry in defaults:
        if not isinstance(entry, dict) and not hasattr(entry, "items"):
            continue
        for key, chosen in entry.items():
            group = str(key).split("@")[0]
            folder = conf_dir / group
            if folder.is_dir():
                options = sorted(p.stem for p in folder.glob("*.yaml"))
                out[f"{group} (default {chosen})"] = options
    return out


def command_help(conf_dir: Path, sub: str, usage_line: str) -> str:
    """The command's usage, its groups and its config file with the comments, hydra section cut."""
    path = config_file(conf_dir, sub)
    body = path.read_text().split("\nhydra:")[0].rstrip()
    lines = [usage_line, "", f"Config: {path} (override any key as key=value; nested keys as a.b=value)."]
    groups = groups_of(conf_dir, sub)
    if groups:
        lines += ["", "Config groups (choose with group=option):"]
        lines += [f"  {g}: {', '.join(opts)}" for g, opts in groups.items()]
    lines += ["", body, "",
              f"`rubdx {sub} --cfg job` prints the resolved config; `rubdx {sub} --hydra-help` hydra's own flags;",
              "hydra writes its run folder (resolved config, log) under outputs/ (hydra.run.dir=DIR moves it)."]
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
