"""The ``rubdx`` console command: one hydra application per subcommand, all over ``conf/``.

``rubdx SUBCOMMAND [key=value ...] [-m] [--help] [--cfg job]``: the subcommand picks its config
(``conf/SUBCOMMAND.yaml``, or ``conf/apply/SUBCOMMAND.yaml`` for the commands that take
``model=URI``) and the function of ``rubdx.commands.SUBCOMMAND`` that runs it; everything after it
is hydra's. Those functions take the plain resolved dict, so tests call them without a command
line (``compose`` gives the dict the command line would).

Exit codes: 0 done, 2 bad usage or a config refused before any work, 1 a failure while working,
3 from predict (some files failed, the others written) and report (the model could not classify
the signal, the page written), 130 on Ctrl-C.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Callable

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"  # the checkout's conf/ (editable install)
# Commands that take `model=URI` read their config from conf/apply, where no `model` config group
# is in hydra's search path (in conf/, `model=` selects the group conf/model of `rubdx train`).
APPLY_COMMANDS = {"evaluate", "predict", "report"}

# subcommand -> "module:function" taking the resolved config dict
COMMANDS: dict[str, str] = {
    "generate": "rubdx.commands.generate:generate",
    "train": "rubdx.commands.train:train",
    "evaluate": "rubdx.commands.evaluate:evaluate",
    "predict": "rubdx.commands.predict:predict",
    "report": "rubdx.commands.report:main",
    "adapt": "rubdx.commands.adapt:adapt",
}

LOG_ON_FIRST_MESSAGE = "+hydra.job_logging.handlers.file.delay=true"  # logging.FileHandler(delay=True)

USAGE = """usage: rubdx SUBCOMMAND [key=value ...] [-m] [--help] [--cfg job]

subcommands:
  generate   simulate a labelled DATASET: rubdx generate out=DIR n_per_class=N seed=S [workers=W]
  train      fit a classifier, log it to MLflow: rubdx train data=DIR model=logreg|svm|rf|hgb|cnn1d
  evaluate   score a model on a DATASET: rubdx evaluate model=URI data=DIR
  predict    classify recordings: rubdx predict model=URI input=PATH [meta=CSV] out=FILE
  report     the paper's figures, PNGs + HTML: rubdx report input=PATH [record=ID] [meta=CSV] [model=URI] out=DIR
  adapt      a model for a new machine from its healthy recordings: rubdx adapt healthy=DIR [meta=CSV] out=DIR [model=M]

Each subcommand is a hydra application over conf/SUBCOMMAND.yaml (evaluate, predict and report:
conf/apply/SUBCOMMAND.yaml); `rubdx SUBCOMMAND --help` lists its config groups and keys.
"""


def _load(target: str) -> Callable[[dict], object]:
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)


def _run_task(sub: str, cfg) -> None:
    """Hydra task body: resolve the config, run the stage, map refusals to exit code 2."""
    from omegaconf import OmegaConf

    from rubdx.errors import REFUSALS

    missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not str(k).startswith("hydra"))
    if missing:
        from rubdx.commands.help import missing_key_message

        for key in missing:
            print(f"rubdx {sub}: error: {missing_key_message(sub, str(key))}", file=sys.stderr)
        raise SystemExit(2)
    plain = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    try:
        module = importlib.import_module(COMMANDS[sub].split(":")[0])
        if hasattr(module, "check_overrides"):  # keys the command refuses to take from the command line
            from hydra.core.hydra_config import HydraConfig

            module.check_overrides([str(o) for o in HydraConfig.get().overrides.task], plain)
        result = _load(COMMANDS[sub])(plain)
    except REFUSALS as exc:
        print(f"rubdx {sub}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    if isinstance(result, int) and not isinstance(result, bool) and result:
        raise SystemExit(result)  # a command that returns its exit code (predict: 3)


def config_dir(sub: str) -> Path:
    return CONF_DIR / "apply" if sub in APPLY_COMMANDS else CONF_DIR


def compose(sub: str, overrides: list[str] | None = None) -> dict:
    """The resolved config dict that ``rubdx SUB overrides...`` would run with (for tests and
    notebooks: the same config files and override grammar as the command line)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    # inside a running command (rubdx adapt composes generate's config) hydra is already set up:
    # set it aside for this composition and put it back after
    running = GlobalHydra.instance().hydra if GlobalHydra.instance().is_initialized() else None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir(sub)), version_base="1.3", job_name=sub):
            cfg = hydra_compose(config_name=sub, overrides=list(overrides or []))
    finally:
        if running is not None:
            GlobalHydra.instance().initialize(running)
    return OmegaConf.to_container(cfg, resolve=True)


