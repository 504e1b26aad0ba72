"""The evaluation protocol's calibration figures and README table (benchmarks/evaluation_protocol.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.benchmark_modules import benchmark_module

protocol = benchmark_module("evaluation_protocol")


def _proba(top: np.ndarray, label: np.ndarray) -> np.ndarray:
    """4-class probabilities with ``top`` on ``label`` and the rest spread evenly."""
    p = np.repeat(((1 - top) / 3)[:, None], 4, axis=1)
    p[np.arange(len(top)), label] = top
    return p


def test_overconfident_model_has_the_gap_as_its_ece() -> None:
    """Every record at confidence 0.9, 60 % of them right: ECE = |0.6 - 0.9| = 0.3, all in one bin."""
    y = np.zeros(1000, dtype=int)
    pred = np.where(np.arange(1000) < 600, 0, 1)
    p = _proba(np.full(1000, 0.9), pred)
    assert protocol.expected_calibration_error(y, p) == pytest.approx(0.3, abs=1e-12)
    t = protocol.reliability_table(y, p)
    assert t["n"].sum() == 1000 and t.loc[t["bin"] == "0.8-0.9", "n"].item() == 1000
    assert t.loc[t["bin"] == "0.8-0.9", "accuracy"].item() == pytest.approx(0.6)


def test_calibrated_model_has_a_small_ece() -> None:
    """Right with probability equal to the confidence: ECE shrinks to sampling noise."""
    rng = np.random.default_rng(0)
    conf = rng.uniform(0.3, 1.0, 20000)
    right = rng.uniform(size=conf.size) < conf
    y = np.zeros(conf.size, dtype=int)
    p = _proba(conf, np.where(right, 0, 1 + rng.integers(0, 3, conf.size)))
    assert protocol.expected_calibration_error(y, p) < 0.015
    t = protocol.reliability_table(y, p)
    used = t["n"] > 0
    np.testing.assert_allclose(t["accuracy"][used], t["confidence"][used], atol=0.04)


def test_readme_table_goes_between_the_markers_and_nowhere_else(tmp_path) -> None:
    wide = pd.DataFrame({"hgb": [0.96, 0.93], "logreg": [0.95, 0.97]},
                        index=pd.Index(["in distribution", "noise SNR -5 dB"], name="condition"))
    text = protocol.readme_table(wide, "cmd")
    assert "| **worst case** | **0.930** (noise SNR -5 dB) | **0.950** (in distribution) |" in text
    readme = tmp_path / "README.md"
    readme.write_text(f"# top\n{protocol.README_BEGIN}\nold table\n{protocol.README_END}\n## after\n")
    protocol.write_readme_block(readme, text)
    doc = readme.read_text()
    assert doc.startswith("# top\n") and doc.endswith("## after\n") and "old table" not in doc
    assert doc.count(protocol.README_BEGIN) == 1 and "| noise SNR -5 dB | 0.930 | 0.970 |" in doc
    intervals = pd.DataFrame({"hgb": ["0.940-0.975", "0.900-0.955"], "logreg": ["0.930-0.968", "0.950-0.985"]},
                             index=wide.index)
    sizes = pd.Series([1000, 200], index=wide.index)
    text = protocol.readme_table(wide, "cmd", intervals, sizes)
    assert "| in distribution | 1000 | 0.960 (0.940-0.975) | 0.950 (0.930-0.968) |" in text
    assert "| **worst case** |  | **0.930** (noise SNR -5 dB) | **0.950** (in distribution) |" in text
    readme.write_text("no markers")
    with pytest.raises(SystemExit, match="needs one"):
        protocol.write_readme_block(readme, text)
    assert readme.read_text() == "no markers"  # refused, file untouched


def _population_draw(rng: np.random.Generator, n_per_class: int, confusion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A balanced test set read by a model whose row-stochastic ``confusion`` gives P(pred | true)."""
    y = np.repeat(np.arange(4), n_per_class)
    u = rng.uniform(size=y.size)[:, None]
    pred = (u > np.cumsum(confusion[y], axis=1)).sum(axis=1)
    return y, pred


