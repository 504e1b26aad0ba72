"""``rubdx report``: figures and the HTML page for a DATASET record and for a recording file."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io.wavfile
from matplotlib.lines import Line2D

import rubdx.commands.cli
from rubdx.errors import UsageError
from rubdx.commands.generate import generate
from rubdx.dataset import Dataset
from rubdx.commands.report import (DYNAMICS_FILE, FIGURE_FILES, FigureSettings, ReportInput,
                          load_input, marker_frequencies, plot_cepstrum, plot_spectrum, report,
                          resimulate)

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ds") / "tiny"
    cfg = rubdx.commands.cli.compose("generate", [f"out={out}", "n_per_class=1", "duration_s=0.25", "records_per_part=4"])
    generate(cfg, log=lambda _: None)
    return out


def _report_cfg(*overrides: str) -> dict:
    return rubdx.commands.cli.compose("report", list(overrides))


def _referenced_files(index: Path) -> list[str]:
    return re.findall(r'(?:src|href)="([^"]+)"', index.read_text())


# --- marker frequencies -----------------------------------------------------------------------------

def test_marker_frequencies_follow_speed_and_blade_count() -> None:
    m = marker_frequencies(35.0, 12, max_hz=1000.0, bpf_harmonics=3, sideband_orders=3)
    assert m.bpf_hz == pytest.approx(420.0)
    assert dict(m.shaft) == pytest.approx({"0.5X": 17.5, "1X": 35.0, "2X": 70.0, "3X": 105.0})
    assert dict(m.bpf) == pytest.approx({"BPF": 420.0, "2BPF": 840.0})  # 3 BPF = 1260 Hz > max_hz
    sb = dict(m.sidebands)
    assert sb["BPF-1X"] == pytest.approx(385.0) and sb["BPF+3X"] == pytest.approx(525.0)
    assert sb["2BPF+3X"] == pytest.approx(945.0) and sb["2BPF-2X"] == pytest.approx(770.0)
    assert all(f <= 1000.0 for f in m.all_hz())
    assert len(m.sidebands) == 2 * 6  # 3BPF's sidebands (1155-1365 Hz) lie beyond max_hz
    other = marker_frequencies(20.0, 7, max_hz=1000.0)
    assert other.bpf_hz == pytest.approx(140.0) and dict(other.bpf)["2BPF"] == pytest.approx(280.0)


def _vertical_lines(ax) -> list[float]:
    xs = []
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        if isinstance(line, Line2D) and x.size == 2 and x[0] == x[1]:
            xs.append(float(x[0]))
    return xs


def test_spectrum_figure_draws_lines_at_the_marker_frequencies() -> None:
    fs, f_r, n_blades = 8192.0, 31.0, 9
    rng = np.random.default_rng(5)
    x = np.sin(2 * np.pi * f_r * np.arange(8192) / fs) + 0.01 * rng.standard_normal(8192)
    settings = FigureSettings(spectrum_max_hz=2000.0)
    fig, markers = plot_spectrum(x, fs, f_r, n_blades, settings)
    expected = marker_frequencies(f_r, n_blades, 2000.0, settings.bpf_harmonics, settings.sideband_orders)
    assert markers == expected
    axes = fig.axes
    overview, harmonics, low, zoom = axes[:4]
    assert sorted(_vertical_lines(overview)) == pytest.approx(sorted(f for _, f in expected.bpf))
    drawn = _vertical_lines(harmonics)
    for f in expected.all_hz():
        assert min(abs(np.array(drawn) - f)) < 1e-9, f"no marker line at {f} Hz"
    assert sorted(_vertical_lines(low)) == pytest.approx([0.5 * f_r, f_r, 2 * f_r, 3 * f_r])
    bpf = n_blades * f_r
    assert sorted(_vertical_lines(zoom)) == pytest.approx(sorted([bpf] + [bpf + s * k * f_r for k in (1, 2, 3)
                                                                          for s in (-1, 1)]))


def test_cepstrum_marks_the_rahmonics_of_the_shaft_period() -> None:
    rng = np.random.default_rng(2)
    x = rng.standard_normal(4096)
    fig, rahmonics = plot_cepstrum(x, 4096.0, 25.0, 12, FigureSettings(rahmonics=4, cepstrum_revolutions=5))
    assert rahmonics == pytest.approx([0.04, 0.08, 0.12, 0.16])
    drawn_ms = _vertical_lines(fig.axes[0])
    for r in rahmonics:
        assert min(abs(np.array(drawn_ms) - r * 1e3)) < 1e-9


# --- a DATASET record -------------------------------------------------------------------------------

def test_report_on_a_dataset_record(tiny_dataset: Path, tmp_path: Path) -> None:
    data = Dataset(tiny_dataset)
    row = data.records.iloc[2]
    out = tmp_path / "rep"
    index = report(_report_cfg(f"input={tiny_dataset}", f"record={row['record_id']}", f"out={out}"))
    assert index == out / "index.html"
    for name in (*FIGURE_FILES, DYNAMICS_FILE):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    refs = _referenced_files(index)
    assert sorted(refs) == sorted([*FIGURE_FILES, DYNAMICS_FILE])
    assert all((out / r).is_file() for r in refs)  # the page references only files that exist
    page = index.read_text()
    assert row["record_id"] in page and row["label"] in page
    assert f"{row['contact_fraction']:.6g}" in page
    assert "dataset record" in page  # the speed is the row's, not estimated
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_report_takes_the_first_record_and_refuses_unknown_ones(tiny_dataset: Path, tmp_path: Path) -> None:
    inp = load_input({"input": str(tiny_dataset)})
    first = Dataset(tiny_dataset).records.iloc[0]
    assert f"record {first['record_id']}" in inp.title
    assert inp.speed_hz == first["speed_hz"] and inp.n_blades == first["n_blades"]
    with pytest.raises(UsageError, match="no such record"):
        load_input({"input": str(tiny_dataset), "record": "nope"})
    with pytest.raises(UsageError, match="meta="):
        load_input({"input": str(tiny_dataset), "meta": str(tmp_path / "m.csv")})


def test_resimulation_reproduces_the_stored_signal(tiny_dataset: Path) -> None:
    """The records.parquet row + manifest config rebuild the record exactly (so the orbit drawn is
    the orbit that made the signal)."""
    data = Dataset(tiny_dataset)
    for _, row in data.records.iterrows():
        inp = ReportInput(samples=data.signal(row["record_id"]), fs_hz=float(row["fs_hz"]), fs_source="dataset",
                          n_blades=int(row["n_blades"]), speed_hz=float(row["speed_hz"]), speed_source="",
                          title="", table=[], parameters=row.to_dict(), dataset=data)
        res = resimulate(inp)
        np.testing.assert_allclose(res.acceleration_m_s2[0], inp.samples, rtol=0, atol=1e-6 * np.abs(inp.samples).max())
        assert res.contact_fraction[0] == pytest.approx(row["contact_fraction"])
        assert res.displacement_m.shape == (1, 2, inp.samples.size)


# --- a recording file through the real command line -----------------------------------------------

def _run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rubdx", "report", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_report_on_a_wav_recording_via_the_cli(tiny_dataset: Path, tmp_path: Path) -> None:
    data = Dataset(tiny_dataset)
    row = data.records.iloc[3]  # severe rub: a dense sideband family to estimate the speed from
    x = data.signal(row["record_id"]).astype(np.float64)
    peak = float(np.abs(x).max())
    wav = tmp_path / "casing.wav"
    scipy.io.wavfile.write(wav, int(data.fs_hz), np.round(x / peak * 32000).astype(np.int16))
    out = tmp_path / "wavrep"
    proc = _run_cli(f"input={wav}", f"out={out}", f"scale={peak * 32768 / 32000}",
                    f"hydra.run.dir={tmp_path / 'hydra'}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    index = out / "index.html"
    assert proc.stdout.strip().splitlines()[-1] == str(index)
    refs = _referenced_files(index)
    assert sorted(refs) == sorted(FIGURE_FILES)  # no dynamics for a recording
    assert all((out / r).is_file() for r in refs)
    page = index.read_text()
    assert "ESTIMATED" in page and "(estimated)" in page
    assert "the file&#x27;s header" in page  # fs came from the WAV header
    speed = float(re.search(r"<th>speed \(Hz\)</th><td>([0-9.]+) \(estimated\)", page).group(1))
    assert speed == pytest.approx(row["speed_hz"], rel=0.02)


def test_cli_refuses_bad_input_with_exit_code_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("acc\n")
    proc = _run_cli(f"input={bad}", f"out={tmp_path / 'o'}", "fs_hz=1000", f"hydra.run.dir={tmp_path / 'h'}",
                    cwd=tmp_path)
    assert proc.returncode == 2
    assert "bad.csv" in proc.stderr and "header line only" in proc.stderr
    assert not (tmp_path / "o" / "index.html").exists()


def test_report_with_a_model_shows_its_prediction(train_dataset: Path, tmp_path: Path) -> None:
    from rubdx.commands.train import train
    from rubdx.commands.cli import compose
    from rubdx.dataset import Dataset

    store = f"sqlite:///{tmp_path / 'mlflow.db'}"
    uri = train(compose("train", [f"data={train_dataset}", "model=logreg", f"tracking_uri={store}"]))
    rec = Dataset(train_dataset).records.iloc[0]
    out = tmp_path / "with_model"
    proc = _run_cli(f"input={train_dataset}", f"record={rec['record_id']}", f"model={uri}", f"tracking_uri={store}",
                    f"out={out}", f"hydra.run.dir={tmp_path / 'h'}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    page = (out / "index.html").read_text()
    label = re.search(r"<th>predicted class</th><td>([a-z_]+) ", page).group(1)
    probs = [float(v) for v in re.findall(r"<th>p\((?:normal|unbalance|light_rub|severe_rub)\)</th><td>([0-9.]+)</td>", page)]
    assert label in ("normal", "unbalance", "light_rub", "severe_rub") and len(probs) == 4
    assert sum(probs) == pytest.approx(1.0, abs=1e-3)
    bad = _run_cli(f"input={train_dataset}", "model=runs:/0123456789abcdef/model", f"tracking_uri={store}",
                   f"out={tmp_path / 'bad'}", f"hydra.run.dir={tmp_path / 'h2'}", cwd=tmp_path)
    assert bad.returncode == 2 and "cannot be found" in bad.stderr
    assert not (tmp_path / "bad").exists()
