"""CPU cost of the rig simulator: the batched kernel against the scalar one, and against scipy's
adaptive RK45 on the same right-hand side.

Measures, in one process and on one thread (time.process_time):
0. the default dataset draw (conf/generate.yaml, seed 0: every class, random speeds, per-record
   transients): CPU s per labelled 1-s record of ``simulate_rig`` with the scalar reference kernel
   (``batch_size=0``, one record at a time, as before issue 18) and with the batched, vectorised
   kernel (``datagen.rig_batch``) at batch sizes 1/4/8/16/32, on the same records in the same run;
   the ratio batched / scalar; and their agreement: the largest relative RMS difference of a
   record's acceleration (the float32 signal written to the dataset) and whether every record's
   per-pass contact pattern (hence its counts and label) is identical (and that every batch size
   gives the same bytes); interleaved rounds, the fastest of each kernel counts;
1. the production path ``datagen.simulate.simulate_rig`` on a batch of default-rig records, after a
   warm-up call that loads the numba cache: CPU seconds per simulated second (record seconds only,
   and all seconds integrated: transient + record + FIR pad) and records per minute on one core;
2. one default record over a short span from the steady-state start, integrated by the numba
   fixed-step RK4 (``rig_integrate_states``, step 1/81920 s) and by
   ``scipy.integrate.solve_ivp(method="RK45")`` over the same compiled ``rig_rhs``: CPU seconds per
   simulated second and accuracy (relative RMS difference of the casing x-acceleration and of
   the disk displacement x1, pairwise and against RK4 at 1/16 of the step), with RK4 at h/2 and
   h/4 as a self-convergence check;
3. speed ratios against the solve_ivp baseline run in the same process (the machine is noisy,
   so only ratios are comparable between runs; nothing here asserts on time), also at equal or
   better accuracy.

Run from the repository root:
    .venv/bin/python benchmarks/bench_simulator.py [--duration 1.0] [--records 8] [--span 0.2]
        [--draw-records 32] [--only-batched]
"""
from __future__ import annotations

import os

# One thread everywhere, so process_time is the CPU time of a single core. Must be set before
# numpy / numba are imported. (simulate_rig runs on one thread; this also pins BLAS.)
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable, TypeVar  # noqa: E402

import numpy as np  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.optimize import OptimizeResult  # noqa: E402

# Run as a script, sys.path[0] is benchmarks/; put the repository root first so that ``datagen``
# is imported as the regular package of this checkout (its __init__ sets the numba cache folder).
REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rubdx.datagen.rig import (IX2_ACC, N_DOF, N_STATE, RigParams, parameter_vector, rig_params,  # noqa: E402
                         rig_rhs, static_equilibrium, steady_state_initial)
from rubdx.datagen.sensor import fir_half_length  # noqa: E402
from rubdx.datagen.simulate import rig_integrate_states, simulate_rig  # noqa: E402

RIG_CONFIG = REPO_ROOT / "conf" / "rig" / "paper_rig.yaml"
FS_HZ = 20480.0  # output sampling rate of the production records (simulate_rig's default)
OVERSAMPLE = 4  # integration rate / output rate in production (simulate_rig's default)
RK4_STEP_S = 1.0 / (FS_HZ * OVERSAMPLE)  # 1/81920 s, the production RK4 step
TRANSIENT_S = 0.5  # simulated time discarded before each production record
WARMUP_DURATION_S = 0.01  # a record just long enough to load every compiled kernel
IX1 = 0  # disk displacement x1 in the state vector

# solve_ivp tolerances. rtol 1e-6 is the brief's. The rig's displacements are small: the disk
# orbits at ~50 um, the other masses at 0.3-0.5 um RMS, and the casing moves only ~20 nm relative
# to the pedestal (the spring that sets the casing acceleration). An absolute 1e-12 m (1 pm) sits
# >= 5 decades below every displacement state and 4 below that relative motion.
IVP_RTOL = 1e-6
IVP_ATOL_DISPLACEMENT_M = 1e-12
# Velocities get the displacement tolerance times the casing mode's angular frequency (the
# fastest mode the measured signal shows), i.e. the same error on the scale of that oscillation:
# 1.9e-8 m/s, >= 3.5 decades below every velocity state's RMS (>= 7e-5 m/s).
# RK45's max_step: equal to the RK4 step, so that RK45 cannot step over a blade contact that RK4
# resolves (contacts last 0.05-0.27 ms here, i.e. 4-22 RK4 steps; the contact force is only C0
# at the start of a contact). A second, unconstrained RK45 run is shown for reference.
IVP_MAX_STEP_S = RK4_STEP_S

