"""``rubdx train model=cnn1d``: train the WDCNN-style CNN on CPU, track it in MLflow.

The command layer (``rubdx.commands.train.cnn_settings``) parses conf/model/cnn1d.yaml into a
``CNNTrainSettings``; ``train_cnn`` takes it. The network is ``cnn_net``, the signal preparation
``cnn_input``, the window stores and augmentation ``cnn_data``, the spec and inference
``cnn_inference``.

- Split by record with ``models.splits.split_records`` exactly as the baselines (same seed and
  fractions, so the same held-out test records).
- Training windows are read straight from the dataset's memory-mapped parts (a ``WindowDataset``
  over (record, offset) pairs, ``train_hop`` apart, jittered); with order tracking the training
  records are first resampled, chunk by chunk, into one memory-mapped .npy in the run folder, and
  windows are read from there. Augmentation (gain, white noise, offset, time stretch) on the
  training side only; validation and test use the inference path (``CNNPredictor``).
- AdamW, OneCycle (or cosine) learning rate per batch, early stopping on the validation records'
  macro-F1, clean and with noise at ``val_noise_snr_db`` (their mean; ties: lower mean log-loss;
  ``models.cnn_validation``), the best epoch's weights kept.
- Then the record head (``model.record_head``, ``models.cnn_record_head``) is fitted on the training records'
  mean embeddings, before the val and test metrics, which score the model as logged.
- A checkpoint after every epoch in the run folder (model, optimizer, scheduler, RNG states,
  epoch, best score and weights, history); ``model.resume=true`` continues from it and ends
  where an unbroken run ends (bitwise: tests/test_cnn.py), re-opening the same MLflow run.
- Seeded and deterministic on CPU: ``torch.use_deterministic_algorithms``, one seeded
  ``torch.Generator`` for the sampler, offsets and augmentation, ``num_workers=0``, fixed threads.
  ``model.device=auto`` trains on a CUDA GPU when torch sees one (batches moved to it; windows
  are still read and augmented on the CPU), else on the CPU; the logged weights are always CPU.

The model is logged as an MLflow pyfunc (``models/cnn_pyfunc.py``, from code): a state_dict saved with
``torch.save`` (read back with ``weights_only=True``), a JSON spec and the severity pipeline (skops,
``train.severity_pipeline``); no pickle.

Order tracking (``model.order_tracking.enabled``) is off by default: it measured as good or
worse with both training recipes tried (``benchmarks/results/cnn_order_tracking.md``).
"""
from __future__ import annotations

import json
import random
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import torch
from torch.utils.data import BatchSampler, DataLoader, RandomSampler

from rubdx.atomic import save_json_atomic
from rubdx.features.spectral import log_rms
from rubdx.models import tracking
from rubdx.models.adabn import anchor_predictor
from rubdx.models.cnn_checkpoint import fresh_start_note, rng_state, save_atomic, set_rng_state
from rubdx.models.cnn_data import Augment, DatasetStore, WindowDataset, build_flat_store
from rubdx.models.cnn_inference import CNNPredictor, model_spec
from rubdx.models.cnn_input import OrderTracking, Preprocessing
from rubdx.models.cnn_record_head import fit_record_head
from rubdx.models.cnn_net import Architecture, build_network, make_deterministic, n_parameters, resolve_device
from rubdx.models.domain import TrainingDomain
from rubdx.models.loading import MODEL_FORMAT, SEVERITY
from rubdx.models.metrics import classification_metrics
from rubdx.models.cnn_validation import ValidationSets, predict_rows
from rubdx.models.splits import split_records
from rubdx.models.train import require_severity_columns, severity_pipeline
from rubdx.models.train_settings import TrainSettings
from rubdx.classes import CLASSES
from rubdx.dataset import Dataset, config_hash
from rubdx.errors import ConfigError

CHECKPOINT = "checkpoint.pt"
RUN_FILE = "run.json"
# model-config keys that do not change what a run computes (not part of the run folder's hash)
VOLATILE = ("resume", "run_dir", "checkpoint_dir", "halt_after_epoch")


