"""The evaluation protocol's calibration figures and README table (benchmarks/evaluation_protocol.py)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

_spec = importlib.util.spec_from_file_location(
    "evaluation_protocol", Path(__file__).resolve().parents[1] / "benchmarks" / "evaluation_protocol.py")
protocol = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(protocol)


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
    readme.write_text("no markers")
    with pytest.raises(SystemExit, match="needs one"):
        protocol.write_readme_block(readme, text)
    assert readme.read_text() == "no markers"  # refused, file untouched
