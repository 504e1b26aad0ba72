"""Feature extraction throughput: batched ``casing_features`` against a plain per-record scipy loop.

Real signals: a small dataset (default 64 records, 1 s at 20480 Hz, the default generate config)
is generated into a temporary directory -- or ``--data DIR`` is read -- and its records are tiled,
in a shuffled order, to ``--records`` (default 1024) records. Measured in one process, on the wall
clock (the work uses 2 cores), ``--repeats`` rounds over all cases in turn, fastest and median:

1. ours: ``CasingFeatures(chunk_size=64, workers=2).transform`` on the records' DataFrame (what
   ``rubdx train`` / ``predict`` run; includes stacking each chunk from the frame), and
   ``casing_features`` called directly on chunks of 64 rows of a float32 array. Both use 2 cores by
   threads: numba's parallel time-domain loop and scipy.fft ``workers=2``. The same with 1 thread
   (numba 1 thread, fft workers 1) for a per-core figure;
2. the baseline: ``plain_features`` below, the same 39 features in the same order written the
   plain way, one record at a time: Hann-windowed spectrum (``scipy.signal.get_window``,
   ``scipy.fft.rfft``), real cepstrum (``scipy.fft.irfft`` of log|X|), band-passed envelope
   (``scipy.signal.hilbert``) and its windowed spectrum, ``scipy.stats`` kurtosis and skew, order /
   BPF / sideband / envelope lines read as the max in band, band energies, and the time-synchronous
   average by ``numpy.interp`` over a (revolutions, angle) grid. float32 signals, as
   ours. Run on 2 cores with a ``concurrent.futures.ProcessPoolExecutor`` of 2 spawned worker
   processes (THE BASELINE; the unique signals are sent once through the pool initializer and the
   tasks carry record indices, so the pool pays no per-task signal pickling, and its start-up is not
   timed), and, for reference, serially in this process (1 core) and on a 2-thread
   ``ThreadPoolExecutor``;
3. RATIOS of records per second against the baseline (the machine is noisy; only ratios compare
   between runs; nothing asserts on time);
4. checks: max abs difference between the batched features (shuffled tiling, so chunks mix the
   records differently) and one ``casing_features`` call per record on the same records: batching
   must not change a result (~0); and how close the plain loop's features are to ours (they differ
   by design where ours corrects the Hann window's scalloping and the plain loop takes the raw
   max-in-band bin, or in the last digits elsewhere).

Issue targets: plain loop ~800 records/s on 2 cores, ours >= 1500 records/s.

Run from the repository root:
    .venv/bin/python benchmarks/bench_features.py [--records 1024] [--unique 64] [--repeats 5]
        [--other-chunks 16 32 128 256] [--data DIR]
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import multiprocessing
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.fft as sfft
import scipy.signal as ssig
import scipy.stats as sstats

# Run as a script, sys.path[0] is benchmarks/; put the repository root first so that ``features``
# and ``datagen`` are imported from this checkout.
REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rubdx.features.extract import FeatureSettings  # noqa: E402
from rubdx.features.spectral import LOG_FLOOR_M_S2  # noqa: E402

CHUNK = 64  # CasingFeatures' default chunk_size (conf/features/default.yaml)
POOL_WORKERS = 2
TASK_RECORDS = 32  # records per task of the plain loop's pools
SETTINGS = FeatureSettings()  # the defaults, as conf/features/default.yaml


# --- the plain per-record baseline ---------------------------------------------------------------

def _max_in_band(spec: np.ndarray, df: float, f: float, tol_hz: float) -> float:
    """Largest bin of ``spec`` within f +- tol_hz (0 where the band leaves the spectrum)."""
    lo, hi = max(int(np.floor((f - tol_hz) / df)), 1), int(np.ceil((f + tol_hz) / df))
    if f <= 0 or hi >= len(spec) or lo > hi:
        return 0.0
    return float(spec[lo: hi + 1].max())


def _ceps_peak(ceps: np.ndarray, fs: float, quefrency_s: float, c_mean: float, c_std: float,
               tol: float = 0.02) -> float:
    q = quefrency_s * fs
    half = max(int(np.ceil(q * tol)), 2)
    lo, hi = max(int(round(q)) - half, 1), min(int(round(q)) + half, len(ceps) // 2 - 1)
    return (float(ceps[lo: hi + 1].max()) - c_mean) / c_std


def plain_features(x: np.ndarray, fs: float, speed: float, blades: float,
                   s: FeatureSettings = SETTINGS) -> np.ndarray:
    """The features of ``casing_features`` for one record, the textbook scipy way."""
    n = len(x)
    df = fs / n
    log = lambda a: np.log10(max(a, LOG_FLOOR_M_S2))  # noqa: E731
    v = x - x.mean()
    # time domain
    a = np.abs(v)
    rms = float(np.sqrt(np.mean(v * v, dtype=np.float64)))
    peak = float(a.max())
    mean_abs = float(a.mean(dtype=np.float64))
    feats = [log(rms), log(peak), peak / rms, float(sstats.kurtosis(v, fisher=False)), float(sstats.skew(v)),
             peak / mean_abs, rms / mean_abs, peak / float(np.mean(np.sqrt(a), dtype=np.float64)) ** 2]
    # Hann-windowed amplitude spectrum
    w = ssig.get_window("hann", n).astype(np.float32)
    spec = np.abs(sfft.rfft(v * w)) * (2.0 / w.sum())

    def line(f: float) -> float:
        return _max_in_band(spec, df, f, max(f * s.order_tolerance, 1.5 * df))

    one_x = line(speed)
    feats += [log(line(o * speed)) for o in s.orders]
    bpf = blades * speed
    bpf_amps = [line(h * bpf) for h in range(1, s.bpf_harmonics + 1)]
    feats += [log(b) for b in bpf_amps]
    feats += [log(b) - log(one_x) for b in bpf_amps]
    lower = np.array([line(bpf - k * speed) for k in range(1, s.n_sidebands + 1)])
    upper = np.array([line(bpf + k * speed) for k in range(1, s.n_sidebands + 1)])
    band = slice(int(np.floor((bpf - (s.n_sidebands + 1) * speed) / df)),
                 int(np.ceil((bpf + (s.n_sidebands + 1) * speed) / df)))
    floor = float(np.median(spec[band]))
    b1 = max(bpf_amps[0], 1e-300)
    feats += [(lower.sum() + upper.sum()) / b1,
              float((lower > s.floor_snr * floor).sum() + (upper > s.floor_snr * floor).sum()),
              (upper.sum() - lower.sum()) / max(upper.sum() + lower.sum(), 1e-300),
              np.log10(b1 / max(floor, 1e-300))]
    # real cepstrum of the unwindowed signal
    X = sfft.rfft(v)
    mag = np.abs(X)
    ceps = sfft.irfft(np.log(mag + (1e-6 * mag.max() + 1e-30)), n)
    region = ceps[int(0.002 * fs): n // 2]
    c_mean, c_std = float(region.mean()), max(float(region.std()), 1e-300)
    feats += [_ceps_peak(ceps, fs, k / speed, c_mean, c_std) for k in range(1, s.rahmonics + 1)]
    feats += [_ceps_peak(ceps, fs, 1 / bpf, c_mean, c_std)]
    # envelope of the casing-mode band: band-pass by FFT, analytic signal by scipy.signal.hilbert
    lo, hi = s.envelope_band_hz
    Xb = X.copy()
    Xb[: int(np.ceil(lo / df))] = 0
    Xb[int(np.floor(hi / df)):] = 0
    env = np.abs(ssig.hilbert(sfft.irfft(Xb, n)))
    env_spec = np.abs(sfft.rfft((env - env.mean()) * w)) * (2.0 / w.sum())
    mean_env = max(float(env.mean()), 1e-300)
    for f in (speed, bpf, 2 * speed):
        feats.append(_max_in_band(env_spec, df, f, max(f * s.order_tolerance, 1.5 * df)) / mean_env)
    # time-synchronous average of the same band: resampled to shaft angle by np.interp at 2 fs
    Xb = X.copy()
    Xb[: int(np.ceil(lo / df))] = 0
    Xb[int(np.floor(hi / df)) + 1:] = 0
    fs2 = 2 * fs
    xb = sfft.irfft(Xb, 2 * n)
    nb_ = int(blades)
    per_blade = int(np.ceil(fs2 / speed / nb_))
    m = nb_ * per_blade
    n_rev = int(np.floor(speed * (2 * n - 1) / fs2))
    pos = (np.arange(n_rev)[:, None] + np.arange(m)[None, :] / m) / speed * fs2
    ang = np.interp(pos.ravel(), np.arange(2 * n), xb).reshape(n_rev, m)
    tsa = ang.mean(axis=0) - ang.mean()
    p_tot, p_sync = float(np.mean(ang**2)), float(np.mean(tsa**2))
    feats += [float(np.abs(tsa).max()) / np.sqrt(p_sync), float(sstats.kurtosis(tsa, fisher=False)),
              min(max((p_sync - (p_tot - p_sync) / (n_rev - 1)) / p_tot, 0.0), 1.0)]
    slots = [np.roll(tsa**2, -off).reshape(nb_, per_blade).sum(axis=1)
             for off in range(0, per_blade, max(per_blade // 4, 1))]
    e = max(slots, key=np.var)
    e = e - e.min()
    feats += [e.sum() ** 2 / (nb_ * (e**2).sum()), float((e > 0.5 * e.max()).mean()), float((e > 0.1 * e.max()).mean())]
    # band energies relative to the total
    power = np.cumsum(np.square(mag, dtype=np.float64))
    edges = np.clip(np.floor(np.asarray(s.band_edges_hz) / df).astype(int), 0, len(power) - 1)
    feats += [(power[edges[i + 1]] - power[edges[i]]) / power[-1] for i in range(len(edges) - 1)]
    feats += [np.log10(speed)] if s.speed else []
    return np.asarray(feats, dtype=np.float64)


# pool workers hold the unique records (sent once by the initializer) and take index lists
_W: dict = {}


def _init_worker(signals: np.ndarray, fs: float, speed: np.ndarray, blades: np.ndarray) -> None:
    _W.update(signals=signals, fs=fs, speed=speed, blades=blades)


def _plain_task(indices: np.ndarray) -> np.ndarray:
    sig, fs, speed, blades = _W["signals"], _W["fs"], _W["speed"], _W["blades"]
    return np.stack([plain_features(sig[i], fs, speed[i], blades[i]) for i in indices])


# --- timing --------------------------------------------------------------------------------------

def run_interleaved(cases: list[tuple[str, Callable[[], np.ndarray]]], repeats: int
                    ) -> tuple[dict[str, list[float]], dict[str, np.ndarray]]:
    """Wall seconds of every case, ``repeats`` times, round-robin (case 1, 2, ..., 1, 2, ...), so
    that a change of the background load during the run falls on every case alike; and each
    case's (last) result. An untimed round goes first."""
    times: dict[str, list[float]] = {label: [] for label, _ in cases}
    results: dict[str, np.ndarray] = {}
    for _, fn in cases:  # one untimed round: first-touch allocations, FFT plans, pool workers
        fn()
    for _ in range(repeats):
        for label, fn in cases:
            t0 = time.perf_counter()
            results[label] = fn()
            times[label].append(time.perf_counter() - t0)
    return times, results