# normal and unbalance swapped 6 % of the time, a light rub read severe 4 %: macro-F1 near 0.95
_CONFUSION = np.array([[0.94, 0.06, 0.0, 0.0], [0.06, 0.94, 0.0, 0.0], [0.0, 0.0, 0.96, 0.04], [0.0, 0.0, 0.0, 1.0]])


def test_macro_f1_interval_covers_the_models_population_value_as_often_as_it_says() -> None:
    """Of 300 test sets of 200 records, the 95 % interval holds the macro-F1 the same model reaches on
    400 000 records in 88-99 % of them (the percentile bootstrap runs a little
    narrow on few errors: 93 % measured over 600 sets); a perfect reading's interval is the point."""
    from sklearn.metrics import f1_score

    from rubdx.models.metrics import macro_f1_interval

    rng = np.random.default_rng(5)
    y, pred = _population_draw(rng, 100_000, _CONFUSION)
    truth = f1_score(y, pred, average="macro")
    hits = 0
    for i in range(300):
        y, pred = _population_draw(rng, 50, _CONFUSION)
        low, high = macro_f1_interval(y, pred, n_boot=500, seed=i)
        assert low <= f1_score(y, pred, average="macro") <= high
        hits += low <= truth <= high
    assert 0.88 <= hits / 300 <= 0.99
    assert macro_f1_interval(y, y) == (1.0, 1.0)


def test_macro_f1_interval_narrows_as_the_square_root_of_the_records() -> None:
    """Five times the records: the interval sqrt(5) = 2.24 times narrower (within 20 %)."""
    from rubdx.models.metrics import macro_f1_interval

    rng = np.random.default_rng(6)
    widths = {}
    for n in (50, 250):
        spans = [np.subtract(*macro_f1_interval(*_population_draw(rng, n, _CONFUSION), seed=k)[::-1])
                 for k in range(20)]
        widths[n] = float(np.mean(spans))
    assert widths[50] / widths[250] == pytest.approx(np.sqrt(5.0), rel=0.2)
    with pytest.raises(ValueError, match="equal non-empty"):
        macro_f1_interval(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="class ids"):
        macro_f1_interval(np.zeros(3), np.array([0, 1, 4]))


def test_proportion_interval_is_wilsons() -> None:
    """Wilson's interval: 85 of 100 gives 0.767-0.907 (by hand from Wilson 1927), it stays in
    [0, 1] at 0 and n successes, and it narrows as 1/sqrt(n)."""
    from rubdx.models.metrics import proportion_interval

    low, high = proportion_interval(85, 100)
    assert (low, high) == (pytest.approx(0.7672, abs=5e-4), pytest.approx(0.9069, abs=5e-4))
    assert proportion_interval(0, 20)[0] == 0.0 and proportion_interval(20, 20)[1] == 1.0
    wide, narrow = proportion_interval(426, 500), proportion_interval(4260, 5000)
    assert (wide[1] - wide[0]) / (narrow[1] - narrow[0]) == pytest.approx(np.sqrt(10.0), rel=0.02)
    with pytest.raises(ValueError, match="successes"):
        proportion_interval(5, 4)


def test_paired_difference_tells_apart_models_whose_own_intervals_overlap() -> None:
    """Model b reads 1000 records as a does but errs on 12 more: each one's own interval overlaps
    the other's, the paired interval of a - b lies above 0, holds the true difference and is narrower
    than either own interval (0.57 of it measured; independent redraws would give 1.4); the same
    predictions differ by exactly 0."""
    from sklearn.metrics import f1_score

    from rubdx.models.metrics import macro_f1_difference_interval, macro_f1_interval

    rng = np.random.default_rng(8)
    y, a = _population_draw(rng, 250, _CONFUSION)
    b = a.copy()
    right = np.flatnonzero(a == y)
    extra = rng.choice(right, 12, replace=False)
    b[extra] = (y[extra] + 1) % 4
    own_a, own_b = macro_f1_interval(y, a), macro_f1_interval(y, b)
    assert own_b[1] > own_a[0]  # the two models' own intervals overlap
    low, high = macro_f1_difference_interval(y, a, b)
    diff = f1_score(y, a, average="macro") - f1_score(y, b, average="macro")
    assert 0.0 < low <= diff <= high and high - low < 0.7 * (own_a[1] - own_a[0])
    assert macro_f1_difference_interval(y, a, a) == (0.0, 0.0)


