"""``rubdx adapt`` on machines unlike the paper's rig: macro-F1 before (a paper-rig model) and after
adaptation, and the wall time of ``adapt``.

    .venv/bin/python benchmarks/bench_adapt.py --work /tmp/bench_adapt [--before-model URI] [--model hgb] \\
        [--rig rubdx|foreign] [--machines fan20,comp8,blisk24] [--n-test 50] [--n-per-class N] \\
        [--own N] [--out benchmarks/results/adapt.md]

Each machine gets 5 healthy recordings and a labelled test set of ``--n-test`` records per class
(another seed). ``--rig rubdx``: the machines of ``benchmarks/adapt_machines.py``, made by rubdx's
own simulator; ``--rig foreign``: those of ``benchmarks/foreign_rig.py``, a rig model written
without it (closed-form rotor, Hertzian pulses, modal casing, an aerodynamic blade-pass tone).
``--own N`` adds the ceiling: hgb trained on N labelled records per class of the machine itself
(a third seed), as if its rubs had been recorded. "Before" classifies the test set with
``--before-model`` (e.g. hgb trained on ``dataset=paper_rig``); a recording it refuses counts as
wrong. "After" runs ``rubdx adapt model=--model`` on the healthy recordings alone and classifies
the same set (with ``--model cnn1d``: the CNN with its batch norm anchored to them).
Everything goes through the command functions a user's command line reaches.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import pandas as pd
from sklearn.metrics import f1_score

ROOT = Path(__file__).resolve().parents[1]


def _benchmark_module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


machines = _benchmark_module("adapt_machines")
foreign = _benchmark_module("foreign_rig")
_protocol = _benchmark_module("evaluation_protocol")
markdown_table, publish = _protocol.markdown_table, _protocol.publish

from rubdx.classes import CLASSES  # noqa: E402
from rubdx.commands.adapt import adapt  # noqa: E402
from rubdx.commands.cli import compose  # noqa: E402
from rubdx.commands.generate import generate  # noqa: E402
from rubdx.commands.predict import predict  # noqa: E402
from rubdx.commands.train import train  # noqa: E402


def score(model: str, test: Path, table: Path, store: str) -> tuple[float, int]:
    """(macro-F1 with refused records counted wrong, number refused) of ``model`` on ``test``."""
    predict(compose("predict", [f"model={model}", f"input={test}", f"out={table}", f"tracking_uri={store}"]))
    pred = pd.read_csv(table)
    truth = pd.read_parquet(test / "records.parquet")[["record_id", "label"]]
    m = truth.merge(pred, on="record_id", how="left", suffixes=("_true", ""))
    label = m["label"].where(m["status"] == "ok", "refused")
    return float(f1_score(m["label_true"], label, labels=list(CLASSES), average="macro")), int((m["status"] != "ok").sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--before-model", default=None, help="a paper-rig model URI (before adaptation); none: skipped")
    ap.add_argument("--model", default="hgb", help="the model adapt trains (conf/model: hgb, cnn1d, ...)")
    ap.add_argument("--rig", choices=("rubdx", "foreign"), default="rubdx", help="which rig model makes the machines")
    ap.add_argument("--machines", default=None, help="comma-separated names (default: every machine of --rig)")
    ap.add_argument("--own", type=int, default=0, help="also train hgb on this many labelled records per class "
                    "of the machine (the ceiling); 0: skipped")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="more adapt overrides, e.g. adabn=false")
    ap.add_argument("--n-test", type=int, default=50, help="test records per class")
    ap.add_argument("--n-per-class", type=int, default=None, help="adapt's matched dataset, records per class "
                    "(default: adapt's own, conf/adapt.yaml)")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    store = f"sqlite:///{(a.work / 'mlflow.db').resolve()}"
    held_out = machines.HELD_OUT if a.rig == "rubdx" else foreign.HELD_OUT
    catalogue = {**(machines.MACHINES if a.rig == "rubdx" else foreign.FOREIGN_MACHINES), **held_out}
    rows = []
    for name in (a.machines.split(",") if a.machines else catalogue):
        m = catalogue[name]
        if a.rig == "rubdx":
            healthy, test = machines.make_machine(m, a.work, n_healthy=5, n_test_per_class=a.n_test)
        else:
            healthy = foreign.write_healthy(m, a.work / f"{name}_healthy", 5, seed=100)
            test = foreign.write_dataset(m, a.work / f"{name}_test", a.n_test, seed=101)
        speeds = m.speed_hz if a.rig == "rubdx" else m.speed_range_hz
        before, refused = (score(a.before_model, test, a.work / f"{name}_before.csv", store) if a.before_model
                           else (float("nan"), 0))
        out = a.work / f"{name}_adapted"
        started = time.perf_counter()
        uri = adapt(compose("adapt", [f"healthy={healthy}", f"meta={healthy / 'meta.csv'}", f"out={out}",
                                      *([f"n_per_class={a.n_per_class}"] if a.n_per_class is not None else []),
                                      f"tracking_uri={store}",
                                      f"model={a.model}", *a.set]))  # the matched dataset is reused across models
        wall = time.perf_counter() - started
        tag = "_".join([a.model, *a.set]).replace("=", "-")
        after, _ = score(uri, test, a.work / f"{name}_after_{tag}.csv", store)
        own = float("nan")
        if a.own:
            data = foreign.write_dataset(m, a.work / f"{name}_own", a.own, seed=102) if a.rig == "foreign" else \
                generate(machines.machine_config(m, a.work / f"{name}_own", a.own, 102), log=lambda _m: None)
            own_uri = train(compose("train", [f"data={data}", "model=hgb", f"tracking_uri={store}"]))
            own, _ = score(own_uri, test, a.work / f"{name}_own.csv", store)
        rows.append({"machine": name + (" (held out)" if name in held_out else ""), "blades": m.n_blades, "speeds (Hz)": f"{speeds[0]:g}-{speeds[1]:g}",
                     "fs (kHz)": m.fs_hz / 1000, "record (s)": m.duration_s, "before": round(before, 3),
                     "refused before": refused, f"after ({' '.join([a.model, *a.set])})": round(after, 3), "adapt wall (s)": round(wall),
                     **({f"own data ({a.own}/class)": round(own, 3)} if a.own else {})})
        print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    n_per_class = a.n_per_class if a.n_per_class is not None else compose("adapt", ["healthy=x", "out=x"])["n_per_class"]
    text = (f"`{' '.join(sys.argv)}`\n\n{markdown_table(table, index=False)}\n\n"
            f"{a.n_test} test records per class per machine (another seed than its healthy recordings); "
            f"adapt's matched dataset {n_per_class} records per class; 2 cores.\n")
    publish(text, a.out)


if __name__ == "__main__":
    main()
