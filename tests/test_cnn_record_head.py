"""The CNN's record head (models/cnn_record_head.py): the folded linear layer, the per-record
augmentation it is fitted on; its use in a trained model is in tests/test_cnn.py."""
from __future__ import annotations

import numpy as np
import pandas as pd
import torch
from scipy.special import softmax
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from rubdx.models.cnn_data import Augment
from rubdx.models.cnn_record_head import augmented_records, chosen_c, folded_linear, stretch_record


def test_the_folded_layer_gives_the_scaled_regressions_probabilities():
    rng = np.random.default_rng(0)
    y = np.repeat(np.arange(4), 50)
    E = rng.normal(size=(200, 6)) * [1, 10, 0.1, 3, 1, 50] + [0, 5, -2, 0, 100, 0] + 2.0 * y[:, None]
    scaler = StandardScaler().fit(E)
    lr = LogisticRegression(max_iter=5000).fit(scaler.transform(E), y)
    w, b = folded_linear(scaler, lr)
    np.testing.assert_allclose(softmax(E @ w.T + b, axis=1), lr.predict_proba(scaler.transform(E)), atol=1e-10)


def test_stretch_moves_every_frequency_by_the_factor():
    fs, f, n = 20480.0, 1000.0, 20480
    x = np.sin(2 * np.pi * f * np.arange(n) / fs)
    y = stretch_record(x, 1.25)
    assert len(y) == int(np.floor((n - 1) / 1.25)) + 1 == 16384
    peak = np.fft.rfftfreq(len(y), 1 / fs)[np.argmax(np.abs(np.fft.rfft(y * np.hanning(len(y)))))]
    assert abs(peak - 1250.0) < 2.0, peak


def test_each_record_gets_one_stretch_and_noise_at_its_snr():
    fs, n = 20480.0, 8192
    rng = np.random.default_rng(1)
    clean = [np.sin(2 * np.pi * 420 * np.arange(n) / fs).astype(np.float32) * (k + 1) for k in range(3)]
    frame = pd.DataFrame({"signal": clean, "fs_hz": fs, "speed_hz": [35.0, 30.0, 25.0], "n_blades": 12})
    aug = Augment(gain=0.0, noise_prob=1.0, stretch_prob=1.0, stretch=(1.25, 1.25))  # noise_prob: not used
    out = augmented_records(frame, aug, np.array([0.0, 0.0, 10.0]), torch.Generator().manual_seed(0), rng)
    # the speed as it was (training stretches windows after order tracking: the orders move too)
    assert list(out["speed_hz"]) == list(frame["speed_hz"]) == [35.0, 30.0, 25.0]
    assert all(len(x) == n for x in frame["signal"])  # the input frame is left as it was
    for k, (x, snr) in enumerate(zip(out["signal"], [0.0, 0.0, 10.0])):
        ref = stretch_record(clean[k], 1.25)
        assert len(x) == len(ref)
        noise = np.asarray(x, float) - ref
        ratio_db = 10 * np.log10(np.var(ref) / np.var(noise))
        assert abs(ratio_db - snr) < 0.3, (k, ratio_db)
    bare = augmented_records(frame, None, None, torch.Generator().manual_seed(0), rng)
    assert all(np.array_equal(a, b) for a, b in zip(bare["signal"], clean))


def test_c_is_chosen_on_folds_that_keep_a_records_copies_together():
    """Labels that no feature explains, each record copied 5 times: a fold that split the copies
    would reward memorising them (the weakest regularisation); kept together, the strongest wins.
    A label the features do explain, with many records: the weakest regularisation wins."""
    rng = np.random.default_rng(2)
    Cs = (0.001, 0.1, 10.0)
    records = rng.normal(size=(300, 20))
    y = rng.integers(0, 4, 300)
    E = np.repeat(records, 5, axis=0) + 0.01 * rng.normal(size=(1500, 20))
    assert chosen_c(E, np.repeat(y, 5), np.repeat(np.arange(300), 5), Cs) == 0.001
    X = rng.normal(size=(2000, 5))
    y = np.argmax(X[:, :4] * 3, axis=1)
    assert chosen_c(X, y, np.arange(2000), Cs) == 10.0
    assert chosen_c(X, y, np.arange(2000), (0.5,)) == 0.5
