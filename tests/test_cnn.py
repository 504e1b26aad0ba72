"""The 1D CNN (models/cnn_*.py): shapes, preprocessing, the settings parser, overfitting a tiny
batch, resume == unbroken, MLflow model round trip, a smoke-level macro-F1."""
from __future__ import annotations

import json
from pathlib import Path

import mlflow
import numpy as np
import pytest
import torch

from rubdx.classes import CLASSES
from rubdx.commands.cli import compose
from rubdx.commands.train import cnn_settings
from rubdx.dataset import Dataset
from rubdx.errors import ConfigError
from rubdx.models.cnn_data import Augment, DatasetStore, WindowDataset
from rubdx.models.cnn_inference import CNNPredictor
from rubdx.models.cnn_input import Preprocessing, fft_resample, order_track, window_offsets
from rubdx.models.cnn_net import WDCNN, build_network, n_parameters, speed_basis
from rubdx.models.cnn_train import TrainingHalted, train_cnn
from rubdx.models.domain import TrainingDomain
from rubdx.models.metrics import classification_metrics

# Smoke bar: trained on 160 records of 0.5 s (40 per class, seed 0; 20 epochs) and tested on 32
# fresh records (8 per class, seed 1), the CNN measured macro-F1 0.71-0.75 (training seeds 0-4
# with 1 thread, 0-2 with 2 threads). On the same records the level alone (log10 rms, fit on the
# same training split) reaches 0.48 (logistic regression) and 0.52 (depth-3 tree); chance is
# 0.25, one class for everything 0.10. The bar sits midway between the level and the CNN.
SMOKE_BAR = 0.62


def _generate(path: Path, n_per_class: int, seed: int) -> Path:
    from rubdx.commands.generate import generate

    generate(compose("generate", [f"out={path}", f"n_per_class={n_per_class}", "duration_s=0.5",
                                  "records_per_part=8", f"seed={seed}"]), log=lambda _: None)
    return path


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cnn")


@pytest.fixture(scope="module")
def tiny(work) -> Path:
    return _generate(work / "tiny", 8, 0)


def _cfg(data: Path, work: Path, run: str, *extra: str) -> dict:
    return compose("train", [f"data={data}", "model=cnn1d", f"tracking_uri=sqlite:///{work}/mlflow.db",
                             "split.val_fraction=0.25", "split.test_fraction=0.25", f"model.run_dir={work}/{run}",
                             *extra])


def _train(cfg: dict) -> str:
    return train_cnn(cnn_settings(cfg))


@pytest.fixture(scope="module")
def unbroken(tiny, work):
    """A 3-epoch run on the tiny dataset, never interrupted."""
    cfg = _cfg(tiny, work, "unbroken", "model.training.epochs=3")
    return cfg, _train(cfg)


@pytest.mark.parametrize("override, key", [
    ("model.training.epochs=0", "model.training.epochs"), ("model.window=-2", "model.window"),
    ("model.training.schedule=step", "model.training.schedule"), ("model.input.scale=log", "model.input.scale"),
    ("model.input.a0_m_s2=0", "model.input.a0_m_s2"), ("model.order_tracking.speed=guess", "model.order_tracking.speed"),
    ("model.order_tracking.samples_per_rev=0", "model.order_tracking.samples_per_rev"),
    ("model.training.lr=fast", "model.training.lr"), ("model.architecture.channels=[16]", "model.architecture.channels"),
    ("model.training.augment.stretch=[1.5,1.0]", "model.training.augment"), ("model.device=tpu", "model.device"),
    ("model.training.augment.eq_prob=2", "model.training.augment"),
    ("model.training.augment.eq_band_hz=[9000.0,500.0]", "model.training.augment"),
    ("model.training.augment.eq_bumps=2.5", "model.training.augment.eq_bumps"),
    ("model.training.val_noise_snr_db=loud", "model.training.val_noise_snr_db"),
    ("augment.severity_copies=-1", "augment.severity_copies"), ("augment.severity_snr_db=[0.0,-10.0]",
                                                                "augment.severity_snr_db"),
    ("augment.noise_snr_db=[5.0]", "augment.noise_snr_db"), ("augment.severity_snr_db=loud", "augment.severity_snr_db"),
    ("model.record_head.C=0", "model.record_head.C"), ("model.record_head.enabled=maybe", "model.record_head.enabled"),
    ("model.record_head.C=inf", "model.record_head.C"), ("model.record_head=null", "model.record_head"),
    ("~model.record_head.enabled", "model.record_head"), ("model.record_head.speed_knots=1", "model.record_head.speed_knots"),
    ("model.record_head.speed_knots=2.5", "model.record_head.speed_knots")])
