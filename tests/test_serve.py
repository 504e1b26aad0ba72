"""issue 16: every rubdx model is one pyfunc (docs/contract.md, "Models"): served with
``mlflow models serve``, and carrying what a fresh environment needs (its requirements and the
rubdx code)."""
from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rubdx.classes import CLASSES
from rubdx.dataset import Dataset
from rubdx.models.loading import load_model, resolve_model_dir
from rubdx.models.pyfunc import predict_recordings

PROBA = [f"p_{c}" for c in CLASSES]
# imported when present, skipped when not (each in a try/except ImportError)
OPTIONAL = {"psutil",  # opentelemetry.sdk.resources (through mlflow's tracing)
            "tqdm"}  # mlflow.utils.file_utils' artifact progress bar


@pytest.fixture(scope="module")
def model_dir(logreg_model, tmp_path_factory) -> Path:
    """A logistic-regression model, copied out of its store (what travels to a server)."""
    copy = tmp_path_factory.mktemp("serve") / "copied" / "model"
    shutil.copytree(resolve_model_dir(*logreg_model), copy)
    return copy


def _recordings(data: Path) -> pd.DataFrame:
    """Two held-out-style rows: one with its speed, one without (estimated), at half the length."""
    d = Dataset(data)
    rows = d.records.groupby("label").head(1).iloc[:2]
    sig = d.signals(rows).astype(np.float64)
    return pd.DataFrame({"signal": [sig[0], sig[1][: sig.shape[1] // 2]], "fs_hz": [d.fs_hz, d.fs_hz],
                         "speed_hz": [float(rows["speed_hz"].iloc[0]), np.nan], "n_blades": [12, 12]})


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_served_model_answers_a_posted_recording_with_probabilities_and_label(model_dir, train_dataset,
                                                                               tmp_path) -> None:
    port = _free_port()
    log = open(tmp_path / "serve.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "mlflow", "models", "serve", "-m", str(model_dir),
                             "--env-manager", "local", "-h", "127.0.0.1", "-p", str(port), "-w", "1"],
                            stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path,
                            env={**os.environ,  # the server runs uvicorn from the environment's bin
                                 "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"})
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"{url}/ping", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"mlflow models serve did not come up: {(tmp_path / 'serve.log').read_text()[-2000:]}")
                time.sleep(0.5)
        frame = _recordings(train_dataset)
        split = {"columns": list(frame.columns),
                 "data": [[r.signal.tolist(), r.fs_hz, None if np.isnan(r.speed_hz) else r.speed_hz, r.n_blades]
                          for r in frame.itertuples()]}
        req = urllib.request.Request(f"{url}/invocations", data=json.dumps({"dataframe_split": split}).encode(),
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                answer = pd.DataFrame(json.loads(r.read())["predictions"])
        except urllib.error.HTTPError as exc:
            pytest.fail(f"{exc}: {exc.read()[:2000]!r}")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()
    assert list(answer.columns) == [*PROBA, "label"]
    assert np.allclose(answer[PROBA].sum(axis=1), 1.0)
    assert list(answer["label"]) == [CLASSES[i] for i in np.argmax(answer[PROBA].to_numpy(), axis=1)]
    expected = predict_recordings(load_model(str(model_dir)), frame)  # as rubdx predict classifies them
    assert np.allclose(answer[PROBA].to_numpy(), expected[PROBA].to_numpy(), atol=1e-9)


def test_a_row_the_model_cannot_read_is_refused_not_answered_empty(model_dir, train_dataset, monkeypatch) -> None:
    """The served call refuses a recording whose read fails (predict isolates it as an error row;
    a served answer of NaN probabilities would pass for one)."""
    from rubdx.models.loading import LoadedModel

    model = load_model(str(model_dir))
    frame = _recordings(train_dataset)

    def breaks(self, frame, shared=None):
        raise IndexError("index 109 is out of bounds")

    monkeypatch.setattr(LoadedModel, "predict_explained", breaks)
    with pytest.raises(ValueError, match="row 0: classifying failed: IndexError: index 109"):
        predict_recordings(model, frame)


_PROBE = r"""
import importlib.metadata as md, importlib.util, json, sys
site = sys.argv[3]
sys.path.append(site)  # the packages, but not their .pth files: rubdx's editable install stays out
assert importlib.util.find_spec("rubdx") is None, "rubdx importable without the model's code"
import numpy as np, pandas as pd, mlflow.pyfunc
model = mlflow.pyfunc.load_model(sys.argv[1])
x = np.load(sys.argv[2])
out = model.predict(pd.DataFrame({"signal": [x], "fs_hz": [20480.0], "speed_hz": [float("nan")], "n_blades": [12]}))
owners = md.packages_distributions()
used = sorted({d for name, m in list(sys.modules.items()) if "." not in name
               and str(getattr(m, "__file__", None) or "").startswith(site) for d in owners.get(name, [])})
print(json.dumps({"rubdx": sys.modules["rubdx"].__file__, "label": out["label"].iloc[0], "used": used}))
"""


def _closure(requirements: list[str]) -> set[str]:
    """The distributions ``requirements`` install, with their dependencies (as installed here)."""
    import importlib.metadata as md

    from packaging.requirements import Requirement

    def norm(name: str) -> str:
        return name.lower().replace("_", "-").replace(".", "-")

    todo, seen = [Requirement(r) for r in requirements], set()
    while todo:
        req = todo.pop()
        if norm(req.name) in seen or (req.marker is not None and not req.marker.evaluate({"extra": ""})):
            continue
        seen.add(norm(req.name))
        todo.extend(Requirement(r) for r in (md.requires(req.name) or []))
    return seen


@pytest.mark.slow
def test_the_model_needs_only_its_requirements_and_its_own_code(model_dir, train_dataset, tmp_path) -> None:
    """Without the installed rubdx (site-packages without .pth files), the model loads its rubdx
    from its ``code`` directory, and every distribution it imports is in its requirements.txt or
    their dependencies: a fresh ``pip install -r requirements.txt`` serves it."""
    x = tmp_path / "x.npy"
    np.save(x, _recordings(train_dataset)["signal"].iloc[0])
    import sysconfig

    res = subprocess.run([sys.executable, "-I", "-S", "-c", _PROBE, str(model_dir), str(x),
                          sysconfig.get_paths()["purelib"]], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    probe = json.loads(res.stdout.strip().splitlines()[-1])
    assert Path(probe["rubdx"]).is_relative_to(model_dir / "code")
    assert probe["label"] in CLASSES
    requirements = (model_dir / "requirements.txt").read_text().split()
    norm = {u.lower().replace("_", "-") for u in probe["used"]}
    assert norm - _closure(requirements) - OPTIONAL == set(), requirements