def load_records(data: Path | None, n_unique: int, seed: int) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, str]:
    """Signals (n, n_samples) float32, fs, speed_hz, n_blades of up to ``n_unique`` records."""
    from rubdx.dataset import Dataset

    def read(root: Path) -> tuple:
        ds = Dataset(root)
        rows = ds.records.iloc[:n_unique]
        return (ds.signals(rows), ds.fs_hz, rows["speed_hz"].to_numpy(float),
                rows["n_blades"].to_numpy(float))

    if data is not None:
        return (*read(data), str(data))
    from rubdx.commands.generate import generate
    from rubdx.commands.cli import compose

    n_per_class = -(-n_unique // 4)
    with tempfile.TemporaryDirectory(prefix="bench_features_") as tmp:
        out = Path(tmp) / "data"
        t0 = time.perf_counter()
        generate(compose("generate", [f"out={out}", f"n_per_class={n_per_class}", f"seed={seed}", "workers=2"]),
                 log=lambda _msg: None)
        what = (f"generated: rubdx generate n_per_class={n_per_class} seed={seed} workers=2 "
                f"({time.perf_counter() - t0:.0f} s)")
        return (*read(out), what)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--records", type=int, default=1024, help="records per timed run (tiled)")
    parser.add_argument("--unique", type=int, default=64, help="distinct records to tile")
    parser.add_argument("--repeats", type=int, default=5, help="timed rounds over all cases")
    parser.add_argument("--seed", type=int, default=0, help="dataset seed and tiling shuffle seed")
    parser.add_argument("--other-chunks", type=int, nargs="*", default=[],
                        help="also time CasingFeatures.transform with these chunk sizes")
    parser.add_argument("--data", type=Path, default=None, help="read records from this DATASET instead")
    args = parser.parse_args(argv)
    if args.records < 1 or args.unique < 1 or args.repeats < 1 or any(c < 1 for c in args.other_chunks):
        parser.error("need --records, --unique, --repeats, --other-chunks >= 1")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    import numba
    import pandas as pd

    from rubdx.features.extract import casing_features
    from rubdx.features.transformer import CasingFeatures

    base, fs, speed_u, blades_u, source = load_records(args.data, args.unique, args.seed)
    n_u, n_samples = base.shape
    tile = np.random.default_rng(args.seed).permutation(np.resize(np.arange(n_u), args.records))
    signals = np.ascontiguousarray(base[tile])
    speed, blades = speed_u[tile], blades_u[tile]
    frame = pd.DataFrame({"signal": list(signals), "fs_hz": fs, "speed_hz": speed, "n_blades": blades.astype(int)})
    n = len(tile)
    names = SETTINGS.names()
    print(f"records: {n_u} distinct ({source}), {n_samples} samples at {fs:g} Hz "
          f"({n_samples / fs:g} s), speeds {speed_u.min():.1f}-{speed_u.max():.1f} Hz, tiled shuffled to {n}")
    print(f"{len(names)} features; wall clock, {args.repeats} rounds over all cases in turn; numba threads "
          f"{numba.get_num_threads()}, cores {multiprocessing.cpu_count()}\n")

    def ours_array(workers: int) -> Callable[[], np.ndarray]:
        st = FeatureSettings(workers=workers)
        return lambda: np.vstack([casing_features(signals[i: i + CHUNK], fs, speed[i: i + CHUNK],
                                                  blades[i: i + CHUNK], st) for i in range(0, n, CHUNK)])

    def with_threads(k: int, fn: Callable[[], np.ndarray]) -> Callable[[], np.ndarray]:
        def run() -> np.ndarray:
            before = numba.get_num_threads()
            numba.set_num_threads(k)
            try:
                return fn()
            finally:
                numba.set_num_threads(before)
        return run

    transformer = CasingFeatures(chunk_size=CHUNK, workers=2).fit(frame.iloc[:1])
    casing_features(signals[:2], fs, speed[:2], blades[:2])  # warm-up: load the numba kernel
    tasks = [np.arange(i, min(i + TASK_RECORDS, n)) for i in range(0, n, TASK_RECORDS)]
    _init_worker(base, fs, speed_u, blades_u)  # for the serial and the threaded plain loop
    ours_label = "ours: CasingFeatures.transform, chunk 64, 2 threads"
    base_label = "plain scipy loop, ProcessPool 2 workers  [BASELINE]"
    with cf.ProcessPoolExecutor(POOL_WORKERS, mp_context=multiprocessing.get_context("spawn"),
                                initializer=_init_worker, initargs=(base, fs, speed_u, blades_u)) as procs, \
            cf.ThreadPoolExecutor(POOL_WORKERS) as threads:
        list(procs.map(_plain_task, [tile[:1]] * (4 * POOL_WORKERS)))  # start and warm every worker
        cases: list[tuple[str, Callable[[], np.ndarray]]] = [
            (ours_label, lambda: transformer.transform(frame)),
            ("ours: casing_features, chunks of 64, 2 threads", ours_array(2)),
            ("ours: casing_features, chunks of 64, 1 thread", with_threads(1, ours_array(1))),
        ]
        for c in args.other_chunks:
            tr = CasingFeatures(chunk_size=c, workers=2).fit(frame.iloc[:1])
            cases.append((f"ours: CasingFeatures.transform, chunk {c}, 2 threads",
                          lambda tr=tr: tr.transform(frame)))
        cases += [
            ("plain scipy loop, 1 process (1 core)", lambda: np.vstack([_plain_task(tile[ix]) for ix in tasks])),
            (base_label, lambda: np.vstack(list(procs.map(_plain_task, [tile[ix] for ix in tasks])))),
            ("plain scipy loop, ThreadPool 2 threads",
             lambda: np.vstack(list(threads.map(_plain_task, [tile[ix] for ix in tasks])))),
        ]
        times, results = run_interleaved(cases, args.repeats)

    print(f"{'':<54} {'fastest s':>9} {'records/s':>10} {'median s':>9} {'records/s':>10}")
    for label, _ in cases:
        t = times[label]
        print(f"{label:<54} {min(t):9.3f} {n / min(t):10.1f} {np.median(t):9.3f} {n / np.median(t):10.1f}")
    base_rate = n / min(times[base_label])
    base_med = n / np.median(times[base_label])
    print("\nRATIOS: records/s / that of the baseline (plain loop, ProcessPool 2 workers), fastest and median")
    for label, _ in cases:
        fastest, median = n / min(times[label]) / base_rate, n / np.median(times[label]) / base_med
        print(f"  {label:<54} x{fastest:6.2f}   x{median:6.2f}")
    ours_rate = n / min(times[ours_label])
    print(f"  issue targets: plain ~800 records/s on 2 cores (here {base_rate:.0f}); ours >= 1500 "
          f"(here {ours_rate:.0f} for CasingFeatures: {'met' if ours_rate >= 1500 else 'NOT met'}, on a loaded machine "
          f"compare the ratio: 1500 / 800 = x1.9)")
    F_plain1 = results["plain scipy loop, 1 process (1 core)"]
    F_pool, F_thr = results[base_label], results["plain scipy loop, ThreadPool 2 threads"]
    ours_results = [(label.removeprefix("ours: "), F) for label, F in results.items() if label.startswith("ours")]

    # batching must not change a record's features
    single = np.vstack([casing_features(base[i: i + 1], fs, speed_u[i: i + 1], blades_u[i: i + 1])
                        for i in range(n_u)])[tile]
    print("\nchecks")
    for label, F in ours_results:
        d = np.abs(F - single)
        rel = d / np.maximum(np.abs(single), 1e-12)
        print(f"  batched vs per-record call: {label:<47} max abs diff {np.nanmax(d):.3g}, "
              f"max rel {np.nanmax(rel):.3g}, NaN mismatch {int((np.isnan(F) != np.isnan(single)).sum())}")
    same = max(float(np.max(np.abs(F - F_plain1))) for F in (F_pool, F_thr))
    print(f"  plain loop: pool / threads vs serial, max abs diff {same:.3g}")
    d = np.abs(F_plain1 - single)
    scale = np.maximum(np.median(np.abs(single), axis=0), 1e-12)
    med = np.median(d, axis=0) / scale
    order = np.argsort(med)[::-1]
    close = int((med < 0.02).sum())
    print(f"  plain loop vs ours: {close} of {len(names)} features within 2 % (median |diff| / median |ours|); "
          "the least close:")
    for j in order[:6]:
        print(f"    {names[j]:<24} median |diff| {np.median(d[:, j]):9.3g}  max |diff| {d[:, j].max():9.3g}  "
              f"median |ours| {np.median(np.abs(single[:, j])):9.3g}")


if __name__ == "__main__":
    main()
