"""Batch-norm statistics moved to a new machine from its healthy recordings (healthy-anchored AdaBN).

AdaBN (Li, Wang, Shi, Liu & Hou, "Revisiting batch normalization for practical domain adaptation",
ICLR workshop 2017; used by WDCNN, Zhang et al., Sensors 17(2):425, 2017) replaces each batch-norm
layer's running mean and variance by those of the target domain. Plain AdaBN needs target data
with the source's class mix; ``rubdx adapt`` has only healthy recordings of the new machine, and
normalising them with their own statistics would make "healthy" the machine's average, halfway
to a fault. So the anchor here is the healthy class on both sides: each layer's statistics are
moved so that the target's healthy windows leave the layer as the source's healthy windows did.

For one channel of a batch-norm layer with running mean ``mu`` and standard deviation ``sigma``,
source-healthy input mean/std ``m_s, s_s`` and target-healthy input mean/std ``m_t, s_t``
(through the layers before it, already adapted)::

    sigma' = sigma * s_t / s_s,     mu' = m_t + (mu - m_s) * sigma' / sigma

so that ``(x_t - mu') / sigma'`` has the mean and the spread of ``(x_s - mu) / sigma`` on healthy
windows; the learned affine (gamma, beta) is kept. Layers are moved one at a time from the input.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import torch
from torch import nn

MIN_STD_RATIO = 0.1  # a channel's spread is moved by at most 10x either way (channels dead on one side)
BATCH = 256


def _bn_layers(net: nn.Module) -> list[nn.modules.batchnorm._BatchNorm]:
    return [m for m in net.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]


@torch.inference_mode()
def _input_moments(net: nn.Module, layer: nn.Module, windows: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-channel mean and std (over windows and positions) of ``layer``'s input."""
    total, total_sq, count = None, None, 0
    seen: list[torch.Tensor] = []
    hook = layer.register_forward_pre_hook(lambda _m, args: seen.append(args[0].double()))
    try:
        for a in range(0, len(windows), BATCH):
            seen.clear()
            net(torch.from_numpy(np.ascontiguousarray(windows[a:a + BATCH], dtype=np.float32)))
            x = seen[0]
            dims = [0] + list(range(2, x.ndim))
            s, sq = x.sum(dim=dims), (x * x).sum(dim=dims)
            total = s if total is None else total + s
            total_sq = sq if total_sq is None else total_sq + sq
            count += x.numel() // x.shape[1]
    finally:
        hook.remove()
    mean = total / count
    var = (total_sq / count - mean * mean).clamp_min(0.0)
    return mean, var.sqrt()


def anchor_batchnorm(net: nn.Module, source_healthy: np.ndarray, target_healthy: np.ndarray) -> list[dict]:
    """Move ``net``'s batch-norm statistics (in place) so that windows of the target machine's
    healthy recordings (``target_healthy``, (n, window) m/s^2) pass each layer as the source's
    healthy windows (``source_healthy``) did. Returns per layer the median |shift| of the mean
    (in source standard deviations) and the median std ratio, for the log."""
    if len(source_healthy) == 0 or len(target_healthy) == 0:
        raise ValueError("anchor_batchnorm: needs healthy windows of both the source and the target")
    net.eval()
    layers = _bn_layers(net)
    source = [_input_moments(net, layer, source_healthy) for layer in layers]  # the unadapted network
    report = []
    for layer, (m_s, s_s) in zip(layers, source):
        m_t, s_t = _input_moments(net, layer, target_healthy)  # through the layers already moved
        mu = layer.running_mean.double()
        sigma = (layer.running_var.double() + layer.eps).sqrt()
        ratio = (s_t / s_s.clamp_min(1e-12)).clamp(MIN_STD_RATIO, 1 / MIN_STD_RATIO)
        sigma_new = sigma * ratio
        mu_new = m_t + (mu - m_s) * ratio
        layer.running_mean.copy_(mu_new.to(layer.running_mean.dtype))
        layer.running_var.copy_((sigma_new ** 2 - layer.eps).clamp_min(0.0).to(layer.running_var.dtype))
        report.append({"mean_shift_sd": float(((m_t - m_s) / s_s.clamp_min(1e-12)).abs().median()),
                       "std_ratio": float(ratio.median())})
    return report


def anchor_predictor(predictor, source_healthy: pd.DataFrame, target_healthy: pd.DataFrame) -> list[dict]:
    """``anchor_batchnorm`` on a ``CNNPredictor``'s network, from model-input frames (signal,
    fs_hz, speed_hz, n_blades) of the source's and the target machine's healthy records, cut into
    windows as inference cuts them; prints what moved."""
    source, _ = predictor.windows(source_healthy)
    target, _ = predictor.windows(target_healthy)
    moved = anchor_batchnorm(predictor.net, source, target)
    print(f"batch norm anchored to {len(target_healthy)} healthy recordings ({len(target)} windows); mean shift by "
          "layer (source sd): " + ", ".join(f"{m['mean_shift_sd']:.2f}" for m in moved), flush=True)
    return moved