RK45_EVALS_PER_STEP = 6  # Dormand-Prince 5(4) with FSAL: 6 new stages per step attempt
RK45_START_EVALS = 2  # scipy's initial step selection evaluates f twice

RK4_REFINEMENTS = (1, 2, 4)  # RK4 runs at h, h/2, h/4: the production step and two refinements
# Accuracy reference: RK4 at h/16. The contact force has a kink where a contact starts, so RK4
# converges at only about second order here; the reference's error is then ~1/256 of the
# production step's (it differs from RK4 h/32 by ~4e-6 relative RMS in casing acceleration).
REFERENCE_REFINE = 16
REFERENCE_CHUNK = 4096  # samples per reference call (bounds memory: all fine states are returned)

# Repeat a timed call until both limits are met and report the fastest call: the fastest of
# several is the least disturbed by other load on the machine.
MIN_TIMED_CPU_S = 0.5
MIN_TIMED_RUNS = 3

T = TypeVar("T")


@dataclass(frozen=True)
class RigSetup:
    """Everything ``rig_rhs`` needs for the default record, plus its start state."""

    params: RigParams
    vec: np.ndarray  # parameter vector with the equilibrium offset, as simulate_rig builds it
    tips: np.ndarray  # blade tip errors (m)
    q_eq: np.ndarray  # static equilibrium displacements (m)
    y0: np.ndarray  # steady-state start state at t = 0


@dataclass(frozen=True)
class Timed:
    """CPU and wall seconds of the fastest of ``runs`` calls."""

    cpu_s: float
    wall_s: float
    runs: int


@dataclass(frozen=True)
class Run:
    """States of one integration at the RK4 sample times, with its timing."""

    label: str
    rk4_refine: int | None  # RK4 step = RK4_STEP_S / rk4_refine; None for solve_ivp
    states: np.ndarray  # (n_samples, N_STATE)
    timed: Timed
    note: str

    @property
    def is_rk4(self) -> bool:
        return self.rk4_refine is not None


def load_default_rig() -> RigSetup:
    """The default rig of conf/rig/paper_rig.yaml, set up as simulate_rig sets up a record."""
    cfg = OmegaConf.to_container(OmegaConf.load(RIG_CONFIG), resolve=True)
    p = rig_params(cfg)
    q = static_equilibrium(p)
    vec = parameter_vector(p, equilibrium_offset_x_m=q[0] - q[2])
    tips = np.asarray(p.tip_errors_m, dtype=np.float64)
    return RigSetup(params=p, vec=vec, tips=tips, q_eq=q, y0=steady_state_initial(p, q))


def time_call(fn: Callable[[], T], min_cpu_s: float = MIN_TIMED_CPU_S,
              min_runs: int = MIN_TIMED_RUNS) -> tuple[T, Timed]:
    """Call ``fn`` at least ``min_runs`` times and until ``min_cpu_s`` CPU seconds are spent;
    the fastest call wins."""
    best_cpu, best_wall, spent, runs = np.inf, np.inf, 0.0, 0
    result = None
    while runs < min_runs or spent < min_cpu_s:
        c0, w0 = time.process_time(), time.perf_counter()
        result = fn()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        best_cpu, best_wall = min(best_cpu, cpu), min(best_wall, wall)
        spent += cpu
        runs += 1
    return result, Timed(cpu_s=best_cpu, wall_s=best_wall, runs=runs)