def test_settings_refuse_a_bad_key_before_any_work(override, key, tmp_path):
    """The parser names the key; no dataset is opened (``data`` does not exist), no run folder made."""
    cfg = _cfg(tmp_path / "no-such-data", tmp_path, "run", override)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        cnn_settings(cfg)
    assert not (tmp_path / "run").exists()


def test_the_epochs_are_scored_on_the_validation_records_clean_and_noisy(tiny) -> None:
    """Each noisy copy is at its SNR re. the record's RMS and the same for every epoch (seeded);
    the score is the mean macro-F1 over the clean and noisy sets: a model right on clean records
    and wrong on noisy ones scores 1/3 with two SNRs."""
    from rubdx.dataset import Dataset
    from rubdx.models.cnn_validation import ValidationSets

    data = Dataset(tiny)
    rows = data.records
    sets = ValidationSets(data, rows, (-5.0, 10.0), seed=3)
    clean = data.signals(rows).astype(float)
    for snr, frame in zip((-5.0, 10.0), sets.noisy):
        noise = np.stack(frame["signal"].to_numpy()) - clean
        ratio = np.mean(noise**2, axis=1) / np.mean((clean - clean.mean(axis=1, keepdims=True))**2, axis=1)
        assert np.median(ratio) == pytest.approx(10 ** (-snr / 10), rel=0.05)
    again = ValidationSets(data, rows, (-5.0, 10.0), seed=3)
    assert np.array_equal(np.stack(again.noisy[0]["signal"]), np.stack(sets.noisy[0]["signal"]))
    assert not np.array_equal(np.stack(ValidationSets(data, rows, (-5.0,), seed=4).noisy[0]["signal"]),
                              np.stack(sets.noisy[0]["signal"]))

    labels = rows["label_id"]

    class RightWhenClean:
        def predict_proba(self, frame):
            sig = np.stack(frame["signal"].to_numpy()).astype(float)
            is_clean = np.all(np.isclose(sig, data.signals(rows.loc[frame.index]).astype(float)), axis=1)
            y = np.where(is_clean, labels.loc[frame.index], (labels.loc[frame.index] + 1) % 4)
            return np.eye(4)[y] * 0.97 + 0.0075

    score, metrics = sets.score(RightWhenClean())
    assert metrics["val_macro_f1"] == 1.0 and metrics["val_macro_f1_snr-5"] == 0.0
    assert metrics["val_macro_f1_snr10"] == 0.0 and score[0] == pytest.approx(1 / 3)


def test_device_auto_is_the_gpu_when_there_is_one_else_the_cpu(tmp_path):
    import torch

    from rubdx.models.cnn_net import resolve_device

    s = cnn_settings(compose("train", ["data=x", "model=cnn1d"]))
    assert s.device == "auto" and resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():  # asking for a GPU that is not there: refused before any work
        with pytest.raises(ConfigError, match="model.device: cuda asked for"):
            cnn_settings(_cfg(tmp_path / "no-such-data", tmp_path, "run", "model.device=cuda"))
        assert not (tmp_path / "run").exists()


def test_settings_carry_the_config():
    s = cnn_settings(compose("train", ["data=x", "model=cnn1d", "model.training.epochs=3", "model.resume=true"]))
    assert (s.training.epochs, s.window, s.resume, s.run_dir, s.augment.stretch) == (3, 2048, True, None, (0.7, 1.6))
    assert s.identity["model"]["training"]["epochs"] == 3 and "resume" not in s.identity["model"]
    assert s.params["model.training.epochs"] == "3" and "model.resume" not in s.params and "data" not in s.params
    off = cnn_settings(compose("train", ["data=x", "model=cnn1d", "model.training.augment.enabled=false"]))
    assert off.augment is None


def test_network_shapes_and_size():
    net = WDCNN()
    first = net.features[0]
    assert (first.kernel_size, first.stride) == ((64,), (16,))
    assert 40_000 < n_parameters(net) < 80_000
    assert net(torch.randn(5, 2048)).shape == (5, len(CLASSES))
    assert net(torch.randn(3, 1, 2048)).shape == (3, len(CLASSES))
    assert WDCNN(window=1024)(torch.randn(2, 1024)).shape == (2, len(CLASSES))
    with pytest.raises(ValueError):
        WDCNN(window=64)
    # signed log keeps the level: monotonic, odd, linear below a0
    x = torch.tensor([-100.0, -0.001, 0.0, 0.001, 1.0, 100.0])
    y = net.input(x)
    assert torch.all(y[1:] > y[:-1]) and torch.allclose(y, -net.input(-x))
    assert abs(float(net.input(torch.tensor(1e-4))) - 1e-4 / 0.01) < 1e-4


