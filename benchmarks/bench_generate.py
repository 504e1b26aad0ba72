"""Throughput of ``rubdx generate`` on the default dataset config, one worker against two.

Runs ``datagen.generate.generate(compose("generate", [...]))`` -- the config ``rubdx generate``
itself would run: conf/generate.yaml with its default ``dataset=smoke`` preset, 1 s records at
20480 Hz, 4 x oversampled RK4 -- into fresh temporary directories, with the same seed and size
for ``workers=1`` and ``workers=2``, and reports in one process:

1. wall seconds and records per minute of each run (the whole job as the command runs it:
   process-pool start-up, the workers' imports and numba cache loads, simulation, redraws,
   writing parts and manifest), fastest of ``--repeats`` runs, runs alternating 1, 2, 1, 2...;
   and the CPU seconds of the job (this process and its workers) and the cores it kept busy
   (CPU / wall): when other jobs hold the cores, the two-worker run cannot reach 2;
2. the RATIO of the two-worker rate to the one-worker rate and the parallel efficiency
   (rate_2 / rate_1) / 2, the only figures comparable between runs on this noisy 2-core machine;
3. redraws (from the manifest parts' ``redraws``): redraws per record, i.e. simulations spent on
   records whose outcome missed their class, and the share of records drawn more than once
   (``draw_attempts`` > 1), per class;
4. a check that both runs wrote the same dataset bytes (records/signals hashes), since how the
   work is split must not change a record;
5. the fixed cost of a ``workers>1`` job, timed separately: the job's own start-up (kernels
   loaded in the main process, workers forked from it, so they start with everything loaded),
   and for comparison a spawned pool, whose workers each import the job and load the kernels; and
   the two-worker ratio without the start-up (the rate a long job tends to). The redraws by part
   show how unevenly the parts' work fell.

Nothing here asserts on time. A warm-up job of one record per class runs first, so that the
numba cache on disk is current and the one-worker run does not pay a compilation the two-worker
run would then load; both runs then reuse the kernels already loaded in this process (the
one-worker run calls them here, the two-worker run forks its workers from here; a fresh
``rubdx generate`` loads them once in either case). With the default 32 records per part, 64
records are 2 parts (one per worker), 256 records 8 parts.

Run from the repository root:
    .venv/bin/python benchmarks/bench_generate.py [--n-per-class 16] [--repeats 1] [--seed 0]
    (issue 18's 256-record job: --n-per-class 64)
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing
import os
import resource
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

# Run as a script, sys.path[0] is benchmarks/; put the repository root first so that ``datagen``
# and ``rubdx`` are imported from this checkout.
REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

WORKER_COUNTS = (1, 2)


@dataclass(frozen=True)
class GenRun:
    workers: int
    wall_s: float
    cpu_s: float  # this process and its (reaped) worker processes, user + system
    n_records: int
    n_parts: int
    redraws: int
    records_sha256: str
    signals_sha256: tuple[str, ...]
    drawn_again_by_class: dict[str, tuple[int, int]]  # class -> (records drawn > once, records)
    redraws_by_part: tuple[int, ...]

    @property
    def per_minute(self) -> float:
        return 60.0 * self.n_records / self.wall_s


def overrides(out: Path, n_per_class: int, seed: int, workers: int,
              records_per_part: int | None) -> list[str]:
    ov = [f"out={out}", f"n_per_class={n_per_class}", f"seed={seed}", f"workers={workers}"]
    if records_per_part is not None:
        ov.append(f"records_per_part={records_per_part}")
    return ov


def cpu_seconds() -> float:
    """CPU seconds of this process plus those of its terminated, waited-for children (the pool's
    workers once it has shut down)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_generate(tmp: Path, tag: str, n_per_class: int, seed: int, workers: int,
                 records_per_part: int | None) -> GenRun:
    """One ``rubdx generate`` job into a new directory under ``tmp``, timed on the wall clock."""
    import pandas as pd

    from rubdx.commands.generate import generate
    from rubdx.classes import CLASSES
    from rubdx.commands.cli import compose

    out = tmp / tag
    cfg = compose("generate", overrides(out, n_per_class, seed, workers, records_per_part))
    c0, t0 = cpu_seconds(), time.perf_counter()
    generate(cfg, log=lambda _msg: None)
    wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
    manifest = json.loads((out / "manifest.json").read_text())
    parts = [manifest["parts"][k] for k in sorted(manifest["parts"])]
    records = pd.read_parquet(out / "records.parquet")
    again = {c: (int((records.loc[records["label"] == c, "draw_attempts"] > 1).sum()),
                 int((records["label"] == c).sum())) for c in CLASSES}
    return GenRun(workers=workers, wall_s=wall, cpu_s=cpu, n_records=int(manifest["n_records"]),
                  n_parts=int(manifest["n_parts"]), redraws=sum(int(p["redraws"]) for p in parts),
                  records_sha256=manifest["records_sha256"],
                  signals_sha256=tuple(p["signals_sha256"] for p in parts), drawn_again_by_class=again,
                  redraws_by_part=tuple(int(p["redraws"]) for p in parts))