class TrainingHalted(RuntimeError):
    """Raised by ``halt_after_epoch`` (tests): the run stops as if killed after a checkpoint."""


@dataclass(frozen=True)
class TrainingParams:
    """``model.training`` without its augmentation: epochs and early stopping, batches, window
    hops (samples), AdamW and its learning-rate schedule (per batch)."""

    epochs: int
    patience: int  # epochs without a better validation score before stopping
    batch_size: int
    train_hop: int
    eval_hop: int
    lr: float  # peak learning rate
    weight_decay: float
    schedule: str  # onecycle | cosine
    pct_start: float = 0.3  # onecycle's warm-up share
    label_smoothing: float = 0.0
    val_noise_snr_db: tuple[float, ...] = ()  # noisy copies of the validation records (models.cnn_validation)


@dataclass(frozen=True)
class CNNTrainSettings:
    """One CNN training run (conf/train.yaml with model=cnn1d), parsed and checked at the edge.

    ``identity`` is what the run folder's hash covers (seed, split and the model config without
    the ``VOLATILE`` keys, as resolved); ``params`` the run's MLflow parameters (the resolved
    config, flattened)."""

    data: Path
    seed: int
    val_fraction: float
    test_fraction: float
    name: str
    window: int
    scale: str  # input scaling: signed_log | linear (cnn_net.SignedLog)
    a0_m_s2: float
    architecture: Architecture
    order_tracking: OrderTracking
    training: TrainingParams
    augment: Augment | None
    threads: int
    deterministic: bool
    device: str  # auto | cpu | cuda (cnn_net.resolve_device)
    checkpoint_dir: Path
    run_dir: Path | None  # None: CHECKPOINT_DIR/NAME-<hash>
    resume: bool
    halt_after_epoch: int | None
    tracking_uri: str | None
    experiment: str
    run_name: str | None
    identity: dict
    params: dict
    # the run's baseline settings: the severity regressor beside the network is fitted on their
    # features (conf/features), noisy copies and the rub records' own (train.yaml's augment), as a baseline's
    baseline: TrainSettings
    # the record head (models.cnn_record_head): its C (several: chosen by grouped cross-validation),
    # fitted on the training records with the noisy copies above and the network's augmentation;
    # None: records pool their windows' log-probabilities
    record_head_cs: tuple[float, ...] | None = None
    record_head_speed_knots: int = 0  # the head's speed inputs (cnn_record_head; 0: none)
    # rubdx adapt: the new machine's healthy recordings (model-input frame) its batch norm is
    # anchored to (``models.adabn``), what its domain must cover, and what travels with the model
    healthy: pd.DataFrame | None = None
    level_log_rms: tuple[float, float] | None = None
    extra_metadata: dict = field(default_factory=dict)
    artifacts: dict = field(default_factory=dict)

    def model_spec(self, fs_hz: float, speed_search_hz: tuple[float, float] | None = None) -> dict:
        """The model spec of this run on data at ``fs_hz`` (``cnn_inference.model_spec``)."""
        return model_spec(self.window, self.training.eval_hop, fs_hz, self.scale, self.a0_m_s2, self.architecture,
                          self.order_tracking, speed_search_hz)


def run_hash(s: CNNTrainSettings, data: Dataset) -> str:
    return config_hash({"data": data.identity()["manifest_sha256"], **s.identity})[:12]


def run_folder(s: CNNTrainSettings, h: str) -> Path:
    return s.run_dir if s.run_dir else s.checkpoint_dir / f"{s.name}-{h}"


def _scheduler(opt, t: TrainingParams, total_steps: int):
    if t.schedule == "onecycle":
        return torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=t.lr, total_steps=max(total_steps, 1),
                                                   pct_start=t.pct_start)
    return torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(total_steps, 1))


def record_log_rms(data: Dataset, rows, chunk: int = 256) -> np.ndarray:
    """log10 rms (mean removed) of each record, as the ``log_rms`` feature of the baselines."""
    out = []
    for a in range(0, len(rows), chunk):
        out.append(log_rms(data.signals(rows.iloc[a:a + chunk]), axis=1))
    return np.concatenate(out) if out else np.zeros(0)