def test_fft_resample_and_order_tracking():
    fs, f = 20480.0, 733.0
    t = np.arange(10240) / fs
    x = np.sin(2 * np.pi * f * t) + 0.3
    for ratio in (0.6, 1.0, 1.7):
        y = fft_resample(x, ratio)
        assert len(y) == round(len(x) * ratio)
        ty = np.arange(len(y)) / (fs * ratio)
        assert np.max(np.abs(y - (np.sin(2 * np.pi * f * ty) + 0.3))) < 5e-3
    # a shaft-synchronous signal becomes periodic in samples_per_rev samples at any speed
    for speed in (21.3, 47.9):
        sig = np.sin(2 * np.pi * 3 * speed * t) + 0.5 * np.cos(2 * np.pi * 12 * speed * t)
        y = order_track(sig, fs, speed, 512)
        assert len(y) == round(len(sig) * 512 * speed / fs)
        k = np.arange(len(y))
        ref = np.sin(2 * np.pi * 3 * k / 512) + 0.5 * np.cos(2 * np.pi * 12 * k / 512)
        assert np.max(np.abs(y - ref)) < 5e-3
    assert list(window_offsets(5000, 2048, 2048)) == [0, 2048, 5000 - 2048]
    assert list(window_offsets(1000, 2048, 2048)) == [0]


def test_add_noise_at_snr():
    from rubdx.datagen.sensor import add_noise_at_snr

    rng = np.random.default_rng(0)
    x = np.sin(np.linspace(0, 400, 50000)).astype(np.float32)[None].repeat(3, 0) * np.array([[0.1], [1.0], [10.0]])
    for snr in (10.0, 0.0, -5.0):
        y = add_noise_at_snr(x, snr, rng)
        noise = y - x
        got = 10 * np.log10(np.mean(x**2, axis=1) / np.mean(noise**2, axis=1))
        assert np.allclose(got, snr, atol=0.1)
    per_record = add_noise_at_snr(x, np.array([0.0, 10.0, 20.0]), rng) - x  # one SNR per record
    got = 10 * np.log10(np.mean(x**2, axis=1) / np.mean(per_record**2, axis=1))
    assert np.allclose(got, [0.0, 10.0, 20.0], atol=0.1)


def test_window_dataset_reads_memmap_and_augments_train_only(tiny):
    data = Dataset(tiny)
    rows = data.records.iloc[:6]
    store = DatasetStore(data, rows)
    labels = rows["label_id"].to_numpy()
    ds = WindowDataset(store, labels, 2048, 1024)
    per_record = len(window_offsets(data.n_samples, 2048, 1024))
    assert len(ds) == 6 * per_record
    x, y = ds[[0, 1, per_record]]
    assert x.shape == (3, 2048) and x.dtype == torch.float32 and list(y) == [labels[0], labels[0], labels[1]]
    sig = data.signals(rows)
    assert np.array_equal(x[1].numpy(), sig[0, 1024:3072])  # evaluation windows: exact, clean
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    a = WindowDataset(store, labels, 2048, 1024, Augment(), g1)[list(range(10))][0]
    b = WindowDataset(store, labels, 2048, 1024, Augment(), g2)[list(range(10))][0]
    assert torch.equal(a, b) and not torch.equal(a, ds[list(range(10))][0])


class _ToneStore:
    """Records that are pure tones of known frequency (cycles per sample)."""

    def __init__(self, freqs: list[float], n: int):
        self.lengths = np.full(len(freqs), n, dtype=np.int64)
        self.x = np.sin(2 * np.pi * np.asarray(freqs)[:, None] * np.arange(n)[None, :]).astype(np.float32)

    def read(self, i: int, start: int, n: int, out: np.ndarray) -> None:
        seg = self.x[i, start:start + n]
        out[:len(seg)] = seg
        out[len(seg):] = 0.0


def test_stretch_augmentation_scales_every_frequency():
    """x(a t): a tone at f reads at a f, with a log-uniform in the range, on stretch_prob of the
    windows; the window stays inside the record (no zero padding at the end)."""
    f0, n, w = 0.05, 20480, 2048
    store = _ToneStore([f0] * 4, n)
    aug = Augment(gain=0.0, noise_prob=0.0, jitter=True, stretch_prob=1.0, stretch=(0.7, 1.6))
    ds = WindowDataset(store, np.zeros(4, dtype=int), w, 1024, aug, torch.Generator().manual_seed(0))
    x = ds[list(range(len(ds)))][0].numpy()
    spec = np.abs(np.fft.rfft(x * np.hanning(w), axis=1))
    f = np.argmax(spec, axis=1) / w
    a = f / f0
    assert a.min() >= 0.7 - 0.02 and a.max() <= 1.6 + 0.02 and a.max() / a.min() > 1.8
    assert np.all(np.abs(x[:, -64:]).max(axis=1) > 0.9)  # the tone runs to the window's end
    never = Augment(gain=0.0, noise_prob=0.0, jitter=False, stretch_prob=0.0, stretch=(0.7, 1.6))
    plain = WindowDataset(store, np.zeros(4, dtype=int), w, 1024, never, torch.Generator().manual_seed(0))
    assert np.array_equal(plain[[0]][0].numpy()[0], store.x[0, :w])
    with pytest.raises(ValueError, match="stretch"):
        Augment(stretch=(1.5, 1.0))