def _worker_start(_: int) -> float:
    """In a fresh worker: import the generation job and load the simulator's kernels, as a
    task does before its first record; return the seconds it took."""
    t0 = time.perf_counter()
    import rubdx.datagen.generate  # noqa: F401
    from rubdx.datagen.rig import rig_params
    from rubdx.datagen.simulate import simulate_rig
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(OmegaConf.load(REPO_ROOT / "conf" / "rig" / "paper_rig.yaml"), resolve=True)
    simulate_rig([rig_params(cfg)], fs_hz=20480.0, duration_s=0.01, transient_s=0.0, oversample=4)
    return time.perf_counter() - t0


def pool_start_up(workers: int, n_per_class: int, seed: int) -> tuple[float, float, list[float]]:
    """Wall and CPU seconds of the job's own pool start-up (``datagen.executor.JobExecutor``: load
    the kernels here, fork the workers, which then have them), and each worker's wall seconds to
    be ready for its first record (import and kernel load: ~0 when forked)."""
    from rubdx.commands.cli import compose
    from rubdx.datagen.executor import JobExecutor
    from rubdx.datagen.generate import GenerateSpec, _warm_up

    spec = GenerateSpec.from_config(compose("generate", overrides(Path("/unused"), n_per_class, seed,
                                                                  workers, None)))
    c0, t0 = cpu_seconds(), time.perf_counter()
    with JobExecutor(spec.executor, spec.workers, spec.dask_address, lambda: _warm_up(spec)) as ex:
        per_worker = list(ex._pool.map(_worker_start, range(workers)))
        wall = time.perf_counter() - t0
    return wall, cpu_seconds() - c0, per_worker


def spawn_start_up(workers: int) -> tuple[float, float, list[float]]:
    """The same with spawned workers (the start method before issue 18, and where fork is not
    available): each worker imports the job and loads the kernels itself."""
    c0, t0 = cpu_seconds(), time.perf_counter()
    with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        # as many tasks as workers, each taking seconds, so each worker normally runs one (a
        # worker that ran two shows up as a near-zero share)
        per_worker = list(pool.map(_worker_start, range(workers)))
    return time.perf_counter() - t0, cpu_seconds() - c0, per_worker


def _spin(seconds: float) -> float:
    """Busy-loop for ``seconds`` of wall time; return the CPU seconds this process got."""
    c0, t0 = time.process_time(), time.perf_counter()
    x = 0
    while time.perf_counter() - t0 < seconds:
        x += 1
    return time.process_time() - c0


def core_capacity(workers: int, seconds: float = 2.0) -> float:
    """Cores this job can get right now: ``workers`` busy processes at once, their CPU seconds over
    the wall seconds (2.0 on an idle 2-core machine; other users' jobs lower it, and so the best
    workers=2 / workers=1 ratio that can be measured)."""
    with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return sum(pool.map(_spin, [seconds] * workers)) / seconds