def _check_overrides(sub: str, rest: list[str]) -> None:
    """Refuse a misspelt key before hydra does, naming the closest real keys (hydra would only
    suggest ``+key=`` to add it). Sweeps (``-m``) and hydra's own flags are left to hydra."""
    if any(a.startswith("-") for a in rest):
        return
    overrides = [a for a in rest if "=" in a and not a.startswith(("+", "~", "hydra."))]
    if not overrides:
        return
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from rubdx.commands.help import dotted_keys, unknown_key_message

    try:
        compose(sub, overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        text = str(exc)
        for a in overrides:
            key, value = a.split("=", 1)
            if f"Could not find '{key}/{value}'" in text:  # a config group's option that does not exist
                options = sorted(p.stem for p in (config_dir(sub) / key).glob("*.yaml"))
                print(f"rubdx {sub}: error: {key}={value}: no such {key} config; one of {' | '.join(options)}",
                      file=sys.stderr)
                raise SystemExit(2) from None
            if f"'{key}'" in text and ("Could not override" in text or "not in struct" in text
                                        or "Could not find" in text):
                groups = [a2.split("=", 1)[0] for a2 in overrides if a2 != a]
                known = dotted_keys(compose(sub, [o for o in overrides if o.split("=", 1)[0] in groups]))
                print(f"rubdx {sub}: error: {unknown_key_message(key, known)}", file=sys.stderr)
                raise SystemExit(2) from None
        unreadable = _unreadable_override(overrides)
        if unreadable:
            print(f"rubdx {sub}: error: {unreadable}", file=sys.stderr)
            raise SystemExit(2) from None
        print(f"rubdx {sub}: error: {text.splitlines()[0] if text else type(exc).__name__}", file=sys.stderr)
        raise SystemExit(2) from None


def _unreadable_override(overrides: list[str]) -> str:
    """What is wrong with the first of ``overrides`` that hydra's override grammar cannot read (a
    placeholder such as ``<run_id>`` left in, or a character the grammar reserves), '' if none."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    for a in overrides:
        try:
            parser.parse_override(a)
        except HydraException:
            if "<" in a and ">" in a:
                return (f"{a}: holds a placeholder (<...>): put the real value there (rubdx train and rubdx "
                        "adapt print the model URI last: runs:/RUN_ID/model)")
            key, value = a.split("=", 1)
            return (f"{a}: hydra cannot read this value: one with ( ) [ ] {{ }} < > , or spaces goes in quotes "
                    f"inside the shell's: \"{key}='{value}'\"")
    return ""


# hydra 1.3's own command-line flags (`python app.py --hydra-help`): left to hydra
HYDRA_FLAGS = {"-m", "--multirun", "-c", "--cfg", "-p", "--package", "-i", "--info", "--resolve", "-r", "--run",
               "--hydra-help", "--version", "-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir",
               "--experimental-rerun", "-sc", "--shell-completion"}


def _dashed(arg: str) -> bool:
    """``arg`` is ``--key`` or ``--key=value`` and no hydra flag, nor a prefix of one (argparse takes
    ``--multi`` for ``--multirun``), nor the bare ``--``."""
    name = arg.split("=", 1)[0]
    return (arg.startswith("--") and name != "--"
            and not any(f.startswith(name) for f in HYDRA_FLAGS if f.startswith("--")))


def _is_value(arg: str) -> bool:
    """``arg`` reads as an option's value: no flag (a negative number is a value) and no override."""
    try:
        float(arg)
        return True
    except ValueError:
        return not arg.startswith("-") and "=" not in arg


def _dashed_options(sub: str, rest: list[str]) -> str:
    """The error for options written ``--key value`` or ``--key=value`` (rubdx takes ``key=value``),
    giving the command line as it should read (shell-quoted; ``-`` in a key read as ``_``, as the
    config's keys are written); '' if there are none."""
    import shlex

    if not any(_dashed(a) for a in rest):
        return ""
    fixed, dashed, i = [], [], 0
    while i < len(rest):
        a = rest[i]
        if _dashed(a):
            dashed.append(a)
            key, _, value = a[2:].partition("=")
            if "=" not in a and i + 1 < len(rest) and _is_value(rest[i + 1]):
                value, i = rest[i + 1], i + 1
            a = f"{key.replace('-', '_')}={value or 'VALUE'}"
        fixed.append(shlex.quote(a))
        i += 1
    return (f"{' '.join(dashed)}: options are key=value, without dashes: rubdx {sub} {' '.join(fixed)} "
            f"(rubdx {sub} --help lists the keys)")


def main(argv: list[str] | None = None) -> None:
    """``rubdx SUBCOMMAND ...``; a closed stdout (``rubdx train --help | head``) ends quietly, and
    Ctrl-C with one line and exit code 130 (128 + SIGINT, the shells' convention)."""
    try:
        _main(argv)
    except KeyboardInterrupt:
        print("\nrubdx: interrupted. Every file rubdx writes is written whole or not at all (rubdx.atomic): "
              "what is there is complete, what is not was not written.", file=sys.stderr)
        raise SystemExit(130) from None
    except BrokenPipeError:
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        raise SystemExit(0) from None


def _main(argv: list[str] | None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        raise SystemExit(0 if argv else 2)
    sub, rest = argv[0], argv[1:]
    if sub not in COMMANDS:
        print(f"rubdx: unknown subcommand {sub!r}\n\n{USAGE}", file=sys.stderr)
        raise SystemExit(2)
    if "--help" in rest or "-h" in rest:
        from rubdx.commands.help import command_help

        usage = next(line.strip() for line in USAGE.splitlines() if line.strip().startswith(sub + " "))
        sys.stdout.write(command_help(config_dir(sub), sub, usage))
        sys.stdout.flush()
        raise SystemExit(0)
    dashed = _dashed_options(sub, rest)
    if dashed:
        print(f"rubdx {sub}: error: {dashed}", file=sys.stderr)
        raise SystemExit(2)
    _check_overrides(sub, rest)
    import hydra

    started = {"task": False}

    @hydra.main(config_path=str(config_dir(sub)), config_name=sub, version_base="1.3")
    def app(cfg) -> None:
        started["task"] = True
        _run_task(sub, cfg)

    sys.argv = [f"rubdx {sub}", *rest]
    if not any(a.lstrip("+~").startswith(("hydra/job_logging", "hydra.job_logging")) for a in rest):
        # rubdx prints what it says: the run folder's SUBCOMMAND.log is opened only when a library
        # logs something, so an empty log file is never left beside the resolved config. It goes
        # among the user's overrides (hydra's parser takes them in one run: `-m a=1 b=2`, `a=1 --cfg job`)
        at = next((i for i, a in enumerate(rest) if "=" in a and not a.startswith("-")), len(rest))
        sys.argv = [f"rubdx {sub}", *rest[:at], LOG_ON_FIRST_MESSAGE, *rest[at:]]
    try:
        app()
    except SystemExit as exc:
        # hydra exits 1 on an override it cannot apply (unknown key, bad value): that is usage
        if exc.code == 1 and not started["task"]:
            raise SystemExit(2) from None
        raise