def test_stretched_windows_are_linear_interpolation_of_the_record():
    """Each stretched window is numpy.interp of its record at start + a t (to float32 rounding),
    windows with a = 1 are the plain window from their offset, and a window whose segment would
    run past the record's end is moved back inside it."""
    rng = np.random.default_rng(3)
    n, w = 6000, 512
    store = _ToneStore([0.01, 0.02, 0.03], n)
    store.x = rng.standard_normal(store.x.shape).astype(np.float32)
    ds = WindowDataset(store, np.zeros(3, dtype=int), w, 256)
    rec = np.array([0, 1, 2, 0, 1])
    off = np.array([100, 0, 5000, 5488, 2000])
    a = np.array([1.3, 1.0, 0.8, 1.6, 1.0])
    out = np.empty((5, w), dtype=np.float32)
    ds._read_stretched(rec, off, out, a)
    t = np.arange(n)
    for k in range(5):
        if a[k] == 1.0:
            assert np.array_equal(out[k], store.x[rec[k], off[k]:off[k] + w])
            continue
        need = int(np.ceil(a[k] * (w - 1))) + 2
        start = min(off[k], n - need)
        ref = np.interp(start + a[k] * np.arange(w), t, store.x[rec[k]])
        np.testing.assert_allclose(out[k], ref, rtol=0, atol=1e-6)
    assert not np.array_equal(out[0], store.x[0, 100:100 + w])


def test_transfer_path_augmentation_reshapes_the_spectrum_where_asked():
    """eq_*: one bump of fixed centre (4 kHz) and gain +-12 dB multiplies the power spectrum by
    10^(A/10) at the centre, by 10^(A e^(-(d/w)^2)/10) d octaves away, and leaves 1 kHz alone;
    the mean over windows of 10^(A/10), A ~ U(-12, 12), is 4.56 dB."""
    aug = Augment(gain=0.0, noise_prob=0.0, jitter=False, eq_prob=1.0, eq_db=12.0, eq_band_hz=(4000.0, 4000.0),
                  eq_bumps=1, eq_width_oct=0.3)
    x = torch.randn(512, 2048, generator=torch.Generator().manual_seed(1))
    y = aug(x, torch.Generator().manual_seed(2), 20480.0)
    f = np.fft.rfftfreq(2048, 1 / 20480)
    ratio = np.abs(np.fft.rfft(y.numpy(), axis=1)) ** 2 / np.abs(np.fft.rfft(x.numpy(), axis=1)) ** 2
    a = np.linspace(-12, 12, 10001)

    def expect_db(d_oct: float) -> float:
        return 10 * np.log10(np.mean(10 ** (a * np.exp(-0.5 * (d_oct / 0.3) ** 2) / 10)))

    for fc, d in ((4000.0, 0.0), (5000.0, np.log2(5000 / 4000)), (1000.0, 2.0)):
        i = int(np.argmin(np.abs(f - fc)))
        assert 10 * np.log10(ratio[:, i].mean()) == pytest.approx(expect_db(d), abs=0.5)
    assert expect_db(0.0) == pytest.approx(10 * np.log10((10 ** 1.2 - 10 ** -1.2) / (2.4 * np.log(10))), abs=0.01)
    with pytest.raises(ValueError, match="sample rate"):
        aug(x, torch.Generator().manual_seed(2))
    off = Augment(gain=0.0, noise_prob=0.0, jitter=False, eq_prob=0.0, eq_db=12.0)
    assert torch.equal(off(x, torch.Generator().manual_seed(2), 20480.0), x)
    with pytest.raises(ValueError, match="eq_prob"):
        Augment(eq_prob=1.5)


def test_overfits_a_tiny_batch(tiny):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a tiny batch gains nothing from a second thread
    try:
        _overfit(tiny)
    finally:
        torch.set_num_threads(threads)