def _window_metrics(y: np.ndarray, pred: np.ndarray) -> tuple[float, float]:
    from sklearn.metrics import f1_score

    labels = np.arange(len(CLASSES))
    return float(np.mean(y == pred)), float(f1_score(y, pred, labels=labels, average="macro", zero_division=0))


def training_domain(data: Dataset, train_rows, window: int) -> TrainingDomain:
    """The domain of the training records (speeds, blade counts, ``log_rms`` levels, rate, length);
    the shortest input is one ``window``."""
    return TrainingDomain.of_records(train_rows["speed_hz"].to_numpy(), train_rows["n_blades"].to_numpy(),
                                     record_log_rms(data, train_rows), data.fs_hz, data.n_samples,
                                     min_samples=window)


def train_cnn(s: CNNTrainSettings) -> str:
    """Train the CNN of ``s`` on ``s.data``; return the model URI (the command prints it)."""
    t = s.training
    seed = s.seed
    torch.set_num_threads(s.threads)
    device = resolve_device(s.device)
    if s.deterministic:
        make_deterministic(device)
    data = Dataset(s.data)
    require_severity_columns(data)
    splits = split_records(data.records, s.val_fraction, s.test_fraction, seed)
    h = run_hash(s, data)
    run_dir = run_folder(s, h)
    ckpt_path = run_dir / CHECKPOINT
    run_file = run_dir / RUN_FILE
    state = None
    if s.resume and ckpt_path.is_file():
        state = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        if state.get("config_hash") != h:
            raise ConfigError(f"model.resume: {run_dir} holds a run of another config or dataset "
                              f"({state.get('config_hash')} != {h}); drop resume=true or pick another run_dir")
        info = json.loads(run_file.read_text()) if run_file.is_file() else {}
        if info.get("model_uri"):
            print(f"{run_dir}: run already finished")
            return info["model_uri"]
        print(f"{run_dir}: resuming after epoch {state['epoch']}")
    else:
        note = fresh_start_note(s.resume, ckpt_path, run_file, run_dir)
        if note:
            print(note)
        for f in (ckpt_path, run_file):
            f.unlink(missing_ok=True)
    run_dir.mkdir(parents=True, exist_ok=True)

    # data: training windows from the memory maps (or the order-tracked memmap), labels by record;
    # a missing (or, with speed: estimated, every) speed is searched in the training domain's range
    train_rows = splits["train"]
    domain = training_domain(data, train_rows, s.window)
    spec = s.model_spec(data.fs_hz, domain.speed_search_hz())
    prep = Preprocessing.from_spec(spec)
    if prep.order_tracking:
        store = build_flat_store(run_dir / "order_tracked_train.npy", data, train_rows, prep)
    else:
        store = DatasetStore(data, train_rows)
    g = torch.Generator().manual_seed(seed)
    # eq_* bands in Hz at the dataset's rate (order-tracked windows: their rate is samples_per_rev x
    # speed, within x0.5-1.25 of it, and the bumps' centres are drawn over a wide band anyway)
    train_ds = WindowDataset(store, train_rows["label_id"].to_numpy(), spec["window"], t.train_hop, s.augment,
                             generator=g, fs_hz=data.fs_hz)
    sampler = BatchSampler(RandomSampler(train_ds, generator=g), t.batch_size, drop_last=False)
    loader = DataLoader(train_ds, sampler=sampler, batch_size=None, num_workers=0, generator=g)
    steps_per_epoch = len(sampler)

    torch.manual_seed(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)
    net = build_network(spec).to(device)
    opt = torch.optim.AdamW(net.parameters(), lr=t.lr, weight_decay=t.weight_decay)
    sched = _scheduler(opt, t, t.epochs * steps_per_epoch)
    loss_fn = torch.nn.CrossEntropyLoss(label_smoothing=t.label_smoothing)
    epochs, patience = t.epochs, t.patience
    val_sets = ValidationSets(data, splits["val"] if len(splits["val"]) else train_rows, t.val_noise_snr_db, seed)
    start_epoch, best, bad, history, stopped = 0, None, 0, [], False
    if state is not None:
        net.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        set_rng_state(state["rng"], g)
        start_epoch, best, bad, history, stopped = (state["epoch"], state["best"], state["bad_epochs"],
                                                    state["history"], state["stopped"])

    tracking.start(s.tracking_uri, s.experiment)
    run_name = s.run_name or f"{s.name} on {Path(s.data).name}"
    run_id = _existing_run(run_file) if state is not None else None
    with mlflow.start_run(run_id=run_id, run_name=None if run_id else run_name) as run:
        if run_id is None:
            save_json_atomic(run_file, {"mlflow_run_id": run.info.run_id, "config_hash": h})
            mlflow.log_params(s.params)
            mlflow.log_params({"data": str(s.data), **{f"n_{k}": len(v) for k, v in splits.items()},
                               "n_parameters": n_parameters(net), "n_train_windows": len(train_ds),
                               "run_dir": str(run_dir.resolve())})
            tracking.log_dataset(data, "training")
        _log_history(run.info.run_id, history)

        for epoch in range(start_epoch, epochs):
            if stopped:
                break
            net.train()
            t0 = time.perf_counter()
            tot, n, ys, ps = 0.0, 0, [], []
            for xb, yb in loader:
                xb, yb = xb.to(device, non_blocking=True), yb.to(device, non_blocking=True)
                logits = net(xb)
                loss = loss_fn(logits, yb)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                tot += loss.item() * len(yb)
                n += len(yb)
                ys.append(yb.cpu().numpy())
                ps.append(logits.argmax(1).cpu().numpy())
            t_train = time.perf_counter() - t0
            acc, f1 = _window_metrics(np.concatenate(ys), np.concatenate(ps))
            rec = {"epoch": epoch + 1, "train_loss": tot / max(n, 1), "train_accuracy": acc, "train_macro_f1": f1,
                   "lr": float(sched.get_last_lr()[0])}
            score, m = val_sets.score(CNNPredictor(net, spec))
            net.train()
            rec.update(m)
            if best is None or score > best["score"]:
                best = {"score": score, "epoch": epoch + 1,
                        "state": {k: v.detach().clone() for k, v in net.state_dict().items()}}
                bad = 0
            else:
                bad += 1
            stopped = bad >= patience
            history.append(rec)
            save_atomic({"epoch": epoch + 1, "model": net.state_dict(), "optimizer": opt.state_dict(),
                          "scheduler": sched.state_dict(), "rng": rng_state(g), "best": best, "bad_epochs": bad,
                          "history": history, "stopped": stopped, "config_hash": h}, ckpt_path)
            _log_history(run.info.run_id, history[-1:])
            print(f"epoch {epoch + 1:3d}  loss {rec['train_loss']:.4f}  train acc {acc:.3f}  "
                  f"val macro-F1 {m['val_macro_f1']:.4f}  val log-loss {m['val_loss']:.4f}"
                  + "".join(f"  {k[len('val_macro_f1_'):]} {v:.4f}" for k, v in m.items() if k.startswith("val_macro_f1_"))
                  + f"  ({n / t_train:.0f} windows/s)" + ("  *" if best["epoch"] == epoch + 1 else ""), flush=True)
            if s.halt_after_epoch is not None and epoch + 1 >= s.halt_after_epoch:
                raise TrainingHalted(f"halted after epoch {epoch + 1} (halt_after_epoch)")

        net.load_state_dict(best["state"])
        predictor = CNNPredictor(net.cpu(), spec)  # inference, AdaBN and the logged weights on the CPU
        if s.record_head_cs is not None:
            base = s.baseline
            predictor, head_c = fit_record_head(predictor, data, train_rows, s.augment, base.noise_copies,
                                                base.noise_snr_db, s.record_head_cs, seed, s.record_head_speed_knots)
            spec = predictor.spec
            mlflow.log_metric("record_head_C", head_c)
            print(f"record head: C = {head_c:g} (cross-validated)", flush=True)
        mlflow.log_metrics({"best_epoch": best["epoch"], "epochs_run": len(history)})
        if s.level_log_rms is not None:
            domain = domain.widened(s.level_log_rms)
        for name, text in s.artifacts.items():
            mlflow.log_text(text, name)
        # the splits' metrics describe the network on the simulated data it was trained on (before
        # adapt's AdaBN anchoring), read as predict reads it: light and severe parted by the
        # severity regressors' estimated fraction (models.rub_split)
        net_proba = {part: predict_rows(predictor, data, splits[part]) for part in ("val", "test") if len(splits[part])}
        mlflow.log_text("\n".join(splits["test"]["record_id"]), "test_record_ids.txt")
        if s.healthy is not None:  # rubdx adapt: AdaBN anchored on the healthy class
            moved = anchor_predictor(predictor, data.frame(train_rows[train_rows["label"] == "normal"]), s.healthy)
            mlflow.log_metrics({f"adabn_{k}_{i}": v for i, layer in enumerate(moved) for k, v in layer.items()})
        severity, fractions = severity_pipeline(data, splits, s.baseline, seed)
        for part, proba in net_proba.items():
            proba = severity.steps[-1][1].split_proba(proba, fractions[part])
            m = classification_metrics(splits[part]["label_id"].to_numpy(), proba)
            tracking.log_evaluation(m, f"{part}_", f"{s.name}: {part} split")
            print(f"{part}: macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  (n={m['n']})")
        uri = _log_model(predictor, severity, spec, data, splits["train"], domain, s.name, run.info.run_id,
                         s.extra_metadata)
        info = json.loads(run_file.read_text())
        save_json_atomic(run_file, {**info, "model_uri": uri})
    return uri


