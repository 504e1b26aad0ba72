"""The per-slot (Deep Sets) network (models.slot_net): its numpy inference is the torch network it
was trained as, it reads a set (slot order, padding and batch mates change nothing), and it learns a
fraction that is a mean over the slots on any blade count."""
from __future__ import annotations

import numpy as np
import pytest

from rubdx.features.slot_inputs import RECORD_SIZE, SLOT_SIZE
from rubdx.models.slot_net import SLOT_GUARD_QUANTILE, SlotNet, _torch_net, fit_slot_net, fit_slot_nets, mean_estimate


def _records(n: int, rng: np.random.Generator, blades=(8, 12, 16)):
    """Synthetic rub records: slot rows of noise whose column 0 is each slot's share of passes in
    contact (0 for most slots, U(0.3, 1) on a few); the truth is the slots' mean share and the count
    of touching slots."""
    slots, fraction, count = [], [], []
    for _ in range(n):
        nb = int(rng.choice(blades))
        s = rng.normal(0.0, 1.0, (nb, SLOT_SIZE))
        touching = rng.random(nb) < rng.uniform(0.1, 0.6)
        share = np.where(touching, rng.uniform(0.3, 1.0, nb), 0.0)
        s[:, 0] = share
        slots.append(s)
        fraction.append(share.mean())
        count.append(touching.sum())
    return slots, rng.normal(0.0, 1.0, (n, RECORD_SIZE)), np.array(fraction), np.array(count, float)


@pytest.fixture(scope="module")
def trained():
    rng = np.random.default_rng(0)
    slots, records, fraction, count = _records(1500, rng)  # 600 read 0.05: too few
    return fit_slot_net(slots, records, fraction, count, seed=0, epochs=40), rng


def test_numpy_inference_is_the_torch_network(trained) -> None:
    """The weights run in numpy give the torch network's own output (eval mode) on ragged batches."""
    import torch

    net, _ = trained
    slots, records, _, _ = _records(20, np.random.default_rng(5))
    phi, head, forward = _torch_net(torch)
    for lin, (w, b) in zip((phi[0], phi[3], head[0], head[3]), net.layers):
        lin.weight.data, lin.bias.data = torch.from_numpy(w), torch.from_numpy(b)
    phi.eval(), head.eval()
    with torch.no_grad():
        frac, count, _ = forward(*(torch.from_numpy(a) for a in net.inputs(slots, records)))
    got = net.predict(slots, records)
    assert got[0] == pytest.approx(frac.numpy(), abs=1e-5) and got[1] == pytest.approx(count.numpy(), abs=1e-4)


def test_a_record_reads_the_same_in_any_slot_order_and_any_batch(trained) -> None:
    net, _ = trained
    slots, records, _, _ = _records(6, np.random.default_rng(7), blades=(8,))
    wide, _, _, _ = _records(1, np.random.default_rng(8), blades=(24,))  # pads the batch to 24 slots
    alone = net.predict(slots[:1], records[:1])
    shuffled = net.predict([slots[0][np.random.default_rng(1).permutation(8)]], records[:1])
    batched = net.predict([slots[0], wide[0]], np.vstack([records[:1], records[1:2]]))
    for f, c in (shuffled, (batched[0][:1], batched[1][:1])):
        assert f == pytest.approx(alone[0], abs=1e-9) and c == pytest.approx(alone[1], abs=1e-9)


def test_it_learns_a_mean_over_the_slots_on_an_unseen_blade_count(trained) -> None:
    """Trained on 8, 12 and 16 slots: on 20 and 10 it reads the fraction to MAE < 0.03 (measured
    0.008 and 0.012) and the count within one on 90 % of records (measured all), where a constant
    reads MAE 0.09-0.11."""
    net, _ = trained
    for blades in ((20,), (10,)):
        slots, records, fraction, count = _records(200, np.random.default_rng(11), blades)
        f, c = mean_estimate([net], slots, records)
        assert np.mean(np.abs(f - fraction)) < 0.03
        assert np.mean(np.abs(fraction - fraction.mean())) > 0.08
        assert np.mean(np.abs(np.rint(c) - count) <= 1) >= 0.9


def test_the_same_seed_trains_the_same_network() -> None:
    rng = np.random.default_rng(3)
    slots, records, fraction, count = _records(60, rng)
    a, b = (fit_slot_net(slots, records, fraction, count, seed=4, epochs=2) for _ in range(2))
    assert all(np.array_equal(wa, wb) and np.array_equal(ba, bb) for (wa, ba), (wb, bb) in zip(a.layers, b.layers))
    assert isinstance(a, SlotNet)