def projected_ratio(r1: GenRun, r2: GenRun, start_wall: float, start_cpu: float) -> float:
    """workers=2 / workers=1 rate on an idle 2-core machine, from this run's measurements: each part
    costs (records + redraws) simulations at the one-worker run's CPU s per simulation, times the
    two-worker run's extra CPU per record (without the start-up's), split evenly over the part's
    tasks (chunks of ``batch_size`` records, ``datagen.generate.part_tasks``; the manifest has the
    redraws per part only); the tasks go to whichever worker is free, in order (as the pool hands
    them out); the two-worker job also pays the pool start-up measured above."""
    from rubdx.datagen.simulate import DEFAULT_BATCH_SIZE

    n_rec = r1.n_records / r1.n_parts
    chunks = -(-int(n_rec) // DEFAULT_BATCH_SIZE)
    work = [(n_rec + d) / chunks for d in r1.redraws_by_part for _ in range(chunks)]
    per_sim = r1.cpu_s / sum(work)
    extra = max(1.0, ((r2.cpu_s - start_cpu) / r2.n_records) / (r1.cpu_s / r1.n_records))  # never below 1
    free = [0.0] * max(WORKER_COUNTS)
    for w in work:
        k = free.index(min(free))
        free[k] += w * per_sim * extra
    return r1.cpu_s / (start_wall + max(free))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-per-class", type=int, default=16,
                        help="records per class of each job (4 x this records in all)")
    parser.add_argument("--repeats", type=int, default=1, help="jobs per worker count (fastest counts)")
    parser.add_argument("--seed", type=int, default=0, help="dataset seed (same for every job)")
    parser.add_argument("--records-per-part", type=int, default=None,
                        help="override records_per_part (default: the config's, 32)")
    args = parser.parse_args(argv)
    if args.n_per_class < 1 or args.repeats < 1 or args.seed < 0:
        parser.error("need --n-per-class >= 1, --repeats >= 1, --seed >= 0")
    if args.records_per_part is not None and args.records_per_part < 1:
        parser.error("need --records-per-part >= 1")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    from rubdx.commands.cli import compose

    cfg = compose("generate", overrides(Path("/unused"), args.n_per_class, args.seed, 1, args.records_per_part))
    print(f"rubdx generate, default config (dataset=smoke preset): {cfg['duration_s']:g} s records at "
          f"{cfg['fs_hz']:g} Hz, oversample {cfg['oversample']}, transient {cfg['transient_s']:g}-"
          f"{cfg['max_transient_s']:g} s ({cfg['transient_time_constants']:g} time constants of the least-damped mode), "
          f"{cfg['records_per_part']} records per part")
    print(f"{4 * args.n_per_class} records per job (n_per_class={args.n_per_class}), seed {args.seed}; "
          f"wall clock, fastest of {args.repeats} job(s) per worker count; load average at start "
          f"{os.getloadavg()[0]:.2f} on {multiprocessing.cpu_count()} cores\n")

    cap0 = core_capacity(max(WORKER_COUNTS))
    print(f"cores available to {max(WORKER_COUNTS)} busy processes at start: {cap0:.2f}")
    runs: dict[int, list[GenRun]] = {w: [] for w in WORKER_COUNTS}
    with tempfile.TemporaryDirectory(prefix="bench_generate_") as tmp_name:
        tmp = Path(tmp_name)
        warm = time.perf_counter()
        run_generate(tmp, "warmup", 1, args.seed + 1, 1, None)
        print(f"warm-up job (4 records, workers=1, loads/compiles the kernels): {time.perf_counter() - warm:.1f} s")
        for rep in range(args.repeats):
            for w in WORKER_COUNTS:
                r = run_generate(tmp, f"w{w}-{rep}", args.n_per_class, args.seed, w, args.records_per_part)
                runs[w].append(r)
                print(f"  job {rep + 1}, workers={w}: {r.wall_s:7.2f} s  ({r.per_minute:7.1f} records/min)")

    start_wall, start_cpu, per_worker = pool_start_up(max(WORKER_COUNTS), args.n_per_class, args.seed)
    print(f"  pool start-up alone, as the job does it (load kernels here, fork {max(WORKER_COUNTS)}): "
          f"{start_wall:.2f} s wall, {start_cpu:.2f} CPU s (per worker ready in "
          f"{', '.join(f'{t:.2f}' for t in per_worker)} s wall)")
    sp_wall, sp_cpu, sp_per_worker = spawn_start_up(max(WORKER_COUNTS))
    print(f"  for comparison, a spawned pool (import, load kernels in each worker): {sp_wall:.2f} s wall, "
          f"{sp_cpu:.2f} CPU s (per worker {', '.join(f'{t:.2f}' for t in sp_per_worker)} s wall)")
    cap1 = core_capacity(max(WORKER_COUNTS))
    print(f"  load average at end {os.getloadavg()[0]:.2f}; cores available to {max(WORKER_COUNTS)} busy "
          f"processes at end: {cap1:.2f}")

    best = {w: min(rs, key=lambda r: r.wall_s) for w, rs in runs.items()}
    print(f"\n{'workers':>7} {'records':>7} {'parts':>5} {'wall s':>8} {'records/min':>11} {'s/record':>9} "
          f"{'CPU s':>7} {'CPU s/record':>12} {'cores busy':>10}")
    for w in WORKER_COUNTS:
        r = best[w]
        print(f"{w:7d} {r.n_records:7d} {r.n_parts:5d} {r.wall_s:8.2f} {r.per_minute:11.1f} "
              f"{r.wall_s / r.n_records:9.3f} {r.cpu_s:7.2f} {r.cpu_s / r.n_records:12.3f} {r.cpu_s / r.wall_s:10.2f}")

    r1, r2 = best[1], best[2]
    speedup = r2.per_minute / r1.per_minute
    print("\nRATIOS (same process)")
    print(f"  rate workers=2 / rate workers=1        x{speedup:6.2f}")
    print(f"  parallel efficiency (ratio / 2)        {speedup / 2:7.1%}")
    print(f"  cores available to 2 busy processes    {0.5 * (cap0 + cap1):7.2f}  (mean of start and end; 2.00 idle)")
    print(f"  projected on an idle 2-core machine    x{projected_ratio(r1, r2, start_wall, start_cpu):6.2f}  (see projected_ratio)")
    steady = r2.n_records / max(r2.wall_s - start_wall, 1e-9) * 60.0
    print(f"  the same without the pool start-up     x{steady / r1.per_minute:6.2f}, efficiency "
          f"{steady / r1.per_minute / 2:.1%}  (workers=2 wall minus the start-up measured above)")
    cpu1 = r1.cpu_s / r1.n_records
    print(f"  CPU s per record, workers=2 / workers=1 x{(r2.cpu_s / r2.n_records) / cpu1:6.2f}, without the "
          f"start-up CPU x{((r2.cpu_s - start_cpu) / r2.n_records) / cpu1:5.2f}  (1.0: no extra work in parallel)")

    every = [r for rs in runs.values() for r in rs]
    same = (len({r.records_sha256 for r in every}) == 1 and len({r.signals_sha256 for r in every}) == 1
            and len({r.redraws for r in every}) == 1)
    print("\nredraws (manifest parts' \"redraws\"; identical in every job, same seed)")
    print(f"  redraws {r1.redraws} for {r1.n_records} records: {r1.redraws / r1.n_records:.3f} redraws per "
          f"record, i.e. {r1.redraws / (r1.n_records + r1.redraws):.1%} of all simulations were discarded")
    n_again = sum(a for a, _ in r1.drawn_again_by_class.values())
    print(f"  redraws by part: {list(r1.redraws_by_part)}")
    print(f"  records drawn more than once: {n_again} of {r1.n_records} ({n_again / r1.n_records:.1%}); by class: "
          + ", ".join(f"{c} {a}/{n}" for c, (a, n) in r1.drawn_again_by_class.items()))
    print(f"\nsame dataset bytes from workers=1 and workers=2: {'yes' if same else 'NO'}")


if __name__ == "__main__":
    main()