def _overfit(tiny) -> None:
    torch.manual_seed(0)
    data = Dataset(tiny)
    rows = data.records.groupby("label_id").head(2)
    ds = WindowDataset(DatasetStore(data, rows), rows["label_id"].to_numpy(), 2048, 2048)
    x, y = ds[list(range(0, len(ds), 2))]  # 16 windows, 4 classes
    spec = cnn_settings(compose("train", ["data=x", "model=cnn1d"])).model_spec(data.fs_hz)
    spec["architecture"]["dropout"] = 0.0
    net = build_network(spec)
    opt = torch.optim.AdamW(net.parameters(), lr=3e-3)
    for _ in range(150):
        opt.zero_grad()
        torch.nn.functional.cross_entropy(net(x), y).backward()
        opt.step()
    net.eval()
    with torch.no_grad():
        assert float((net(x).argmax(1) == y).float().mean()) == 1.0


def test_resume_equals_unbroken(tiny, work, unbroken):
    cfg_full, _ = unbroken
    cfg = _cfg(tiny, work, "killed", "model.training.epochs=3", "model.halt_after_epoch=1")
    with pytest.raises(TrainingHalted):
        _train(cfg)
    killed = torch.load(work / "killed" / "checkpoint.pt", weights_only=True)
    assert killed["epoch"] == 1
    cfg["model"]["halt_after_epoch"] = None
    cfg["model"]["resume"] = True
    uri = _train(cfg)
    a = torch.load(work / "unbroken" / "checkpoint.pt", weights_only=True)
    b = torch.load(work / "killed" / "checkpoint.pt", weights_only=True)
    assert a["epoch"] == b["epoch"] == 3
    for key in ("model", "optimizer"):
        sa, sb = a[key], b[key]
        if key == "optimizer":
            sa, sb = sa["state"], sb["state"]
            sa = {(i, k): v for i, d in sa.items() for k, v in d.items()}
            sb = {(i, k): v for i, d in sb.items() for k, v in d.items()}
        assert sa.keys() == sb.keys()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), key
    assert a["history"] == b["history"] and a["best"]["score"] == b["best"]["score"]
    # the resumed run continued the same MLflow run, with every epoch logged once
    run_id = uri.split("/")[1]
    assert json.loads((work / "killed" / "run.json").read_text())["mlflow_run_id"] == run_id
    hist = mlflow.MlflowClient().get_metric_history(run_id, "epoch_val_macro_f1")
    assert sorted(m.step for m in hist) == [1, 2, 3]
    assert _train(cfg) == uri  # a finished run resumed again: nothing to do
    # the record head, fitted after the last epoch, is the unbroken run's too
    from rubdx.models.loading import load_model

    heads = [load_model(u, cfg["tracking_uri"]).estimator.predictor.net.record_head for u in (unbroken[1], uri)]
    assert torch.equal(heads[0].weight, heads[1].weight) and torch.equal(heads[0].bias, heads[1].bias)


def test_a_halted_run_started_again_without_resume_says_what_it_discards(tiny, work, capsys):
    cfg = _cfg(tiny, work, "dropped", "model.training.epochs=2", "model.halt_after_epoch=1")
    with pytest.raises(TrainingHalted):
        _train(cfg)
    cfg["model"]["halt_after_epoch"] = None
    capsys.readouterr()
    _train(cfg)
    assert "discarding its unfinished run's checkpoint after epoch 1 (model.resume=true continues it)" in \
        capsys.readouterr().out


