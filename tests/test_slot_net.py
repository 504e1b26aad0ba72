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


def test_one_network_per_fold_and_the_guard_from_each_rows_own_fold() -> None:
    """fit_slot_nets fits one network per fold on the other folds' rows only (fold k's network is
    fit_slot_net on those rows with seed + k, weight for weight), and its limit is the quantile of
    |fold k's network - regressor| over fold k's rows: a row read by a network that saw it would
    give a smaller limit."""
    rng = np.random.default_rng(12)
    slots, records, fraction, count = _records(90, rng)
    oof = fraction + rng.normal(0.0, 0.05, len(fraction))
    rows = np.arange(len(fraction))
    folds = [(rows[rows % 3 != k], rows[rows % 3 == k]) for k in range(3)]
    nets, limit, nets_oof = fit_slot_nets(list(zip(slots, records)), fraction, count, oof, folds, seed=6)
    assert len(nets) == 3
    apart = np.empty(len(fraction))
    for k, (fit_rows, held) in enumerate(folds):
        alone = fit_slot_net([slots[i] for i in fit_rows], records[fit_rows], fraction[fit_rows], count[fit_rows],
                             seed=6 + k)
        assert all(np.array_equal(w, v) for (w, _), (v, _) in zip(nets[k].layers, alone.layers))
        np.testing.assert_array_equal(nets_oof[held], alone.predict([slots[i] for i in held], records[held])[0])
        apart[held] = np.abs(nets_oof[held] - oof[held])
    assert limit == pytest.approx(np.quantile(apart, SLOT_GUARD_QUANTILE), abs=1e-12)
