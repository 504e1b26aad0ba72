"""The CNN's training data: window stores over records, augmentation and the window dataset.

A store holds records and reads ``n`` samples of record ``i`` from ``start`` (zero-padded past
its end): ``DatasetStore`` straight from a ``rubdx.dataset.Dataset``'s memory-mapped parts,
``FlatStore`` from one memory-mapped .npy of preprocessed (order-tracked) records written by
``build_flat_store``. ``WindowDataset`` cuts (record, offset) windows from a store, jittered and
augmented (``Augment``) on the training side only.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from rubdx.atomic import save_json_atomic
from rubdx.models.cnn_input import Preprocessing, window_offsets


class DatasetStore:
    """Raw records of a ``rubdx.dataset.Dataset`` (rows ``rows``): windows read from its memory maps."""

    def __init__(self, data, rows: pd.DataFrame):
        self.data = data
        self.part = rows["part"].to_numpy(int)
        self.row = rows["row"].to_numpy(int)
        self.lengths = np.full(len(rows), data.n_samples, dtype=np.int64)

    def read(self, i: int, start: int, n: int, out: np.ndarray) -> None:
        seg = self.data.part(int(self.part[i]))[int(self.row[i]), start:start + n]
        out[:len(seg)] = seg
        out[len(seg):] = 0.0


class FlatStore:
    """Preprocessed records concatenated in one float32 .npy (memory-mapped), with their starts."""

    def __init__(self, path, starts: np.ndarray, lengths: np.ndarray):
        self.flat = np.load(path, mmap_mode="r", allow_pickle=False)
        self.starts = np.asarray(starts, dtype=np.int64)
        self.lengths = np.asarray(lengths, dtype=np.int64)

    def read(self, i: int, start: int, n: int, out: np.ndarray) -> None:
        n_avail = max(min(n, int(self.lengths[i]) - start), 0)
        a = int(self.starts[i]) + start
        out[:n_avail] = self.flat[a:a + n_avail]
        out[n_avail:] = 0.0


def build_flat_store(path, data, rows: pd.DataFrame, prep: Preprocessing, chunk: int = 64) -> FlatStore:
    """Preprocess (order-track) ``rows`` of ``data`` chunk by chunk into ``path`` (a .npy written
    through a memory map; never all signals in memory)."""
    path = Path(path)
    fs = rows["fs_hz"].to_numpy(float)
    n = data.n_samples
    meta_path = path.with_suffix(".json")
    ids = rows["record_id"].astype(str).tolist()
    # speeds (estimating them needs the signals, so read chunk by chunk)
    speeds = np.empty(len(rows))
    for a in range(0, len(rows), chunk):
        sl = rows.iloc[a:a + chunk]
        speeds[a:a + chunk] = prep.speeds(list(data.signals(sl)), fs[a:a + chunk], sl["speed_hz"].to_numpy(float))
    lengths = np.array([prep.length(n, fs[i], speeds[i]) for i in range(len(rows))], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    key = {"record_ids": ids, "prep": prep.key(), "lengths": lengths.tolist()}
    if path.is_file() and meta_path.is_file():
        if json.loads(meta_path.read_text()) == key:
            return FlatStore(path, starts, lengths)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npy")
    flat = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.float32, shape=(int(lengths.sum()),))
    for a in range(0, len(rows), chunk):
        sl = rows.iloc[a:a + chunk]
        for j, x in enumerate(data.signals(sl)):
            i = a + j
            flat[starts[i]:starts[i] + lengths[i]] = prep.apply(x, fs[i], speeds[i])
    flat.flush()
    del flat
    tmp.replace(path)
    save_json_atomic(meta_path, key)
    return FlatStore(path, starts, lengths)


@dataclass(frozen=True)
class Augment:
    """Training-side augmentation of a batch of windows (m/s^2), drawn from one torch generator."""

    gain: float = 0.03  # x *= 1 + U(-gain, gain)
    noise_prob: float = 0.5  # share of windows that get white noise
    snr_db: tuple[float, float] = (10.0, 40.0)  # their SNR, uniform in dB, relative to the window rms
    jitter: bool = True  # shift each window by U(-hop/2, hop/2) around its nominal offset
    # conf/model/cnn1d.yaml sets the values in use; these defaults are the bare, stretch-free ones
    stretch_prob: float = 0.0  # share of windows resampled in time by a factor a: x(a t)...
    stretch: tuple[float, float] = (1.0, 1.0)  # ...log-uniform in this range (every frequency x a)
    # another casing's transfer path: on eq_prob of the windows the spectrum is multiplied by
    # eq_bumps Gaussian bumps in log frequency (std eq_width_oct octaves), centres log-uniform in
    # eq_band_hz, gains uniform in +-eq_db (``transfer_gains``)
    eq_prob: float = 0.0
    eq_db: float = 0.0
    eq_band_hz: tuple[float, float] = (500.0, 9000.0)
    eq_bumps: int = 2
    eq_width_oct: float = 0.5

    def __post_init__(self) -> None:
        lo, hi = self.stretch
        if not 0 < lo <= hi or not 0 <= self.stretch_prob <= 1:
            raise ValueError(f"augment: stretch must be 0 < low <= high and stretch_prob in [0, 1], "
                             f"got {self.stretch} and {self.stretch_prob}")
        f_lo, f_hi = self.eq_band_hz
        if (not 0 <= self.eq_prob <= 1 or self.eq_db < 0 or not 0 < f_lo <= f_hi or self.eq_bumps < 1
                or not self.eq_width_oct > 0):
            raise ValueError(f"augment: eq_prob in [0, 1], eq_db >= 0, 0 < eq_band_hz low <= high, eq_bumps >= 1 "
                             f"and eq_width_oct > 0, got {self.eq_prob}, {self.eq_db}, {self.eq_band_hz}, "
                             f"{self.eq_bumps}, {self.eq_width_oct}")

    @property
    def equalises(self) -> bool:
        return self.eq_prob > 0 and self.eq_db > 0

    def stretch_factors(self, n: int, g: torch.Generator) -> np.ndarray:
        """Per window the time-scale factor a (1 where not stretched)."""
        lo, hi = np.log(self.stretch[0]), np.log(self.stretch[1])
        a = torch.exp(lo + (hi - lo) * torch.rand(n, generator=g, dtype=torch.float64))
        on = torch.rand(n, generator=g, dtype=torch.float64) < self.stretch_prob
        return torch.where(on, a, torch.ones_like(a)).numpy()

    def transfer_gains(self, n: int, window: int, fs_hz: float, g: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """(indices of the windows given a transfer path, their (k, window // 2 + 1) amplitude gains
        over the rfft bins): 10^(G/20) with G (dB) the sum of ``eq_bumps`` bumps
        ``A exp(-(log2 f - log2 fc)^2 / (2 w^2))``, fc log-uniform in ``eq_band_hz``, A uniform in
        +-``eq_db``, w = ``eq_width_oct``. The draws are made for all n windows (the generator's
        stream does not depend on which are chosen)."""
        lo, hi = np.log2(self.eq_band_hz[0]), np.log2(self.eq_band_hz[1])
        centre = lo + (hi - lo) * torch.rand(n, self.eq_bumps, 1, generator=g)
        amp = self.eq_db * (2 * torch.rand(n, self.eq_bumps, 1, generator=g) - 1)
        on = torch.nonzero(torch.rand(n, generator=g) < self.eq_prob).flatten()
        f = torch.fft.rfftfreq(window, 1.0 / fs_hz)
        logf = torch.log2(torch.clamp(f, min=float(f[1])))
        z = (logf[None, None, :] - centre[on]) / self.eq_width_oct
        db = (amp[on] * torch.exp(-0.5 * z * z)).sum(dim=1)
        return on, torch.exp(db * (np.log(10.0) / 20))

    def __call__(self, x: torch.Tensor, g: torch.Generator, fs_hz: float | None = None) -> torch.Tensor:
        b = x.shape[0]
        if self.equalises:  # the transfer path first: gain and sensor noise come after it
            if fs_hz is None:
                raise ValueError("augment: eq_* needs the windows' sample rate")
            on, gain = self.transfer_gains(b, x.shape[1], fs_hz, g)
            if len(on):
                x = x.clone()
                x[on] = torch.fft.irfft(torch.fft.rfft(x[on], dim=1) * gain, n=x.shape[1], dim=1)
        if self.gain:
            x = x * (1 + self.gain * (2 * torch.rand(b, 1, generator=g) - 1))
        if self.noise_prob:
            lo, hi = self.snr_db
            snr = lo + (hi - lo) * torch.rand(b, 1, generator=g)
            on = torch.nonzero(torch.rand(b, generator=g) < self.noise_prob).flatten()
            if len(on):  # noise drawn for the chosen windows only
                rms = x[on].std(dim=1, keepdim=True, correction=0)
                scale = rms * torch.pow(10.0, -snr[on] / 20)
                x = x.clone()
                x[on] += scale * torch.randn((len(on), x.shape[1]), generator=g)
        return x


class WindowDataset(torch.utils.data.Dataset):
    """Windows over (record, offset) pairs of a store; ``ds[list_of_indices]`` returns a batch.

    Item i is the window of record ``pairs[i, 0]`` at offset ``pairs[i, 1]`` (every ``hop``
    samples, ``window_offsets``) with its label. With a generator (training) the offset is
    jittered and the batch augmented; without one (evaluation) windows are exact and clean.
    Use with ``DataLoader(ds, sampler=BatchSampler(...), batch_size=None)``: one call per batch."""

    def __init__(self, store, labels: np.ndarray, window: int, hop: int, augment: Augment | None = None,
                 generator: torch.Generator | None = None, fs_hz: float | None = None):
        self.store = store
        self.fs_hz = fs_hz  # the windows' sample rate (Augment's eq_* bands are in Hz)
        self.labels = np.asarray(labels, dtype=np.int64)
        self.window = int(window)
        self.hop = int(hop)
        self.augment = augment
        self.generator = generator
        pairs = [(i, o) for i, L in enumerate(store.lengths) for o in window_offsets(int(L), self.window, self.hop)]
        self.pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, idx):
        single = isinstance(idx, (int, np.integer))
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        rec, off = self.pairs[idx, 0], self.pairs[idx, 1].copy()
        train = self.generator is not None
        if train and self.augment is not None and self.augment.jitter:
            half = self.hop // 2
            shift = torch.randint(-half, half + 1, (len(idx),), generator=self.generator).numpy()
            room = np.maximum(self.store.lengths[rec] - self.window, 0)
            off = np.clip(off + shift, 0, room)
        out = np.empty((len(idx), self.window), dtype=np.float32)
        if train and self.augment is not None and self.augment.stretch_prob > 0:
            self._read_stretched(rec, off, out, self.augment.stretch_factors(len(idx), self.generator))
        else:
            for k in range(len(idx)):
                self.store.read(int(rec[k]), int(off[k]), self.window, out[k])
        x = torch.from_numpy(out)
        if train and self.augment is not None:
            x = self.augment(x, self.generator, self.fs_hz)
        y = torch.from_numpy(self.labels[rec])
        return (x[0], y[0]) if single else (x, y)

    def _read_stretched(self, rec: np.ndarray, off: np.ndarray, out: np.ndarray, a: np.ndarray) -> None:
        """Window k is x(start_k + a_k t), t = 0..window-1, linearly interpolated from the
        ceil(a_k (window - 1)) + 2 samples from start_k: the offset, moved back where the segment
        would run past the record's end (a record shorter than the segment is zero-padded, as
        the plain path pads a record shorter than a window). Windows with a = 1 are read plainly.
        No anti-alias filter: for a > 1, content above fs / (2 a) folds back (white noise and
        casing modes above 6.4 kHz at 1.6)."""
        on = np.flatnonzero(a != 1.0)
        for k in np.flatnonzero(a == 1.0):
            self.store.read(int(rec[k]), int(off[k]), self.window, out[k])
        if not len(on):
            return
        rec, off, a = rec[on], off[on], a[on]
        need = np.ceil(a * (self.window - 1)).astype(np.int64) + 2
        start = np.maximum(np.minimum(off, self.store.lengths[rec] - need), 0)
        seg = np.empty((len(rec), int(need.max())), dtype=np.float32)
        for k in range(len(rec)):  # samples past a window's own need are read but never used
            self.store.read(int(rec[k]), int(start[k]), seg.shape[1], seg[k])
        pos = np.arange(self.window, dtype=np.float64)[None, :] * a[:, None]
        i = pos.astype(np.int64)
        w = pos - i  # float64 weights, as numpy.interp
        i += (np.arange(len(rec), dtype=np.int64) * seg.shape[1])[:, None]  # rows of the flat segment
        flat = seg.reshape(-1)
        left = flat[i]
        out[on] = left + w * (flat[i + 1] - left)
