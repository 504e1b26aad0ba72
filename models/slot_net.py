"""A per-slot (Deep Sets) estimate of the contact fraction and the blades in contact: one network
reads every blade slot's row of ``features.slot_inputs`` and pools over the slots (Zaheer et al.
2017, "Deep Sets"), so it reads any blade count without squeezing the slots into quantiles
(issue 15; benchmarks/per_slot_severity.py, benchmarks/results/severity.md).

Per slot: phi, two layers (SLOT_SIZE -> HIDDEN -> HIDDEN, ReLU, dropout before the second); the
slots' masked mean and max; a head on [slot, mean, max, record inputs] -> HIDDEN -> two sigmoids,
s_i (the slot's share of passes in contact) and p_i (the slot touches). Fraction = mean s_i, count
= sum p_i; loss |fraction - truth| + COUNT_WEIGHT |count - blades_in_contact| / N on the records'
truth alone (the TSA's slots are not aligned with blade indices). Trained in torch
(``fit_slot_net``); ``SlotNet`` keeps the weights as numpy arrays and applies them in numpy, so a
model that carries it predicts without importing torch. ``fit_slot_nets`` fits one per fold of the
training rows (their mean is read: one network alone read half the gain, severity.md) and the guard
``severity.SeverityRegressors.slot_fraction`` reads them with; the folds are fitted side by side,
in this process and worker processes, one thread each, with the weights of one after another
(``fit_fold_nets``).
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rubdx.cores import usable_cores
from rubdx.features.slot_inputs import RECORD_SIZE, SLOT_SIZE

# the design of session 17, unchanged since (benchmarks/results/severity.md, "Tried, not yet built")
HIDDEN = 64  # units of every hidden layer
DROPOUT = 0.1
COUNT_WEIGHT = 0.5  # the count's share of the loss, in blades over N
EPOCHS = 50
BATCH = 128
LEARNING_RATE = 2e-3  # AdamW, one-cycle schedule to this peak
WEIGHT_DECAY = 1e-4
CLIP_SD = 8.0  # standardised inputs are clipped at +-8 sd; NaN (a statistic with no passes) reads as 0
MASKED = -1e4  # added to padded slots' activations before the max pool
SLOT_GUARD_QUANTILE = 0.99  # the regressor alone where it and the networks disagree beyond this quantile of their
#                             out-of-fold disagreement on the training rows (chosen before its run; severity.md)


@dataclass
class SlotNet:
    """One trained network: its inputs' standardisation (per slot column and per record column)
    and its four layers' (weight (out, in), bias) as numpy arrays."""

    slot_mean: np.ndarray
    slot_sd: np.ndarray
    record_mean: np.ndarray
    record_sd: np.ndarray
    layers: list[tuple[np.ndarray, np.ndarray]]  # phi 1, phi 2, head 1, head 2

    def inputs(self, slots: list[np.ndarray], records: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """((B, Nmax, SLOT_SIZE) standardised slots, (B, Nmax) mask, (B, RECORD_SIZE) records) of
        ``slots`` (a (N_b, SLOT_SIZE) array per record) and ``records`` (B, RECORD_SIZE)."""
        return _standardised(slots, records, self.slot_mean, self.slot_sd, self.record_mean, self.record_sd)

    def predict(self, slots: list[np.ndarray], records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(fraction, count) per record, in numpy (float64)."""
        x, mask, r = (a.astype(np.float64) for a in self.inputs(slots, records))
        (w1, b1), (w2, b2), (w3, b3), (w4, b4) = self.layers
        h = np.maximum(np.maximum(x @ w1.T + b1, 0.0) @ w2.T + b2, 0.0)  # (B, N, HIDDEN)
        m = mask[..., None]
        mean = (h * m).sum(axis=1) / m.sum(axis=1)
        peak = (h + (1.0 - m) * MASKED).max(axis=1)
        ctx = np.broadcast_to(np.concatenate([mean, peak, r], axis=-1)[:, None, :],
                              (x.shape[0], x.shape[1], 2 * HIDDEN + RECORD_SIZE))
        z = np.maximum(np.concatenate([h, ctx], axis=-1) @ w3.T + b3, 0.0) @ w4.T + b4
        out = 1.0 / (1.0 + np.exp(-z)) * m
        n = mask.sum(axis=1)
        return out[..., 0].sum(axis=1) / n, out[..., 1].sum(axis=1)


def _standardised(slots, records, mu, sd, rmu, rsd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nmax = max(s.shape[0] for s in slots)
    x = np.zeros((len(slots), nmax, SLOT_SIZE), np.float32)
    mask = np.zeros((len(slots), nmax), np.float32)
    for i, s in enumerate(slots):
        x[i, : s.shape[0]] = np.clip(np.nan_to_num((s - mu) / sd), -CLIP_SD, CLIP_SD)
        mask[i, : s.shape[0]] = 1.0
    r = np.clip(np.nan_to_num((np.asarray(records) - rmu) / rsd), -CLIP_SD, CLIP_SD).astype(np.float32)
    return x, mask, r


def _torch_net(torch):
    """(phi, head, forward(x, mask, r) -> (fraction, count, n)) in torch, the layers ``SlotNet`` keeps."""
    nn = torch.nn
    phi = nn.Sequential(nn.Linear(SLOT_SIZE, HIDDEN), nn.ReLU(), nn.Dropout(DROPOUT), nn.Linear(HIDDEN, HIDDEN),
                        nn.ReLU())
    head = nn.Sequential(nn.Linear(3 * HIDDEN + RECORD_SIZE, HIDDEN), nn.ReLU(), nn.Dropout(DROPOUT),
                         nn.Linear(HIDDEN, 2))

    def forward(x, mask, r):
        h = phi(x)
        m = mask.unsqueeze(-1)
        mean = (h * m).sum(1) / m.sum(1)
        peak = (h + (1 - m) * MASKED).max(1).values
        ctx = torch.cat([mean, peak, r], -1).unsqueeze(1).expand(-1, x.shape[1], -1)
        out = torch.sigmoid(head(torch.cat([h, ctx], -1))) * m
        n = mask.sum(1)
        return out[..., 0].sum(1) / n, out[..., 1].sum(1), n

    return phi, head, forward


def fit_slot_net(slots: list[np.ndarray], records: np.ndarray, fraction: np.ndarray, blades: np.ndarray,
                 seed: int, epochs: int = EPOCHS) -> SlotNet:
    """One network on rub records' ``slot_inputs`` (``slots``, ``records``) and their truth
    (``contact_fraction``, ``blades_in_contact``), seeded; on one thread."""
    import torch

    torch.manual_seed(seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        every = np.vstack(slots)
        mu, sd = np.nanmean(every, 0), np.nanstd(every, 0) + 1e-9
        rmu, rsd = np.nanmean(records, 0), np.nanstd(records, 0) + 1e-9
        x, mask, r = (torch.from_numpy(a) for a in _standardised(slots, records, mu, sd, rmu, rsd))
        f = torch.tensor(np.asarray(fraction, float), dtype=torch.float32)
        b = torch.tensor(np.asarray(blades, float), dtype=torch.float32)
        phi, head, forward = _torch_net(torch)
        params = list(phi.parameters()) + list(head.parameters())
        opt = torch.optim.AdamW(params, lr=LEARNING_RATE, weight_decay=WEIGHT_DECAY)
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=LEARNING_RATE,
                                                    total_steps=epochs * int(np.ceil(len(f) / BATCH)))
        gen = torch.Generator().manual_seed(seed)
        phi.train(), head.train()
        for _ in range(epochs):
            for idx in torch.randperm(len(f), generator=gen).split(BATCH):
                frac, count, n = forward(x[idx], mask[idx], r[idx])
                loss = (frac - f[idx]).abs().mean() + COUNT_WEIGHT * ((count - b[idx]).abs() / n).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                sched.step()
        layers = [(lin.weight.detach().numpy().copy(), lin.bias.detach().numpy().copy())
                  for lin in (phi[0], phi[3], head[0], head[3])]
    finally:
        torch.set_num_threads(threads)
    return SlotNet(mu, sd, rmu, rsd, layers)


def mean_estimate(nets: list[SlotNet], slots: list[np.ndarray], records: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(fraction, count) per record, the mean over ``nets``."""
    got = [net.predict(slots, records) for net in nets]
    return np.mean([g[0] for g in got], axis=0), np.mean([g[1] for g in got], axis=0)


def _fit_rows(fit_rows: np.ndarray, seed: int, rows: dict) -> SlotNet:
    """``fit_slot_net`` on ``fit_rows`` of ``rows`` (slot_rows, records, fraction, blades)."""
    return fit_slot_net([rows["slot_rows"][i] for i in fit_rows], rows["records"][fit_rows],
                        rows["fraction"][fit_rows], rows["blades"][fit_rows], seed)


def fold_workers(workers: int | None, n_folds: int) -> int:
    """Processes that fit ``n_folds`` networks: ``workers``, or None for the cores this process may
    use (``rubdx.cores.usable_cores``: its affinity under a container's CPU quota), at most one per fold."""
    n = usable_cores() if workers is None else int(workers)
    if n < 1:
        raise ValueError(f"fold_workers: workers must be >= 1 or None, got {workers!r}")
    return min(n, n_folds)


def _fold_worker() -> None:
    """A worker process's body (``python -c``, argv: job file, result file): the networks of the
    job's (rows, tasks), pickled into the result file, which appears whole or not at all."""
    job, result = sys.argv[1:3]
    try:
        with open(job, "rb") as f:
            rows, tasks = pickle.load(f)
        nets = [_fit_rows(fit_rows, seed, rows) for fit_rows, seed in tasks]
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the caller reports it
        sys.exit(130)
    with open(result + ".part", "wb") as f:
        pickle.dump(nets, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(result + ".part", result)


def _start_worker(folder: Path, rows: dict, tasks: list) -> tuple[subprocess.Popen, Path]:
    """A fresh interpreter fitting ``tasks`` on ``rows`` (``_fold_worker``), and its result file; its
    errors go to ``folder``/stderr.txt. Not multiprocessing: fork is unsafe once torch and OpenMP
    have started threads, and spawn re-imports the caller's main module, which runs a script without
    a main guard again. This one imports rubdx alone, on the caller's sys.path (as spawn would)."""
    job, result = folder / "job.pickle", folder / "nets.pickle"
    folder.mkdir()
    with open(job, "wb") as f:
        pickle.dump((rows, tasks), f, protocol=pickle.HIGHEST_PROTOCOL)
    path = [p for p in sys.path if isinstance(p, str)]  # import skips other entries; their repr is no literal
    code = f"import sys; sys.path[:] = {path!r}; from rubdx.models.slot_net import _fold_worker; _fold_worker()"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}  # fit_slot_net runs on one thread
    with open(folder / "stderr.txt", "wb") as err:
        return subprocess.Popen([sys.executable, "-c", code, str(job), str(result)], env=env, stderr=err), result


def _worker_failure(proc: subprocess.Popen, folder: Path, folds: list[int]) -> RuntimeError:
    """The error of a worker that left no result: how it ended and the end of what it wrote."""
    rc = proc.returncode
    how = f"was killed by signal {-rc}" if rc < 0 else f"exited with {rc}"
    said = (folder / "stderr.txt").read_text(errors="replace").strip().splitlines()[-15:]
    return RuntimeError(f"fit_fold_nets: the worker process fitting folds {folds} {how}"
                        + (":\n" + "\n".join(said) if said else " and wrote nothing"))


def fit_fold_nets(slot_rows: list, records: np.ndarray, fraction: np.ndarray, blades: np.ndarray,
                  tasks: list[tuple[np.ndarray, int]], workers: int | None = None) -> list[SlotNet]:
    """``fit_slot_net`` on each task's (rows, seed), in order. With ``fold_workers`` n > 1, task k is
    fitted by this process when k % n == 0, else by worker process k % n of n - 1 (``_start_worker``;
    none in a frozen application or without ``sys.executable``): each network is seeded and
    single-threaded alone, so the weights are the same bits as one after another
    (tests/test_slot_net.py), and on 2 cores the networks of a default adapt or of the paper rig's
    training take 0.56-0.66 of their time (two runs of benchmarks/bench_slot_nets.py)."""
    rows = dict(slot_rows=slot_rows, records=records, fraction=fraction, blades=blades)
    n = fold_workers(workers, len(tasks)) if sys.executable and not getattr(sys, "frozen", False) else 1
    if n == 1:  # no worker: no job files either
        return [_fit_rows(fit_rows, seed, rows) for fit_rows, seed in tasks]
    share = [[k for k in range(len(tasks)) if k % n == w] for w in range(n)]
    procs: list[tuple[subprocess.Popen, Path]] = []
    with tempfile.TemporaryDirectory(prefix="rubdx-folds-") as tmp:
        try:
            for w in range(1, n):
                procs.append(_start_worker(Path(tmp) / f"worker{w}", rows, [tasks[k] for k in share[w]]))
            nets = {k: _fit_rows(*tasks[k], rows) for k in share[0]}
            for w, (proc, result) in enumerate(procs, start=1):
                if proc.wait() != 0 or not result.is_file():
                    raise _worker_failure(proc, Path(tmp) / f"worker{w}", share[w])
                with open(result, "rb") as f:
                    nets.update(zip(share[w], pickle.load(f)))
        finally:
            for proc, _ in procs:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    return [nets[k] for k in range(len(tasks))]


def fit_slot_nets(slots: list, fraction: np.ndarray, blades: np.ndarray, regressor_oof: np.ndarray, folds: list,
                  seed: int, workers: int | None = None) -> tuple[list, float, np.ndarray]:
    """(one per-slot network per fold, fitted without that fold's rows, on the rub rows' ``slots``
    and truth; the guard's limit; every row's fraction read by its own fold's network): the limit is
    the SLOT_GUARD_QUANTILE quantile over the rows of |that network - regressor|, with
    ``regressor_oof`` (the regressor's out-of-fold estimates on the same ``folds``). The networks' mean is what predict reads; with
    five folds, 5 networks on 4/5 of the rows each replace 3 on all of them plus 3 per fold for the
    guard (18): the same guarded fractions within 0.003 MAE on 16 sets, the limit 0.226 against
    0.218, a quarter of the training (benchmarks/results/severity.md, session 19). ``workers``: of
    ``fit_fold_nets``."""
    slot_rows, records = [s for s, _ in slots], np.stack([r for _, r in slots])
    fraction, blades = np.asarray(fraction, float), np.asarray(blades, float)
    nets = fit_fold_nets(slot_rows, records, fraction, blades,
                         [(np.asarray(fit_rows), seed + k) for k, (fit_rows, _) in enumerate(folds)], workers)
    oof = np.empty(len(fraction))
    for net, (_, held) in zip(nets, folds):
        oof[held] = net.predict([slot_rows[i] for i in held], records[held])[0]
    return nets, float(np.quantile(np.abs(oof - regressor_oof), SLOT_GUARD_QUANTILE)), oof


def guarded_mean(fraction: np.ndarray, nets_fraction: np.ndarray, limit: float) -> np.ndarray:
    """The mean of the regressor's ``fraction`` and the networks' where the two differ by at most
    ``limit``, else the regressor's (benchmarks/results/severity.md, session 18)."""
    fraction, nets_fraction = np.asarray(fraction, float), np.asarray(nets_fraction, float)
    return np.where(np.abs(nets_fraction - fraction) <= limit, 0.5 * (fraction + nets_fraction), fraction)