def integrated_seconds(duration_s: float, transient_s: float) -> float:
    """Simulated seconds simulate_rig integrates per record: transient + record + FIR pad
    (the same step count as simulate_rig computes)."""
    pad = fir_half_length(OVERSAMPLE)
    n_steps = (int(round(transient_s * FS_HZ)) + int(round(duration_s * FS_HZ)) + pad) * OVERSAMPLE
    return n_steps * RK4_STEP_S


def bench_production(p: RigParams, n_records: int, duration_s: float) -> Timed:
    """Time simulate_rig on ``n_records`` copies of ``p`` after a short warm-up call."""
    simulate_rig([p], fs_hz=FS_HZ, duration_s=WARMUP_DURATION_S, transient_s=0.0, oversample=OVERSAMPLE)
    _, timed = time_call(lambda: simulate_rig([p] * n_records, fs_hz=FS_HZ, duration_s=duration_s,
                                              transient_s=TRANSIENT_S, oversample=OVERSAMPLE))
    return timed


def run_rk4(rig: RigSetup, step_s: float, n_samples: int, keep_every: int) -> tuple[np.ndarray, Timed]:
    """Numba RK4 states at every ``keep_every``-th step, ``n_samples`` of them, from rig.y0 at t=0."""
    n_steps = (n_samples - 1) * keep_every + 1
    rig_integrate_states(rig.y0, 0.0, step_s, 2, rig.vec, rig.tips)  # warm-up: load the kernel
    states, timed = time_call(lambda: rig_integrate_states(rig.y0, 0.0, step_s, n_steps, rig.vec, rig.tips))
    return states[::keep_every], timed


def make_ivp_rhs(rig: RigSetup) -> Callable[[float, np.ndarray], np.ndarray]:
    """f(t, y) for solve_ivp over the compiled rig_rhs. It returns a fresh array on every call:
    RK45 keeps the returned derivative (as the next step's first stage), so reusing one buffer
    would overwrite it on the next call."""
    vec, tips = rig.vec, rig.tips

    def f(t: float, y: np.ndarray) -> np.ndarray:
        dydt = np.empty(N_STATE)
        rig_rhs(t, y, vec, tips, dydt)
        return dydt

    return f


def ivp_atol(p: RigParams) -> np.ndarray:
    """Per-component absolute tolerance: displacements, then velocities (see the constants)."""
    casing_rad_s = 2.0 * np.pi * p.casing_mode_hz
    return np.concatenate([np.full(N_DOF, IVP_ATOL_DISPLACEMENT_M),
                           np.full(N_DOF, IVP_ATOL_DISPLACEMENT_M * casing_rad_s)])


def run_rk45(rig: RigSetup, t_eval: np.ndarray, max_step: float) -> tuple[np.ndarray, Timed, str]:
    """solve_ivp RK45 from rig.y0 at t=0, sampled at ``t_eval`` (dense output, included in the time)."""
    f = make_ivp_rhs(rig)
    atol = ivp_atol(rig.params)

    def solve() -> OptimizeResult:  # solve_ivp's OdeResult is an OptimizeResult
        sol = solve_ivp(f, (0.0, float(t_eval[-1])), rig.y0, method="RK45", t_eval=t_eval,
                        rtol=IVP_RTOL, atol=atol, max_step=max_step)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        return sol

    sol, timed = time_call(solve)
    attempts = (sol.nfev - RK45_START_EVALS) // RK45_EVALS_PER_STEP
    return sol.y.T, timed, f"nfev {sol.nfev}, ~{attempts} step attempts"


def reference_states(rig: RigSetup, n_samples: int) -> np.ndarray:
    """RK4 at RK4_STEP_S / REFERENCE_REFINE, sampled every RK4_STEP_S; integrated in chunks so
    that only the samples are kept in memory."""
    h = RK4_STEP_S / REFERENCE_REFINE
    out = np.empty((n_samples, N_STATE))
    out[0] = rig.y0
    y = rig.y0
    for first in range(0, n_samples - 1, REFERENCE_CHUNK):
        m = min(REFERENCE_CHUNK, n_samples - 1 - first)
        seg = rig_integrate_states(y, first * RK4_STEP_S, h, m * REFERENCE_REFINE + 1, rig.vec, rig.tips)
        out[first + 1: first + m + 1] = seg[REFERENCE_REFINE::REFERENCE_REFINE]
        y = seg[-1]
    return out


