"""``rubdx report``: figures and the HTML page for a DATASET record and for a recording file."""
from __future__ import annotations

import base64
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io.wavfile
from matplotlib.lines import Line2D

import rubdx.commands.cli
from rubdx.commands.generate import generate
from rubdx.commands.report import ReportInput, load_input, report, resimulate
from rubdx.dataset import Dataset
from rubdx.errors import ConfigError, UsageError
from rubdx.report.figures import FigureSettings, marker_frequencies, plot_cepstrum, plot_spectrum
from rubdx.report.page import DYNAMICS_FILE, FIGURE_FILES, render_html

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


def _references(page: str) -> list[str]:
    """Every src= / href= / url(...) target of an HTML page."""
    return re.findall(r'(?:src|href)\s*=\s*["\']?([^"\'\s>]+)', page) + re.findall(r"url\(([^)]*)\)", page)


def _embedded_figures(index: Path) -> list[str]:
    """The figures ``index`` embeds, by name; fails on any reference to another file, and checks
    that each embedded PNG is the file written beside the page."""
    page = index.read_text()
    refs = _references(page)
    assert refs and all(r.startswith("data:image/png;base64,") for r in refs), [r[:40] for r in refs]
    names = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)" alt="([^"]+)"', page)
    assert len(names) == len(refs)
    for data, name in names:
        assert base64.b64decode(data) == (index.parent / name).read_bytes(), name
    return [name for _, name in names]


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


def test_figure_settings_refuse_bad_values_with_a_config_error() -> None:
    assert FigureSettings.from_config({"dpi": 120, "speed_search_hz": [10, 40]}).speed_search_hz == (10.0, 40.0)
    for bad, key in (({"dpi": 0}, "figures.dpi"), ({"rahmonics": 1.5}, "figures.rahmonics"),
                     ({"speed_search_hz": [40, 10]}, "figures.speed_search_hz"), ({"colour": 1}, "unknown"),
                     ({"spectrogram_overlap": 1.0}, "figures.spectrogram_overlap")):
        with pytest.raises(ConfigError, match=key):
            FigureSettings.from_config(bad)


def test_the_page_embeds_its_figures_and_links_no_file() -> None:
    """index.html stands alone (issue 16): figures as data URIs, nothing fetched from disk."""
    pngs = [(name, PNG_MAGIC + bytes([i]) * 10) for i, name in enumerate(FIGURE_FILES)]
    page = render_html('a <b>"title"</b>', [("speed (Hz)", "35 (given)")], ["a note"], pngs, {"seed": 3})
    refs = _references(page)
    assert len(refs) == len(FIGURE_FILES) and all(r.startswith("data:image/png;base64,") for r in refs)
    assert [base64.b64decode(r.split(",", 1)[1]) for r in refs] == [png for _, png in pngs]
    assert "<b>" not in page and "&lt;b&gt;" in page and "<th>seed</th><td>3</td>" in page


def _pulse_train(fs: float, f_r: float, n_blades: int, seconds: float) -> np.ndarray:
    """A shaft line at f_r and an impact every blade pass, amplitude-modulated once per revolution."""
    t = np.arange(int(fs * seconds)) / fs
    x = 0.5 * np.sin(2 * np.pi * f_r * t)
    passes = np.arange(0, t[-1], 1 / (n_blades * f_r))
    for tp in passes:
        i = int(tp * fs)
        x[i: i + 8] += (1 + np.cos(2 * np.pi * f_r * tp)) * np.exp(-np.arange(min(8, x.size - i)) / 2)
    return x + 0.01 * np.random.default_rng(0).standard_normal(x.size)


def test_report_on_a_csv_recording_with_a_metadata_row(tmp_path: Path) -> None:
    """fs_hz, speed, blades and scale from the meta= row (the reading rule ``rubdx predict`` uses,
    ``rubdx.models.predict.resolve_meta``); the page, moved alone, still shows every figure."""
    fs, f_r, n_blades = 5000.0, 30.0, 7
    x = _pulse_train(fs, f_r, n_blades, 0.5)
    rec = tmp_path / "rec.csv"
    rec.write_text("acc\n" + "\n".join(f"{v * 100:.6f}" for v in x) + "\n")  # raw units: m/s^2 * 100
    meta = tmp_path / "meta.csv"
    meta.write_text(f"file,fs_hz,speed_rpm,n_blades,scale\nrec.csv,{fs},{f_r * 60},{n_blades},0.01\n")
    out = tmp_path / "rep"
    index = report(_report_cfg(f"input={rec}", f"meta={meta}", f"out={out}", "speed_hz=99", "n_blades=3"))
    assert _embedded_figures(index) == list(FIGURE_FILES)
    page = index.read_text()
    assert "<th>speed (Hz)</th><td>30 (metadata CSV)</td>" in page and "<th>blades</th><td>7</td>" in page
    rms = float(re.search(r"<th>RMS \(m/s²\)</th><td>([0-9.e+-]+)</td>", page).group(1))
    assert rms == pytest.approx(np.sqrt(np.mean((x - x.mean()) ** 2)), rel=1e-5)  # scale 0.01 applied
    alone = tmp_path / "elsewhere" / "index.html"
    alone.parent.mkdir()
    shutil.copy(index, alone)
    assert all(r.startswith("data:") for r in _references(alone.read_text()))
    with pytest.raises(UsageError, match="no row for"):
        report(_report_cfg(f"input={tmp_path / 'meta.csv'}", f"meta={meta}", f"out={out}"))
    with pytest.raises(ConfigError, match="fs_hz"):
        load_input({"input": str(rec), "fs_hz": -1})


# --- a DATASET record -------------------------------------------------------------------------------

def test_report_on_a_dataset_record(tiny_dataset: Path, tmp_path: Path) -> None:
    data = Dataset(tiny_dataset)
    row = data.records.iloc[2]
    out = tmp_path / "rep"
    index = report(_report_cfg(f"input={tiny_dataset}", f"record={row['record_id']}", f"out={out}"))
    assert index == out / "index.html"
    for name in (*FIGURE_FILES, DYNAMICS_FILE):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    assert _embedded_figures(index) == [*FIGURE_FILES, DYNAMICS_FILE]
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
    assert _embedded_figures(index) == list(FIGURE_FILES)  # no dynamics for a recording
    page = index.read_text()
    assert "ESTIMATED" in page and "(estimated)" in page
    assert "estimate_record_speed" in page and "figures.speed_search_hz" in page  # the one rule, no model
    assert "the file&#x27;s own (header or time column)" in page  # fs came from the WAV header
    speed = float(re.search(r"<th>speed \(Hz\)</th><td>([0-9.]+) \(estimated\)", page).group(1))
    assert speed == pytest.approx(row["speed_hz"], rel=0.02)
    # a given speed the signal disagrees with is noted; the right one is not
    for given, noted in ((row["speed_hz"] * 0.7, True), (row["speed_hz"], False)):
        proc = _run_cli(f"input={wav}", f"out={out}", f"scale={peak * 32768 / 32000}", f"speed_hz={given}",
                        f"hydra.run.dir={tmp_path / 'hydra'}", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        said = re.search(r"differ by (\d+)%", index.read_text())
        assert (said is not None) == noted
        if noted:  # 1 / 0.7 - 1 = 43 %, the estimate within 2 % of the truth (above)
            assert 40 <= int(said.group(1)) <= 46


def test_cli_refuses_bad_input_with_exit_code_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("acc\n")
    proc = _run_cli(f"input={bad}", f"out={tmp_path / 'o'}", "fs_hz=1000", f"hydra.run.dir={tmp_path / 'h'}",
                    cwd=tmp_path)
    assert proc.returncode == 2
    assert "bad.csv" in proc.stderr and "header line only" in proc.stderr
    assert not (tmp_path / "o" / "index.html").exists()
    (tmp_path / "afile").write_text("not a folder")
    with pytest.raises(UsageError, match="afile is a file, not a folder"):  # before any figure is drawn
        report(_report_cfg(f"input={bad}", f"out={tmp_path / 'afile' / 'r'}", "fs_hz=1000"))


def test_report_with_a_model_shows_its_prediction(train_dataset: Path, logreg_model, tmp_path: Path) -> None:
    from rubdx.dataset import Dataset

    uri, store = logreg_model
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
    assert "the model&#x27;s training domain" in page  # the comparison estimate searched the model's range
    bad = _run_cli(f"input={train_dataset}", "model=runs:/0123456789abcdef/model", f"tracking_uri={store}",
                   f"out={tmp_path / 'bad'}", f"hydra.run.dir={tmp_path / 'h2'}", cwd=tmp_path)
    assert bad.returncode == 2 and "cannot be found" in bad.stderr
    assert not (tmp_path / "bad").exists()
    # a recording predict refuses as too short (0.05 s: 1.75 revolutions at 35 Hz, fewer than 8) is
    # not classified here either: the page is written, the reason in its notes, and the exit code
    # is predict's for a file that failed
    short = tmp_path / "short.npy"
    np.save(short, Dataset(train_dataset).signal(rec["record_id"])[:1024].astype(np.float64))
    proc = _run_cli(f"input={short}", f"fs_hz={rec['fs_hz']}", "speed_hz=35", f"model={uri}", f"tracking_uri={store}",
                    f"out={tmp_path / 'short'}", f"hydra.run.dir={tmp_path / 'h3'}", cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr
    page = (tmp_path / "short" / "index.html").read_text()
    assert "could not classify this signal" in page and "1.8 shaft revolutions" in page and "needs 8" in page
    assert "could not classify this signal" in proc.stderr and "1.8 shaft revolutions" in proc.stderr  # and says so
    assert "<th>predicted class</th><td>none (see notes)</td>" in page
    # a clipped recording is flagged on the page as predict flags its row
    x = Dataset(train_dataset).signal(rec["record_id"]).astype(np.float64)
    top = 0.5 * np.abs(x).max()
    np.save(tmp_path / "clipped.npy", np.clip(x, -top, top))
    proc = _run_cli(f"input={tmp_path / 'clipped.npy'}", f"fs_hz={rec['fs_hz']}", f"speed_hz={rec['speed_hz']}",
                    f"model={uri}", f"tracking_uri={store}", f"out={tmp_path / 'clipped'}",
                    f"hydra.run.dir={tmp_path / 'h4'}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "clipped" / "index.html").read_text()
    assert f"clipped: {int((np.abs(x) >= top).sum())} of its {x.size} samples" in page
