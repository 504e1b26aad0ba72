"""Healthy-anchored AdaBN (``rubdx.models.adabn``): what it must do to a network's batch norm."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from rubdx.models.adabn import anchor_batchnorm
from rubdx.models.cnn_net import WDCNN

WINDOW = 1024


def _net(scale: str = "linear") -> WDCNN:
    """A small WDCNN with batch-norm statistics of a training-like mix (not its defaults)."""
    torch.manual_seed(0)
    net = WDCNN(window=WINDOW, channels=(8, 16, 16), first_kernel=64, first_stride=16, fc=16, a0=0.01, scale=scale)
    net.train()
    with torch.no_grad():  # running statistics from a few batches of noise at several levels
        for level in (0.01, 0.1, 1.0, 0.3):
            net(torch.randn(64, WINDOW) * level)
    net.eval()
    return net


def _windows(rng: np.random.Generator, n: int, level: float) -> np.ndarray:
    t = np.arange(WINDOW) / 20480.0
    phase = rng.uniform(0, 2 * np.pi, (n, 1))
    x = level * (np.sin(2 * np.pi * 35.0 * t + phase) + 0.3 * rng.standard_normal((n, WINDOW)))
    return x.astype(np.float32)


def _logits(net: WDCNN, x: np.ndarray) -> np.ndarray:
    with torch.inference_mode():
        return net(torch.from_numpy(x)).numpy()


def test_a_louder_transfer_path_is_undone_exactly() -> None:
    """With a linear input layer and bias-free convolutions, a machine whose casing path is 3x as
    loud feeds every batch norm 3x the source's values; anchoring on the healthy windows alone must
    give every window of that machine, faults too, the logits of the source window it scales."""
    rng = np.random.default_rng(1)
    net = _net("linear")
    healthy = _windows(rng, 40, 0.02)
    fault = _windows(rng, 10, 0.5)  # not seen by the anchoring
    before = _logits(net, fault)
    assert not np.allclose(_logits(net, 3.0 * fault), before, atol=1e-2)  # the gain does matter
    anchor_batchnorm(net, healthy, 3.0 * healthy)
    np.testing.assert_allclose(_logits(net, 3.0 * fault), before, rtol=1e-4, atol=1e-4)


def test_anchoring_to_the_source_itself_changes_nothing() -> None:
    rng = np.random.default_rng(2)
    net = _net("signed_log")
    healthy = _windows(rng, 30, 0.05)
    state = {k: v.clone() for k, v in net.state_dict().items()}
    report = anchor_batchnorm(net, healthy, healthy)
    for k, v in net.state_dict().items():
        np.testing.assert_allclose(v.numpy(), state[k].numpy(), rtol=1e-5, atol=1e-6)
    assert all(r["mean_shift_sd"] < 1e-6 and r["std_ratio"] == pytest.approx(1.0) for r in report)


def test_healthy_target_windows_leave_each_layer_as_the_source_did() -> None:
    """Through the nonlinear (signed-log) input: after anchoring, the target's healthy windows
    reach the first batch norm's output with the source healthy windows' per-channel mean and spread."""
    rng = np.random.default_rng(3)
    net = _net("signed_log")
    source, target = _windows(rng, 60, 0.03), 5.0 * _windows(rng, 60, 0.03) + 0.01
    bn = net.features[1]
    seen: list[torch.Tensor] = []
    hook = bn.register_forward_hook(lambda _m, _a, out: seen.append(out.detach().double()))

    def moments(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seen.clear()
        _logits(net, x)
        y = seen[0]
        return y.mean(dim=(0, 2)).numpy(), y.std(dim=(0, 2)).numpy()

    m_src, s_src = moments(source)
    _, s_tgt = moments(target)
    assert np.max(np.abs(np.log(s_tgt / s_src))) > np.log(1.5)  # the target is another machine
    anchor_batchnorm(net, source, target)
    m_new, s_new = moments(target)
    hook.remove()
    np.testing.assert_allclose(m_new, m_src, atol=0.02 * max(1.0, float(np.max(s_src))))
    np.testing.assert_allclose(s_new, s_src, rtol=0.02)


def test_no_windows_is_refused() -> None:
    net = _net()
    with pytest.raises(ValueError, match="healthy windows"):
        anchor_batchnorm(net, np.zeros((0, WINDOW), np.float32), np.zeros((3, WINDOW), np.float32))