def test_paired_to_best_marks_the_best_and_counts_who_is_level_with_it() -> None:
    """Two conditions: in the first, model b errs on 40 more of 400 records than a (told apart),
    in the second both read alike (level); a is level with the best twice, b once."""
    rng = np.random.default_rng(9)
    y, a = _population_draw(rng, 100, _CONFUSION)
    b = a.copy()
    extra = rng.choice(np.flatnonzero(a == y), 40, replace=False)
    b[extra] = (y[extra] + 1) % 4
    from sklearn.metrics import f1_score

    f1 = lambda p: f1_score(y, p, average="macro")  # noqa: E731
    wide = pd.DataFrame({"a": [f1(a), f1(a)], "b": [f1(b), f1(a)]}, index=pd.Index(["harsh", "easy"], name="condition"))
    readings = {"a": {"harsh": (y, a), "easy": (y, a)}, "b": {"harsh": (y, b), "easy": (y, a)}}
    t = protocol.paired_to_best(wide, readings)
    assert t.at["harsh", "a"] == "best" and t.at["easy", "a"] == "best"
    assert t.at["harsh", "b"].startswith(f"{f1(b) - f1(a):+.3f} (") and " to -" in t.at["harsh", "b"]
    assert t.at["easy", "b"] == "+0.000 (+0.000 to +0.000)"
    assert t.loc["**level with the best**"].tolist() == ["2 of 2", "1 of 2"]
    text = protocol.readme_table(wide, "cmd", paired=t)
    assert protocol.PAIRED_HEADING in text and "| **level with the best** | 2 of 2 | 1 of 2 |" in text