def casing_acceleration(rig: RigSetup, t: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Casing x-acceleration (m/s^2), dydt[IX2_ACC] of rig_rhs, along a trajectory."""
    dydt = np.empty(N_STATE)
    acc = np.empty(len(t))
    for i, (ti, yi) in enumerate(zip(t, states)):
        rig_rhs(float(ti), yi, rig.vec, rig.tips, dydt)
        acc[i] = dydt[IX2_ACC]
    return acc


def relative_rms(a: np.ndarray, ref: np.ndarray) -> float:
    """RMS of (a - ref) over RMS of ref."""
    return float(np.sqrt(np.mean((a - ref) ** 2)) / np.sqrt(np.mean(ref**2)))


def agreement(rig: RigSetup, t: np.ndarray, a: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Relative RMS difference of the casing x-acceleration and of disk x1 (about equilibrium)
    between the state trajectories ``a`` and ``ref``."""
    acc = relative_rms(casing_acceleration(rig, t, a), casing_acceleration(rig, t, ref))
    x1 = relative_rms(a[:, IX1] - rig.q_eq[IX1], ref[:, IX1] - rig.q_eq[IX1])
    return acc, x1


def bench_integrators(rig: RigSetup, span_s: float) -> tuple[np.ndarray, list[Run]]:
    """Integrate ``span_s`` of the default record with RK4 (h, h/2, h/4) and RK45 (max_step h, inf)."""
    n_samples = int(round(span_s / RK4_STEP_S)) + 1
    t = np.arange(n_samples) * RK4_STEP_S
    runs = []
    for k in RK4_REFINEMENTS:
        states, timed = run_rk4(rig, RK4_STEP_S / k, n_samples, keep_every=k)
        name = "h" if k == 1 else f"h/{k}"
        runs.append(Run(f"numba RK4 {name}", k, states, timed, f"step 1/{FS_HZ * OVERSAMPLE * k:.0f} s"))
    for max_step, name, note in ((IVP_MAX_STEP_S, "h", "the baseline"), (np.inf, "inf", "")):
        states, timed, counts = run_rk45(rig, t, max_step)
        runs.append(Run(f"scipy RK45 max_step {name}", None, states, timed,
                        counts + (f"; {note}" if note else "")))
    return t, runs


def print_production(timed: Timed, n_records: int, duration_s: float) -> float:
    """Print the production rows; return CPU s per integrated simulated second."""
    per_record = timed.cpu_s / n_records
    integ = integrated_seconds(duration_s, TRANSIENT_S)
    print(f"1. simulate_rig, {n_records} default records x {duration_s:g} s "
          f"(transient {TRANSIENT_S:g} s, FIR pad {integ - duration_s - TRANSIENT_S:.2e} s), "
          f"fs {FS_HZ:g} Hz x {OVERSAMPLE}")
    print(f"   batch CPU {timed.cpu_s:.3f} s (wall {timed.wall_s:.3f} s, fastest of {timed.runs})")
    print(f"   CPU s per record second      {per_record / duration_s:10.4f}")
    print(f"   CPU s per integrated second  {per_record / integ:10.4f}   ({integ:.6f} s per record)")
    print(f"   records per minute, 1 core   {60.0 / per_record:10.1f}")
    return per_record / integ


def print_integrators(rig: RigSetup, t: np.ndarray, runs: list[Run], errors: list[tuple[float, float]],
                      span_s: float) -> None:
    """Print CPU per simulated second, errors against the reference and the pairwise agreement."""
    by_label = {r.label: r for r in runs}
    print(f"\n2. one default record, {span_s:g} s from the steady-state start, {len(t)} samples at "
          f"1/{FS_HZ * OVERSAMPLE:.0f} s; RK45 rtol {IVP_RTOL:g}, atol {IVP_ATOL_DISPLACEMENT_M:g} m "
          f"and {ivp_atol(rig.params)[N_DOF]:.2g} m/s")
    print(f"   relative RMS error against RK4 h/{REFERENCE_REFINE} (casing x acceleration, disk x1)")
    print(f"   {'integrator':<26} {'CPU s/sim s':>11} {'runs':>4} {'err acc':>9} {'err x1':>9}  note")
    for r, (e_acc, e_x1) in zip(runs, errors):
        print(f"   {r.label:<26} {r.timed.cpu_s / span_s:11.4f} {r.timed.runs:4d} {e_acc:9.2e} {e_x1:9.2e}"
              f"  {r.note}")
    print(f"\n   agreement (relative RMS difference)   {'casing acc':>10} {'disk x1':>9}")
    for a, ref in (("scipy RK45 max_step h", "numba RK4 h"), ("numba RK4 h", "numba RK4 h/2")):
        acc, x1 = agreement(rig, t, by_label[a].states, by_label[ref].states)
        print(f"   {a + ' vs ' + ref.removeprefix('numba '):<37} {acc:10.2e} {x1:9.2e}")
    (coarse, e_c), (fine, e_f) = [(r, e) for r, e in zip(runs, errors) if r.is_rk4][::len(RK4_REFINEMENTS) - 1]
    halvings = np.log2(fine.rk4_refine / coarse.rk4_refine)
    print(f"   observed order of RK4, {coarse.label.removeprefix('numba RK4 ')} -> "
          f"{fine.label.removeprefix('numba RK4 ')} (mean per halving): casing acc "
          f"{np.log2(e_c[0] / e_f[0]) / halvings:.1f}, x1 {np.log2(e_c[1] / e_f[1]) / halvings:.1f} "
          f"(4 for a smooth rhs)")


def cheapest_as_accurate(runs: list[Run], errors: list[tuple[float, float]], target: int) -> int | None:
    """Index of the fastest RK4 run whose errors (both) are at most those of run ``target``."""
    ok = [i for i, r in enumerate(runs)
          if r.is_rk4 and errors[i][0] <= errors[target][0] and errors[i][1] <= errors[target][1]]
    return min(ok, key=lambda i: runs[i].timed.cpu_s) if ok else None


def print_ratios(runs: list[Run], errors: list[tuple[float, float]], span_s: float,
                 production_cpu_per_s: float) -> None:
    """Print speed ratios against the solve_ivp baseline (RK45, max_step = h), same process."""
    base = next(i for i, r in enumerate(runs) if r.label == "scipy RK45 max_step h")
    base_cpu = runs[base].timed.cpu_s / span_s
    print(f"\n3. speed ratio = CPU s per simulated s of the baseline ({runs[base].label}) / that of:")
    for r in runs:
        if r.is_rk4:
            print(f"   {r.label:<40} x{base_cpu / (r.timed.cpu_s / span_s):7.1f}")
    print(f"   {'simulate_rig, per integrated second':<40} x{base_cpu / production_cpu_per_s:7.1f}")
    print("   at equal or better accuracy (cheapest RK4 with both errors <= those of the RK45 run):")
    for i, r in enumerate(runs):
        if r.is_rk4:
            continue
        j = cheapest_as_accurate(runs, errors, i)
        if j is None:
            print(f"   {r.label:<26} no RK4 run here is as accurate")
        else:
            print(f"   {r.label:<26} vs {runs[j].label:<13} x{r.timed.cpu_s / runs[j].timed.cpu_s:7.1f}")


BATCH_SIZES = (1, 4, 8, 16, 32)


def default_draws(n: int) -> list:
    """The first ``n`` feasible records of the default dataset (conf/generate.yaml), seed 0."""
    from rubdx.commands.cli import compose
    from rubdx.datagen.draw import draw_record
    from rubdx.datagen.generate import GenerateSpec

    spec = GenerateSpec.from_config(compose("generate", ["out=/unused"]))
    draws, i = [], 0
    while len(draws) < n:
        d = draw_record(spec.draw, spec.seed, i, 0)
        i += 1
        if d.feasible:
            draws.append(d)
    return draws


def bench_batched(n_records: int, duration_s: float, rounds: int) -> None:
    """Section 0: scalar vs batched simulate_rig on the default dataset draw, same records, same run;
    ``rounds`` interleaved rounds over all kernels, the fastest round of each counts."""
    draws = default_draws(n_records)
    params = [d.params for d in draws]

    def run(batch_size: int):
        return simulate_rig(params, fs_hz=FS_HZ, duration_s=duration_s, oversample=OVERSAMPLE,
                            rngs=[np.random.default_rng(d.noise_seed) for d in draws], batch_size=batch_size)

    for b in (0, 1):  # warm-up: load both kernels
        simulate_rig(params[:1], fs_hz=FS_HZ, duration_s=WARMUP_DURATION_S, transient_s=0.0, batch_size=b)
    kernels = (0, *BATCH_SIZES)
    cpu = {b: np.inf for b in kernels}
    results = {}
    for _ in range(rounds):
        for b in kernels:
            c0 = time.process_time()
            results[b] = run(b)
            cpu[b] = min(cpu[b], (time.process_time() - c0) / n_records)
    ref = results[0]
    print(f"0. default dataset draw: {n_records} records x {duration_s:g} s (seed 0, classes "
          f"{sorted({d.target for d in draws})}), mean transient {float(np.mean(ref.transient_s)):.2f} s, "
          f"fs {FS_HZ:g} Hz x {OVERSAMPLE}; CPU s per labelled record (the whole simulate_rig: setup, "
          f"integration, sensor chain), fastest of {rounds} interleaved round(s)")
    print(f"   {'kernel':<22} {'CPU s/record':>12} {'ratio to scalar':>15} {'max rel RMS diff':>17} "
          f"{'contacts identical':>18}")
    print(f"   {'scalar (batch_size=0)':<22} {cpu[0]:12.4f} {1.0:15.3f} {'-':>17} {'-':>18}")
    for b in BATCH_SIZES:
        res = results[b]
        diff = max(relative_rms(res.acceleration_m_s2[i].astype(np.float64),
                                ref.acceleration_m_s2[i].astype(np.float64)) for i in range(n_records))
        same = all(np.array_equal(a, c) for a, c in zip(res.contact_passes, ref.contact_passes))
        same_bytes = results[b].acceleration_m_s2.tobytes() == results[BATCH_SIZES[0]].acceleration_m_s2.tobytes()
        print(f"   {f'batched, batch {b}':<22} {cpu[b]:12.4f} {cpu[b] / cpu[0]:15.3f} {diff:17.2e} "
              f"{'yes' if same else 'NO':>18}" + ("" if same_bytes else "   (bytes differ from batch 1!)"))
    print()


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=1.0, help="production record length (s)")
    parser.add_argument("--records", type=int, default=8, help="records in the production batch")
    parser.add_argument("--span", type=float, default=0.2,
                        help="simulated time (s) of the RK4 / RK45 comparison")
    parser.add_argument("--draw-records", type=int, default=32,
                        help="records of the default dataset draw in the scalar / batched comparison")
    parser.add_argument("--rounds", type=int, default=2,
                        help="interleaved timing rounds of the scalar / batched comparison (fastest counts)")
    parser.add_argument("--only-batched", action="store_true",
                        help="run only the scalar / batched comparison (section 0)")
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.records < 1 or args.span <= 0 or args.draw_records < 1 or args.rounds < 1:
        parser.error("need --duration > 0, --records >= 1, --span > 0, --draw-records >= 1, --rounds >= 1")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    bench_batched(args.draw_records, args.duration, args.rounds)
    if args.only_batched:
        return
    rig = load_default_rig()
    production = bench_production(rig.params, args.records, args.duration)
    production_cpu_per_s = print_production(production, args.records, args.duration)
    t, runs = bench_integrators(rig, args.span)
    reference = reference_states(rig, len(t))
    errors = [agreement(rig, t, r.states, reference) for r in runs]
    print_integrators(rig, t, runs, errors, args.span)
    print_ratios(runs, errors, args.span, production_cpu_per_s)


if __name__ == "__main__":
    main()