def _existing_run(run_file: Path) -> str | None:
    """The MLflow run a resumed run continues, if it is in the current tracking store."""
    if not run_file.is_file():
        return None
    run_id = json.loads(run_file.read_text()).get("mlflow_run_id")
    try:
        mlflow.get_run(run_id)
    except Exception:  # not in this store: log into a new run
        return None
    return run_id


def _log_history(run_id: str, history: list[dict]) -> None:
    """Per-epoch metrics (``epoch_*``, step = epoch) not yet in the run (a resumed run re-logs
    those its killed predecessor checkpointed but did not log)."""
    if not history:
        return
    done = {m.step for m in mlflow.MlflowClient().get_metric_history(run_id, "epoch_train_loss")}
    for rec in history:
        if rec["epoch"] not in done:
            mlflow.log_metrics({f"epoch_{k}": float(v) for k, v in rec.items() if k != "epoch"}, step=int(rec["epoch"]))


def _log_model(predictor: CNNPredictor, severity, spec: dict, data: Dataset, train_rows, domain: TrainingDomain,
               name: str, run_id: str, extra_metadata: dict | None = None) -> str:
    import skops.io as sio

    from rubdx.models import cnn_pyfunc

    metadata = {"rubdx_model_format": MODEL_FORMAT, "kind": "torch", "classes": list(CLASSES),
                "model": name, "domain": domain.to_dict(),
                "order_tracking": bool(spec["order_tracking"]["enabled"]), "window": spec["window"],
                **(extra_metadata or {})}
    example = data.frame(train_rows.iloc[:1])
    tmp = Path(tempfile.mkdtemp(prefix="rubdx-cnn-"))
    try:
        weights, spec_path, severity_path = tmp / "weights.pt", tmp / "spec.json", tmp / "severity.skops"
        torch.save(predictor.net.state_dict(), weights)
        spec_path.write_text(json.dumps(spec, indent=2) + "\n")
        sio.dump(severity, severity_path)  # read back by loading.load_pipeline (its trusted types only)
        # rubdx's one pyfunc (models/pyfunc.py) with the rubdx code, in the run's artifacts (issue 16)
        tracking.log_model({cnn_pyfunc.WEIGHTS: str(weights), cnn_pyfunc.SPEC: str(spec_path),
                            SEVERITY: str(severity_path)}, example, metadata, tracking.requirements(torch=True))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return f"runs:/{run_id}/model"