def test_mlflow_model_loads_and_evaluates(tiny, work, unbroken):
    from rubdx.models.loading import MODEL_FORMAT, load_model
    from rubdx.commands.evaluate import evaluate

    cfg, uri = unbroken
    assert uri.startswith("runs:/") and uri.endswith("/model")
    model = load_model(uri, cfg["tracking_uri"])
    meta = model.metadata
    assert meta["kind"] == "torch" and meta["model"] == "cnn1d" and meta["rubdx_model_format"] == MODEL_FORMAT
    assert meta["classes"] == list(CLASSES)
    data = Dataset(tiny)
    ref = TrainingDomain.of_records(data.records["speed_hz"], data.records["n_blades"], np.zeros(len(data.records)),
                                    data.fs_hz, data.n_samples)
    assert set(meta["domain"]) == set(ref.to_dict())
    frame = data.frame(data.records.iloc[:5])
    p = model.predict_proba(frame)
    assert p.shape == (5, 4) and np.allclose(p.sum(axis=1), 1.0) and np.all(p >= 0)
    # the same numbers through plain pyfunc (signature enforcement) and straight from the weights
    out = mlflow.pyfunc.load_model(uri).predict(frame)
    assert np.allclose(out[[f"p_{c}" for c in CLASSES]].to_numpy(), p, atol=1e-6)
    assert list(out["label"]) == [CLASSES[i] for i in p.argmax(axis=1)]
    run_dir = Path(cfg["model"]["run_dir"])
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    spec = model.estimator.predictor.spec  # the model's own spec.json: the training spec, read by the record head
    trained = cnn_settings(cfg).model_spec(data.fs_hz, TrainingDomain.from_dict(meta["domain"]).speed_search_hz())
    assert trained["aggregation"] == "mean_log_proba" and "speed_basis" not in trained
    assert spec == {**trained, "aggregation": "record_head", "speed_basis": spec["speed_basis"]}
    lo, hi = spec["speed_basis"]["speed_hz"]  # the training split's speeds
    assert data.records["speed_hz"].min() <= lo < hi <= data.records["speed_hz"].max()
    net = build_network(spec)
    logged = model.estimator.predictor.net.state_dict()
    assert all(torch.equal(logged[k], v) for k, v in ckpt["best"]["state"].items())  # the best epoch's network
    net.load_state_dict(logged)
    pred = CNNPredictor(net, spec)
    assert np.allclose(pred.predict_proba(frame), p)
    # the record head reads the mean of each record's window embeddings; a window alone is a record of one
    # and the hat functions of its shaft speed (cnn_net.speed_basis): one knot per config knot, a
    # partition of unity over the training speeds, held at the ends
    win, counts = pred.windows(frame)
    basis = spec["speed_basis"]
    assert basis["knots"] == 6 and basis["speed_hz"][0] < basis["speed_hz"][1]
    hats = speed_basis(frame["speed_hz"].to_numpy(float), basis)
    np.testing.assert_allclose(hats.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(speed_basis(np.array([1e-3, 1e3]), basis), np.eye(6)[[0, -1]])
    with torch.no_grad():
        emb = net.embed(torch.from_numpy(win)).double()
        mean = torch.stack([e.mean(0) for e in torch.split(emb, list(counts))])
        z = torch.cat([mean, torch.from_numpy(hats)], 1)
        by_hand = torch.softmax(z @ net.record_head.weight.double().T + net.record_head.bias.double(), 1).numpy()
    np.testing.assert_allclose(by_hand, p, atol=1e-5)
    one = frame.iloc[:1].copy()
    one["signal"] = [win[0]]
    at_speed = frame["speed_hz"].to_numpy(float)[:1]
    np.testing.assert_allclose(pred.predict_log_proba(one)[0], pred.window_log_proba(win[:1], at_speed)[0], atol=1e-6)
    with pytest.raises(ValueError, match="speed_hz"):  # a head that reads the speed is not read without it
        pred.window_log_proba(win[:1])
    with pytest.raises(ValueError, match="record head"):  # a spec that does not match its network
        CNNPredictor(build_network(trained), spec)
    # the same network under the older aggregation (a model from before the record head)
    old = build_network(trained)
    old.load_state_dict(ckpt["best"]["state"])
    lp = CNNPredictor(old, trained).window_log_proba(win)
    pooled = np.stack([w.mean(0) for w in np.split(lp, np.cumsum(counts)[:-1])])
    expect = np.exp(pooled - np.logaddexp.reduce(pooled, axis=1, keepdims=True))
    np.testing.assert_allclose(CNNPredictor(old, trained).predict_proba(frame), expect, atol=1e-9)
    # no pickle in the model: weights load with weights_only, the python model is code
    local = Path(mlflow.artifacts.download_artifacts(uri, tracking_uri=cfg["tracking_uri"]))
    assert not list(local.rglob("*.pkl"))
    weights = next(local.rglob("weights.pt"))
    assert set(torch.load(weights, weights_only=True)) == set(net.state_dict())
    # tracked: per-epoch metrics, final val/test metrics and confusion matrices
    run = mlflow.get_run(uri.split("/")[1])
    assert {"test_macro_f1", "val_macro_f1", "test_accuracy", "epoch_train_loss"} <= set(run.data.metrics)
    assert run.data.metrics["record_head_C"] in cfg["model"]["record_head"]["C"]  # the C cross-validation chose
    arts = {a.path for a in mlflow.MlflowClient().list_artifacts(run.info.run_id)}
    assert {"test_confusion_matrix.png", "val_confusion_matrix.png", "test_metrics.json"} <= arts
    m = evaluate(compose("evaluate", [f"model={uri}", f"data={tiny}", f"tracking_uri={cfg['tracking_uri']}"]))
    assert m["n"] == len(data.records)


def test_cnn_model_carries_the_baselines_severity_and_evidence(tiny, work, unbroken, tmp_path):
    """issue 15: the CNN's model holds severity regressors fitted beside its network exactly as a
    baseline's are (same features, noisy copies, seed and split: the same estimates as logreg's
    on the same data), scored in the run; predict's rows of the CNN carry severity bounded by the
    CNN's own label and the evidence text. A CNN logged before them still loads, without them."""
    import shutil

    import yaml

    from rubdx.commands.train import settings
    from rubdx.models.loading import SEVERITY, load_model
    from rubdx.models.predict import DomainMargins, classify
    from rubdx.models.prepared import Prepared
    from rubdx.models.train import train_baseline

    cfg, uri = unbroken
    cnn = load_model(uri, cfg["tracking_uri"])
    assert cnn.severity_steps() is not None
    run = mlflow.get_run(uri.split("/")[1])
    assert {"test_severity_fraction_mae", "test_severity_blades_within_one"} <= set(run.data.metrics)
    base = compose("train", [f"data={tiny}", "model=logreg", f"tracking_uri={cfg['tracking_uri']}",
                             "split.val_fraction=0.25", "split.test_fraction=0.25"])
    logreg = load_model(train_baseline(settings(base)), cfg["tracking_uri"])
    data = Dataset(tiny)
    frame = data.frame(data.records)
    p_cnn, f_cnn, s_cnn = cnn.predict_explained(frame)
    p_lr, f_lr, s_lr = logreg.predict_explained(frame)
    np.testing.assert_allclose(p_cnn, cnn.predict_proba(frame))  # the probabilities are the network's
    assert s_cnn.shape == (len(frame), 3) and np.all(np.isfinite(s_cnn))  # fraction, blades, rub work
    assert (s_cnn[:, 2] > 0).all()
    np.testing.assert_allclose(s_cnn, s_lr)
    np.testing.assert_allclose(f_cnn.to_numpy(), f_lr.to_numpy())
    # light and severe parted by the estimated fraction (models.rub_split): 4 training records per rub
    # class are too few for its 5 folds, so this model has no split; given one, the network's rub
    # probability is parted by the regressors' raw estimate
    from rubdx.models.rub_split import split_rubs

    regressors = cnn.severity_steps()[1]
    assert regressors.rub_split is None
    regressors.rub_split = (20.0, 0.0)
    np.testing.assert_allclose(cnn.predict_proba(frame), split_rubs(p_cnn, s_cnn[:, 0], (20.0, 0.0)))
    np.testing.assert_allclose(cnn.predict_explained(frame)[0], cnn.predict_proba(frame))
    regressors.rub_split = None

    preps = [Prepared(file=r, record_id=r, windows=np.asarray(x, np.float32)[None], fs_hz=data.fs_hz, speed_hz=v,
                      speed_source="given", n_blades=int(n))
             for r, x, v, n in zip(data.records["record_id"], frame["signal"], frame["speed_hz"], frame["n_blades"])]
    t = classify(cnn, preps, DomainMargins(0.1, 0.5))
    off = t["label"].isin(["normal", "unbalance"])
    assert (t.loc[off, ["est_contact_fraction", "est_blades_in_contact", "est_rub_work_j_per_rev"]] == 0).all().all()
    rub = ~off
    assert t.loc[rub, "est_blades_in_contact"].between(1, 12).all()
    assert (t.loc[t["label"] == "severe_rub", "est_contact_fraction"] > 0.5).all()
    assert t["evidence"].str.contains("BPF").all() and t["evidence"].str.contains("slots ring").all()

    # the same model without its severity artifact (as logged before issue 15): labels, no severity
    local = Path(mlflow.artifacts.download_artifacts(uri, tracking_uri=cfg["tracking_uri"]))
    old = tmp_path / "old_cnn"
    shutil.copytree(local, old)
    mlmodel = yaml.safe_load((old / "MLmodel").read_text())
    del mlmodel["flavors"]["python_function"]["artifacts"][SEVERITY]
    (old / "MLmodel").write_text(yaml.safe_dump(mlmodel))
    legacy = load_model(str(old))
    assert legacy.severity_steps() is None
    t_old = classify(legacy, preps, DomainMargins(0.1, 0.5))
    assert list(t_old["label"]) == list(t["label"])
    assert t_old["est_contact_fraction"].isna().all() and (t_old["evidence"] == "").all()
    assert t_old["est_rub_work_j_per_rev"].isna().all()


def test_cnn_attributions_place_its_windows_and_the_revolution(tiny, work, unbroken, tmp_path):
    """issue 15, the CNN's "What weighed most": its windows' log-probabilities against their mean
    at their start times, and the sectors of the revolution by occlusion: silencing a sector that
    is already silent changes nothing, so on a record zeroed over the second half of every
    revolution (from its first sample) the sectors 180-360 deg weigh 0. The report draws them."""
    from rubdx.commands.report import report
    from rubdx.models.explain import cnn_window_weights, feature_contributions, revolution_weights, window_frame
    from rubdx.models.loading import load_model

    cfg, uri = unbroken
    model = load_model(uri, cfg["tracking_uri"])
    data = Dataset(tiny)
    row = data.records.iloc[-1]  # a severe rub
    x = data.signals(data.records.iloc[-1:])[0].astype(np.float64)
    fs, speed = data.fs_hz, float(row["speed_hz"])
    frame = window_frame(x[None, :], fs, speed, int(row["n_blades"]))
    label = int(np.argmax(model.predict_proba(frame)[0]))
    t, w = cnn_window_weights(model, frame, label)
    W = model.estimator.predictor.spec["window"]
    np.testing.assert_allclose(t, np.arange(len(x) // W) * W / fs)
    windows = model.estimator.predictor.windows(frame)[0]
    lp = model.estimator.predictor.window_log_proba(windows, np.full(len(windows), speed))[:, label]
    np.testing.assert_allclose(w, lp - lp.mean(), atol=1e-9)
    assert feature_contributions(model, frame, label) is None  # the network reads no named features

    half = np.where((np.arange(x.size) / fs * speed) % 1.0 < 0.5, x, 0.0)
    sectors = revolution_weights(model, window_frame(half[None, :], fs, speed, int(row["n_blades"])), label, 36)
    assert sectors.shape == (36,)
    # (to float32 rounding of the network: batches of other sizes may sum in another order)
    assert np.abs(sectors[18:]).max() < 1e-6 and np.abs(sectors[:18]).max() > 1e-3, sectors

    rec = tmp_path / "rub.npy"
    np.save(rec, x.astype(np.float32))
    page = report(compose("report", [f"input={rec}", f"fs_hz={fs}", f"speed_hz={speed}", f"model={uri}",
                                     f"tracking_uri={cfg['tracking_uri']}", f"out={tmp_path / 'rep'}"])).read_text()
    assert "<h2>What weighed most</h2>" in page and 'alt="weights.png"' in page
    assert f"The network reads {len(w)} windows" in page


def test_order_tracking_trains_and_predicts(tiny, work):
    cfg = _cfg(tiny, work, "orders", "model.training.epochs=1", "model.order_tracking.enabled=true", "model.threads=1")
    uri = _train(cfg)
    from rubdx.features.speed import estimate_record_speed
    from rubdx.models.loading import load_model

    data = Dataset(tiny)
    frame = data.frame(data.records.iloc[:3])
    model = load_model(uri, cfg["tracking_uri"])
    p = model.predict_proba(frame)
    assert p.shape == (3, 4) and np.allclose(p.sum(1), 1)
    # a missing speed is estimated from the signal by the one rule, in the training domain's range
    frame.loc[frame.index[0], "speed_hz"] = np.nan
    assert np.all(np.isfinite(model.predict_proba(frame)))
    search = model.domain.speed_search_hz()
    prep = model.estimator.predictor.prep
    assert prep.speed_search_hz == search
    x = np.asarray(frame["signal"].iloc[0], np.float32)
    got = prep.speeds([x], frame["fs_hz"].to_numpy(float)[:1], np.array([np.nan]))[0]
    assert got == estimate_record_speed(x[None], float(frame["fs_hz"].iloc[0]), search)
    assert search[0] <= got <= search[1]
    old = Preprocessing(data.fs_hz, order_tracking=True)  # a spec without speed_search_hz: refused, clearly
    with pytest.raises(ValueError, match="speed_search_hz"):
        old.speeds([x], np.array([data.fs_hz]), np.array([np.nan]))
    assert (Path(cfg["model"]["run_dir"]) / "order_tracked_train.npy").is_file()


def test_smoke_macro_f1(work):
    train = _generate(work / "smoke_train", 40, 0)
    test = _generate(work / "smoke_test", 8, 1)
    # one thread: on a 2-core machine shared with other jobs, 2 OpenMP threads slow down ~10x
    cfg = _cfg(train, work, "smoke", "model.training.epochs=20", "split.val_fraction=0.2", "split.test_fraction=0.2",
               "model.threads=1")
    uri = _train(cfg)
    from rubdx.models.loading import load_model

    data = Dataset(test)
    m = classification_metrics(data.records["label_id"].to_numpy(),
                               load_model(uri, cfg["tracking_uri"]).predict_proba(data.frame()))
    print(f"smoke: macro-F1 {m['macro_f1']:.4f} on {m['n']} fresh records (bar {SMOKE_BAR})")
    assert m["macro_f1"] >= SMOKE_BAR, m
