"""Benchmarks and measurements of the 1D CNN (models/cnn_*.py). Prints results; asserts nothing.

    python benchmarks/bench_cnn.py speed [--data DIR] [--threads 2]
        training windows/s end to end (windows read from the dataset's memory maps, augmented as
        conf/model/cnn1d.yaml says (time stretch included),
        forward/backward/AdamW step) and inference windows/s end to end (records read, windowed,
        embedded and read by the record head: CNNPredictor.predict_proba), each against a bare forward(/backward)
        of the same network on in-memory tensors in the same process (ratios; wall clock varies
        with the machine's load). Targets: >= 5000 training and >= 25000 inference windows/s.
    python benchmarks/bench_cnn.py noise --model URI [URI ...] --data DIR [--snr 10 0 -5]
        macro-F1 of any rubdx model on DIR clean and with white noise at each SNR (dB, relative
        to each record's rms: datagen.sensor.add_noise_at_snr, ``add_noise_frame``).
    python benchmarks/bench_cnn.py compare --train DIR --test DIR [--seeds 0 1 2] [--set KEY=VALUE ...]
        the CNN trained with and without order tracking, macro-F1 on the test DATASET.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _dataset(path: str | None) -> Path:
    if path:
        return Path(path)
    from rubdx.commands.generate import generate
    from rubdx.commands.cli import compose

    out = Path(tempfile.gettempdir()) / "rubdx-bench-cnn"
    generate(compose("generate", [f"out={out}", "n_per_class=16", "seed=0", "workers=2"]), log=lambda _: None)
    return out


def add_noise_frame(frame, snr_db: float, seed: int):
    """A copy of a model-input frame (column ``signal``) with noise at ``snr_db`` on every record."""
    from rubdx.datagen.sensor import add_noise_at_snr

    rng = np.random.default_rng(seed)
    out = frame.copy()
    out["signal"] = [add_noise_at_snr(np.asarray(x)[None], snr_db, rng)[0] for x in frame["signal"]]
    return out


def _rate(fn, n_items: int, repeat: int, trials: int = 3) -> float:
    """Items per second of ``fn``: the best of ``trials`` timings of ``repeat`` calls (the best,
    since other load on the machine only ever slows a trial down)."""
    fn()  # warm up
    best = 0.0
    for _ in range(trials):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = max(best, repeat * n_items / (time.perf_counter() - t))
    return best


def speed(args) -> None:
    import torch
    from torch.utils.data import BatchSampler, DataLoader, RandomSampler

    from rubdx.commands.cli import compose
    from rubdx.commands.train import cnn_settings
    from rubdx.dataset import Dataset
    from rubdx.models.cnn_data import DatasetStore, WindowDataset
    from rubdx.models.cnn_inference import CNNPredictor
    from rubdx.models.cnn_net import RECORD_HEAD, build_network, make_deterministic, n_parameters

    torch.set_num_threads(args.threads)
    make_deterministic(torch.device("cpu"))
    data = Dataset(_dataset(args.data))
    settings = cnn_settings(compose("train", ["data=x", "model=cnn1d"]))
    spec = settings.model_spec(data.fs_hz)
    W, B = spec["window"], args.batch
    torch.manual_seed(0)
    net = build_network(spec)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    loss_fn = torch.nn.CrossEntropyLoss()
    print(f"threads {torch.get_num_threads()}, window {W}, batch {B}, {n_parameters(net)} parameters, "
          f"{len(data.records)} records of {data.n_samples} samples; load average {os.getloadavg()[0]:.2f}")

    def step(xb, yb):
        loss = loss_fn(net(xb), yb)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    x = torch.randn(B, W)
    y = torch.randint(0, 4, (B,))
    net.train()
    bare_train = _rate(lambda: step(x, y), B, args.repeat)

    g = torch.Generator().manual_seed(0)
    ds = WindowDataset(DatasetStore(data, data.records), data.records["label_id"].to_numpy(), W,
                       settings.training.train_hop, settings.augment, g, fs_hz=data.fs_hz)
    loader = DataLoader(ds, sampler=BatchSampler(RandomSampler(ds, generator=g), B, drop_last=False),
                        batch_size=None, num_workers=0, generator=g)

    def epoch_load():
        for _ in loader:
            pass

    def epoch_train():
        for xb, yb in loader:
            step(xb, yb)

    load_rate = _rate(epoch_load, len(ds), 1)
    train_rate = _rate(epoch_train, len(ds), 1)

    net.eval()
    xi = torch.randn(256, W)

    def fwd():
        with torch.inference_mode():
            net(xi)

    bare_infer = _rate(fwd, 256, args.repeat * 2)
    if settings.record_head_cs is not None:  # the default: records read by the record head (its weights' values
        spec = {**spec, "aggregation": RECORD_HEAD}  # do not change the time)
        with_head = build_network(spec)
        with_head.load_state_dict({**with_head.state_dict(), **net.state_dict()})
        net = with_head
    pred = CNNPredictor(net, spec)
    chunk = data.records.iloc[: min(len(data.records), 256)]
    frame = data.frame(chunk)
    n_win = int(pred.windows(frame)[1].sum())
    infer_frame = _rate(lambda: pred.predict_proba(frame), n_win, 3)
    infer_disk = _rate(lambda: pred.predict_proba(data.frame(chunk)), n_win, 3)

    print(f"(best of 3 trials each; load average now {os.getloadavg()[0]:.2f})")
    print(f"training   bare (in-memory tensors, fwd+bwd+step)  {bare_train:9.0f} windows/s")
    print(f"training   loading only (memmap + jitter + augment) {load_rate:9.0f} windows/s")
    print(f"training   end to end (loading + fwd+bwd+step)      {train_rate:9.0f} windows/s  "
          f"ratio {train_rate / bare_train:.2f}  target 5000: {'met' if train_rate >= 5000 else 'MISSED'}")
    print(f"inference  bare (in-memory tensors, forward)        {bare_infer:9.0f} windows/s")
    print(f"inference  end to end from a frame (predict_proba)  {infer_frame:9.0f} windows/s  "
          f"ratio {infer_frame / bare_infer:.2f}")
    print(f"inference  end to end from the dataset (+ reading)  {infer_disk:9.0f} windows/s  "
          f"ratio {infer_disk / bare_infer:.2f}  target 25000: {'met' if infer_disk >= 25000 else 'MISSED'}")


def noise(args) -> None:
    """Each model, and with two or more their ensemble (``rubdx.models.ensemble.combine``: the
    normalised mean of the models' log-probabilities), on the same noisy copies."""
    from rubdx.models.ensemble import combine
    from rubdx.models.loading import load_model
    from rubdx.models.metrics import classification_metrics
    from rubdx.dataset import Dataset

    models = {uri: load_model(uri, args.tracking_uri) for uri in args.model}
    names = [f"{m.metadata.get('model')} ({uri})" for uri, m in models.items()]
    data = Dataset(args.data)
    y = data.records["label_id"].to_numpy()
    print(f"models {', '.join(names)}; data {args.data} ({len(y)} records)")
    for snr in [None, *args.snr]:
        proba = {uri: [] for uri in models}
        for k, a in enumerate(range(0, len(data.records), 256)):
            frame = data.frame(data.records.iloc[a:a + 256])
            if snr is not None:
                frame = add_noise_frame(frame, snr, seed=args.seed * 1000 + k)
            for uri, model in models.items():
                proba[uri].append(model.predict_proba(frame))
        scored = {name: np.vstack(proba[uri]) for name, uri in zip(names, models)}
        if len(models) > 1:
            scored["ensemble"] = combine(list(scored.values()))
        label = "clean" if snr is None else f"SNR {snr:+.0f} dB"
        for name, p in scored.items():
            m = classification_metrics(y, p)
            print(f"{label:>12} {name}: macro-F1 {m['macro_f1']:.4f}  accuracy {m['accuracy']:.4f}  "
                  f"confusion {m['confusion_matrix']}", flush=True)


def compare(args) -> None:
    from rubdx.models.cnn_train import train_cnn
    from rubdx.models.loading import load_model
    from rubdx.models.metrics import classification_metrics
    from rubdx.commands.cli import compose
    from rubdx.commands.train import cnn_settings
    from rubdx.dataset import Dataset

    test = Dataset(args.test)
    y = test.records["label_id"].to_numpy()
    work = Path(tempfile.mkdtemp(prefix="rubdx-compare-"))
    uri_db = args.tracking_uri or f"sqlite:///{work}/mlflow.db"
    res: dict[str, list[float]] = {}
    for ot in ("false", "true"):
        for seed in args.seeds:
            cfg = compose("train", [f"data={args.train}", "model=cnn1d", f"tracking_uri={uri_db}", f"seed={seed}",
                                    f"model.order_tracking.enabled={ot}", f"model.run_dir={work}/ot{ot}-{seed}",
                                    *args.overrides])
            t = time.perf_counter()
            uri = train_cnn(cnn_settings(cfg))
            dt = time.perf_counter() - t
            model = load_model(uri, uri_db)
            proba = np.vstack([model.predict_proba(test.frame(test.records.iloc[a:a + 256]))
                               for a in range(0, len(y), 256)])
            m = classification_metrics(y, proba)
            res.setdefault(ot, []).append(m["macro_f1"])
            print(f"RESULT order_tracking={ot} seed={seed}: test macro-F1 {m['macro_f1']:.4f} "
                  f"log-loss {m['log_loss']:.4f} ({dt:.0f} s) {m['confusion_matrix']}", flush=True)
    for ot, v in res.items():
        print(f"order_tracking={ot}: macro-F1 mean {np.mean(v):.4f} (seeds {args.seeds}: "
              + ", ".join(f"{f:.4f}" for f in v) + ")")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("speed")
    s.add_argument("--data")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--batch", type=int, default=128)
    s.add_argument("--repeat", type=int, default=20)
    n = sub.add_parser("noise")
    n.add_argument("--model", required=True, nargs="+", help="one or more model URIs (two or more: also their ensemble)")
    n.add_argument("--data", required=True)
    n.add_argument("--snr", type=float, nargs="+", default=[10.0, 0.0, -5.0])
    n.add_argument("--seed", type=int, default=0)
    n.add_argument("--tracking-uri")
    c = sub.add_parser("compare")
    c.add_argument("--train", required=True)
    c.add_argument("--test", required=True)
    c.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    c.add_argument("--tracking-uri")
    c.add_argument("--set", nargs="*", default=[], dest="overrides", help="extra train overrides (key=value)")
    args = ap.parse_args()
    {"speed": speed, "noise": noise, "compare": compare}[args.cmd](args)


if __name__ == "__main__":
    main()