def test_saved_predictions_set_two_models_against_each_other_without_a_rerun(tmp_path) -> None:
    """Each model's readings saved per record (``predictions_frame``, as the protocol writes them)
    and compared later by ``--compare``, a real process: b errs on 40 more of 400 records than a in
    one condition (A - B positive, told apart; 40 wrong only by b), both read alike in the other;
    frames of other records are refused."""
    import subprocess
    import sys

    from sklearn.metrics import f1_score

    rng = np.random.default_rng(4)
    y, a = _population_draw(rng, 100, _CONFUSION)
    b = a.copy()
    extra = rng.choice(np.flatnonzero(a == y), 40, replace=False)
    b[extra] = (y[extra] + 1) % 4
    ids = np.array([f"r{i}" for i in range(len(y))])

    def results(read: np.ndarray) -> dict:
        p = np.eye(4)[read] * 0.7 + 0.075
        return {c: {"labels": (y, read), "records": (ids, p)} for c in ("harsh", "easy")}

    ra, rb = results(a), results(b)
    rb["easy"] = ra["easy"]
    fa, fb = protocol.predictions_frame(ra), protocol.predictions_frame(rb)
    assert len(fa) == 800 and list(fa.columns[:4]) == ["condition", "record_id", "label_id", "read_id"]
    np.testing.assert_allclose(fa[[f"p_{c}" for c in protocol.CLASSES]].sum(axis=1), 1.0)
    for name, frame in (("a", fa), ("b", fb)):
        frame.to_csv(tmp_path / f"{name}.csv", index=False)
    t = protocol.compare_predictions(pd.read_csv(tmp_path / "a.csv"), pd.read_csv(tmp_path / "b.csv"), ("a", "b"))
    diff = f1_score(y, a, average="macro") - f1_score(y, b, average="macro")
    assert t.at["harsh", "a - b"].startswith(f"{diff:+.3f} (+") and t.at["harsh", "wrong only by b"] == 40
    assert t.at["harsh", "wrong only by a"] == 0 and t.at["easy", "a - b"] == "+0.000 (+0.000 to +0.000)"
    with pytest.raises(ValueError, match="other records"):
        protocol.compare_predictions(fa, fb.assign(record_id=fb["record_id"][::-1].to_numpy()))
    with pytest.raises(ValueError, match="other records or labels"):
        protocol.compare_predictions(fa, fb.assign(label_id=(fb["label_id"] + 1) % 4))
    with pytest.raises(ValueError, match="name them apart"):
        protocol.compare_predictions(fa, fb, ("cnn1d", "cnn1d"))
    # a record `predict` refused (read -1) is wrong for both the F1 and the count
    refused = fb.assign(read_id=np.where(np.arange(len(fb)) == 0, -1, fb["read_id"]))
    row0 = fb.iloc[0]
    t2 = protocol.compare_predictions(fb, refused, ("b", "b refused"))
    cond0 = row0["condition"]
    assert t2.at[cond0, "wrong only by b refused"] == int(row0["read_id"] == row0["label_id"])
    x = fb[fb["condition"] == cond0]
    own = f1_score(x["label_id"], np.where(np.arange(len(x)) == 0, -1, x["read_id"]), labels=range(4), average="macro")
    assert t2.at[cond0, "b refused"] == round(own, 3)
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "evaluation_protocol.py"
    res = subprocess.run([sys.executable, str(script), "--compare", str(tmp_path / "a.csv"), str(tmp_path / "b.csv")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "| harsh | 400 |" in res.stdout and "| 40 |" in res.stdout
    (tmp_path / "run2").mkdir()  # the same model name from two runs: named by their folders
    fb.to_csv(tmp_path / "run2" / "a.csv", index=False)
    res = subprocess.run([sys.executable, str(script), "--compare", str(tmp_path / "a.csv"),
                          str(tmp_path / "run2" / "a.csv")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{tmp_path / 'a'} - {tmp_path / 'run2' / 'a'}" in res.stdout


def test_a_refused_record_is_a_miss_of_its_class_in_the_interval_too() -> None:
    """A read of -1 (no label) costs its true class's recall and no other class's precision, as
    sklearn's f1_score with labels=0..3: the bootstrap's replicates centre on that value, and a
    refusal counts against a model where reading it as class 0 would have been right."""
    from sklearn.metrics import f1_score

    from rubdx.models.metrics import macro_f1_interval

    rng = np.random.default_rng(2)
    y, read = _population_draw(rng, 100, _CONFUSION)
    refused = read.copy()
    refused[np.flatnonzero(y == 0)[:20]] = -1
    want = f1_score(y, refused, labels=range(4), average="macro")
    low, high = macro_f1_interval(y, refused)
    assert low < want < high and high - low < 0.15
    as_normal = np.where(refused < 0, 0, refused)
    assert f1_score(y, as_normal, labels=range(4), average="macro") > want + 0.02
    with pytest.raises(ValueError, match="no label"):
        macro_f1_interval(y, refused - 1)


def test_the_cnn_trains_on_one_thread_unless_the_command_says_otherwise() -> None:
    """The table reproduces across machines: a torch model's sums depend on the thread count."""
    from rubdx.commands.cli import compose

    assert compose("train", ["model=cnn1d"])["model"]["kind"] == "torch"
    assert protocol._overrides_for("cnn1d", ["seed=1", "hgb:model.params.max_iter=9"], "torch") == [
        "seed=1", "model.threads=1"]
    assert protocol._overrides_for("cnn1d", ["cnn1d:model.threads=2"], "torch") == ["model.threads=2"]
    assert protocol._overrides_for("hgb", ["hgb:model.params.max_iter=9"], "sklearn") == ["model.params.max_iter=9"]