@pytest.mark.parametrize("workers, n_folds", [(1, 3), (2, 3), (3, 5)])
def test_one_network_per_fold_and_the_guard_from_each_rows_own_fold(workers: int, n_folds: int) -> None:
    """fit_slot_nets fits one network per fold on the other folds' rows only (fold k's network is
    fit_slot_net on those rows with seed + k, weight for weight, whether this process fitted it or a
    worker process did: with workers=3 on five folds, one worker fits folds 1 and 4, the other 2), and
    its limit is the quantile of |fold k's network - regressor| over fold k's rows: a row read by a
    network that saw it would give a smaller limit."""
    rng = np.random.default_rng(12)
    slots, records, fraction, count = _records(90, rng)
    oof = fraction + rng.normal(0.0, 0.05, len(fraction))
    rows = np.arange(len(fraction))
    folds = [(rows[rows % n_folds != k], rows[rows % n_folds == k]) for k in range(n_folds)]
    nets, limit, nets_oof = fit_slot_nets(list(zip(slots, records)), fraction, count, oof, folds, seed=6,
                                          workers=workers)
    assert len(nets) == n_folds
    assert not np.array_equal(nets[0].layers[0][0], nets[1].layers[0][0])
    apart = np.empty(len(fraction))
    for k, (fit_rows, held) in enumerate(folds):
        alone = fit_slot_net([slots[i] for i in fit_rows], records[fit_rows], fraction[fit_rows], count[fit_rows],
                             seed=6 + k)
        assert all(np.array_equal(w, v) for (w, _), (v, _) in zip(nets[k].layers, alone.layers))
        np.testing.assert_array_equal(nets_oof[held], alone.predict([slots[i] for i in held], records[held])[0])
        apart[held] = np.abs(nets_oof[held] - oof[held])
    assert limit == pytest.approx(np.quantile(apart, SLOT_GUARD_QUANTILE), abs=1e-12)


def test_fold_workers_as_many_as_asked_or_cores_never_more_than_folds(monkeypatch, tmp_path) -> None:
    import os

    import rubdx.cores
    from rubdx.models.slot_net import fold_workers

    assert fold_workers(8, 5) == 5 and fold_workers(2, 5) == 2 and fold_workers(1, 5) == 1
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2})
    monkeypatch.setattr(rubdx.cores, "CGROUP_ROOT", tmp_path)  # no quota
    assert fold_workers(None, 5) == 3 and fold_workers(None, 2) == 2
    (tmp_path / "cpu.max").write_text("150000 100000\n")  # a container's --cpus=1.5: 2 processes, not 3
    assert fold_workers(None, 5) == 2
    with pytest.raises(ValueError, match="workers"):
        fold_workers(0, 5)


def test_a_failing_worker_is_an_error_naming_its_folds_and_leaves_nothing(monkeypatch, tmp_path) -> None:
    """A worker process that fails (here: its fold names a row that is not there) raises in the
    caller, naming the folds it held, how it ended and its own error; its files go with it."""
    import tempfile

    from rubdx.models.slot_net import fit_fold_nets

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    rng = np.random.default_rng(5)
    slots, records, fraction, count = _records(30, rng)
    tasks = [(np.arange(20), 0), (np.array([0, 99]), 1)]
    with pytest.raises(RuntimeError, match=r"folds \[1\] exited with 1:\n(.|\n)*IndexError"):
        fit_fold_nets(slots, records, fraction, count, tasks, workers=2)
    assert list(tmp_path.iterdir()) == []
    assert len(fit_fold_nets(slots, records, fraction, count, tasks[:1], workers=2)) == 1  # one fold: no worker


def test_an_unguarded_script_runs_its_top_level_once(tmp_path) -> None:
    """The worker processes do not re-import the caller's main module (as multiprocessing's spawn
    does), so a script without ``if __name__ == "__main__"`` fits its folds in workers and runs once."""
    import subprocess
    import sys

    script = tmp_path / "unguarded.py"
    script.write_text(
        "import numpy as np\n"
        "from rubdx.features.slot_inputs import RECORD_SIZE, SLOT_SIZE\n"
        "from rubdx.models.slot_net import fit_fold_nets\n"
        "print('top level ran')\n"
        "rng = np.random.default_rng(0)\n"
        "slots = [rng.normal(size=(4, SLOT_SIZE)) for _ in range(20)]\n"
        "records, f, b = rng.normal(size=(20, RECORD_SIZE)), rng.uniform(size=20), np.ones(20)\n"
        "print(len(fit_fold_nets(slots, records, f, b, [(np.arange(10), 0), (np.arange(10, 20), 1)], workers=2)))\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["top level ran", "2"]
