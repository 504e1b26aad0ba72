"""Recording readers (docs/contract.md, "Recorded signals"): every format written by its own library
reads back to the same samples and sampling rate; every bad input is refused naming the file."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.io
import scipy.io.wavfile

from rubdx.errors import RecordingError
from rubdx.models.predict import Defaults, resolve_meta
from rubdx.recordings import (NAMED_UNITS, meta_for, named_unit, read_meta_recording,
                              read_metadata, read_recording)

FS = 5000.0


@pytest.fixture(scope="module")
def signal() -> np.ndarray:
    rng = np.random.default_rng(11)
    t = np.arange(2000) / FS
    return np.sin(2 * np.pi * 35.0 * t) + 0.1 * rng.standard_normal(t.size)


# --- every format reads back ----------------------------------------------------------------------

def test_csv_single_column_with_header(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "a.csv"
    pd.DataFrame({"acc_m_s2": signal}).to_csv(path, index=False)
    rec = read_recording(path, fs_hz=FS)
    np.testing.assert_allclose(rec.samples, signal, rtol=1e-12)
    assert rec.fs_hz == FS and rec.fs_source == "given" and rec.path == path


def test_csv_named_column_and_scale(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "b.csv"
    pd.DataFrame({"time_s": np.arange(signal.size) / FS, "acc_v": signal}).to_csv(path, index=False)
    rec = read_recording(path, channel="acc_v", scale=9.80665)
    np.testing.assert_allclose(rec.samples, 9.80665 * signal, rtol=1e-12)
    assert rec.channel == "acc_v"
    # the time column is no signal: the other is read, at the time column's rate
    rec = read_recording(path)
    assert rec.channel == "acc_v" and rec.fs_hz == pytest.approx(FS, rel=1e-9) and rec.fs_source == "file"
    pd.DataFrame({"a": signal, "b": signal}).to_csv(path, index=False)
    with pytest.raises(RecordingError, match="channel="):  # two numeric signal columns: which one?
        read_recording(path)


def test_decimal_commas_between_semicolons_or_tabs_are_read_and_a_comma_csv_keeps_its_delimiter(
        tmp_path: Path, signal: np.ndarray) -> None:
    """A European export (``Zeit [ms];Beschleunigung [g]``, ``0,039;-1,25E-02``, Windows-1252) reads
    the same numbers as its decimal-point twin, its time column's rate too; a tab-separated one without
    a header as well; a comma CSV of whole numbers keeps the comma as its delimiter."""
    t_ms = 1e3 * np.arange(signal.size) / FS
    lines = ["Zeit [ms];Beschleunigung [g]"] + [f"{a:.4f};{b:.6E}".replace(".", ",") for a, b in zip(t_ms, signal)]
    (tmp_path / "eu.csv").write_bytes(("\r\n".join(lines) + "\r\n").encode("cp1252"))
    rec = read_recording(tmp_path / "eu.csv")
    np.testing.assert_allclose(rec.samples, signal, rtol=1e-6, atol=1e-12)  # 6 decimals of the exponent form
    assert rec.channel == "Beschleunigung [g]" and rec.fs_hz == pytest.approx(FS) and rec.fs_source == "file"
    assert named_unit(rec.channel) == "g"
    (tmp_path / "eu.txt").write_text("\n".join(f"{i}\t{b:.8f}".replace(".", ",") for i, b in enumerate(signal)))
    np.testing.assert_allclose(read_recording(tmp_path / "eu.txt", channel="1").samples, signal, atol=5e-9)
    (tmp_path / "counts.csv").write_text("\n".join(f"{i},{int(round(1000 * b))}" for i, b in enumerate(signal)))
    counts = read_recording(tmp_path / "counts.csv", channel="1").samples  # two columns, not decimals
    np.testing.assert_array_equal(counts, np.round(1000 * signal))
    with pytest.raises(RecordingError, match=r"channel= \(or is a decimal comma, 0,25, read as the delimiter here\?"):
        read_recording(tmp_path / "counts.csv")
    cases = {  # each beside its decimal-point twin, which reads the same numbers
        "trailing.csv": [f"{a:.4f};{b:.6f};" for a, b in zip(t_ms, signal)],  # a separator ending every line
        "status.csv": ["t [ms];acc;state"] + [f"{a:.4f};{b:.6f};OK" for a, b in zip(t_ms, signal)],  # a text column
        "clock.csv": ["clock;acc"] + [f"10:00:{a / 1e3:06.3f};{b:.6f}" for a, b in zip(t_ms, signal)],
        "zeros.csv": ["0;0"] + [f"{a:.4f};{b:.6f}" for a, b in zip(t_ms[1:], signal[1:])],  # a first row of whole numbers
    }
    for name, rows in cases.items():
        (tmp_path / name).write_text("\n".join(row.replace(".", ",") for row in rows) + "\n")
        (tmp_path / f"twin_{name}").write_text("\n".join(rows) + "\n")
        channel = "1" if name in ("trailing.csv", "zeros.csv") else "acc"
        want = read_recording(tmp_path / f"twin_{name}", channel=channel, fs_hz=FS).samples
        np.testing.assert_array_equal(read_recording(tmp_path / name, channel=channel, fs_hz=FS).samples, want)
    # thousands groupings alone (ADC counts 20,628) are not decimals: refused as before, never read 1000x small
    (tmp_path / "grouped.txt").write_text("Sample\tCounts\n" + "\n".join(f"{i}\t{20000 + i:,}" for i in range(100)))
    with pytest.raises(RecordingError, match="1,234 alone reads as a thousands grouping"):
        read_recording(tmp_path / "grouped.txt", channel="Counts")
    (tmp_path / "one.csv").write_text("Beschleunigung [g]\n0\n" + "\n".join(f"{b:.6f}".replace(".", ",")
                                                                         for b in signal[1:]) + "\n")
    one = read_recording(tmp_path / "one.csv", fs_hz=FS)  # one column under its header: the usual one-channel export
    np.testing.assert_allclose(one.samples[1:], signal[1:], atol=5e-7)
    assert one.samples[0] == 0.0 and one.channel == "Beschleunigung [g]" and one.unit == "g"
    (tmp_path / "one_bare.csv").write_text("\n".join(f"{b:.6f}".replace(".", ",") for b in signal) + "\n")
    with pytest.raises(RecordingError, match="decimal comma"):  # no header: 0,25 may be two whole numbers
        read_recording(tmp_path / "one_bare.csv", fs_hz=FS)
    mixed = lines[:3] + ["0,078;1.5"] + lines[3:]  # a point beside the commas: not read as decimals, refused
    (tmp_path / "mixed.csv").write_text("\n".join(mixed))
    with pytest.raises(RecordingError, match="decimal commas"):
        read_recording(tmp_path / "mixed.csv")
    meta = tmp_path / "meta.csv"
    meta.write_text("file;fs_hz;speed_hz;scale\neu.csv;5000;35,5;9,80665\n")
    row = meta_for(read_metadata(meta), tmp_path / "eu.csv")
    assert row.speed_hz == pytest.approx(35.5) and row.scale == pytest.approx(9.80665) and row.fs_hz == 5000.0


def test_a_daq_exports_preamble_and_units_line_are_read_past(tmp_path: Path, signal: np.ndarray) -> None:
    """A LabVIEW-style preamble (``***End_of_Header***``) before the names, and a catman-style line of
    units under them, in a European ; export: the signal, its rate from the time column and its unit
    (g, flagged as another unit) read as from a one-line header; a file whose data rows break early is
    not cut (a row of numbers is never dropped) and is refused naming the line."""
    t_s = np.arange(signal.size) / FS
    rows = [f"{a:.6f};{b:.6f}".replace(".", ",") for a, b in zip(t_s, signal)]
    preamble = ["LabVIEW Measurement", "Writer_Version;2", "Operator;A. Chen", "Date;2026/12/25", "***End_of_Header***", ""]
    (tmp_path / "daq.csv").write_text("\n".join(preamble + ["Time;Accel X", "s;g"] + rows) + "\n")
    rec = read_recording(tmp_path / "daq.csv")
    np.testing.assert_allclose(rec.samples, signal, atol=5e-7)
    assert rec.channel == "Accel X [g]" and named_unit(rec.channel) == "g"
    assert rec.fs_hz == pytest.approx(FS) and rec.fs_source == "file"
    (tmp_path / "names.csv").write_text("\n".join(preamble + ["Time;Accel X"] + rows) + "\n")  # no units line
    assert read_recording(tmp_path / "names.csv").channel == "Accel X"
    broken = preamble + ["Time;Accel X"] + rows[:5] + ["5;"] + rows[5:]  # a row of numbers cut short
    (tmp_path / "broken.csv").write_text("\n".join(broken) + "\n")
    with pytest.raises(RecordingError, match="broken.csv"):
        read_recording(tmp_path / "broken.csv")


@pytest.mark.parametrize("head,sep,channel,unit", [
    (["Time;Accel"] + ["s;g"], ";", "Accel [g]", "g"),  # names over units, nothing before them
    (["Operator;A. Chen", "Time;Accel X"], ";", "Accel X", None),  # a key;value line over the names: no units line
    (["Title", "Time;Accel", "[s];[m/s^2]"], ";", "Accel [m/s^2]", "m/s2"),  # units in brackets
    (["Title", "Time;Accel", "s;g;"], ";", "Accel [g]", "g"),  # a units line ending in a separator
    (["Recording 3", "accel [g]"], None, "accel [g]", "g"),  # one column under a title line
    (["Recording 3", "Time Accel_X", "s g"], " ", "Accel_X [g]", "g"),  # whitespace separated
])
def test_a_names_and_units_header_under_a_title_reads_its_channel_and_unit(tmp_path: Path, signal: np.ndarray,
                                                                          head, sep, channel, unit) -> None:
    t = np.arange(signal.size) / FS
    rows = [f"{b:.6f}" if sep is None else f"{a:.6f}{sep}{b:.6f}" for a, b in zip(t, signal)]
    (tmp_path / "r.txt").write_text("\n".join(head + rows) + "\n")
    rec = read_recording(tmp_path / "r.txt", fs_hz=None if sep else FS)
    np.testing.assert_allclose(rec.samples, signal, atol=5e-7)
    assert rec.channel == channel and rec.unit == unit
    if sep is not None:  # the time column gives the rate, named Time with or without its unit
        assert rec.fs_hz == pytest.approx(FS) and rec.fs_source == "file"


def test_a_file_the_plain_reading_reads_is_read_as_before(tmp_path: Path, signal: np.ndarray) -> None:
    """Rows with a text or empty cell at the top (an event marker, a late channel) are data, read as
    before: the preamble rule is only tried where the plain reading fails."""
    t = np.arange(signal.size) / FS
    event = pd.DataFrame({"time_s": t, "acc": signal, "event": ["trigger"] + [""] * (signal.size - 1)})
    event.to_csv(tmp_path / "event.csv", index=False)
    rec = read_recording(tmp_path / "event.csv", channel="acc")
    np.testing.assert_array_equal(rec.samples, signal)
    assert rec.fs_hz == pytest.approx(FS)
    late = pd.DataFrame({"time_s": t, "vel": [np.nan, np.nan] + list(signal[2:]), "acc": signal})
    late.to_csv(tmp_path / "late.csv", index=False)
    np.testing.assert_allclose(read_recording(tmp_path / "late.csv", channel="acc").samples, signal)


def test_a_time_column_that_gives_no_rate_says_why(tmp_path: Path, signal: np.ndarray) -> None:
    """Times rounded to 0.1 ms at 25.6 kHz (repeated), a gap, and ms under a name in s (a 5 Hz rate): no
    rate, and the recording says why, for the no-rate refusal; a given fs_hz still reads them."""
    t = np.arange(signal.size) / 25600.0
    pd.DataFrame({"time [s]": np.round(t, 4), "acc": signal}).to_csv(tmp_path / "coarse.csv", index=False)
    rec = read_recording(tmp_path / "coarse.csv")
    assert rec.fs_hz is None and "its time column 'time [s]' gives no sampling rate: its times repeat" in rec.fs_note
    jump = np.arange(signal.size) / FS
    jump[100:] += 0.01  # 50 samples lost
    pd.DataFrame({"time [s]": jump, "acc": signal}).to_csv(tmp_path / "gap.csv", index=False)
    assert "its steps are uneven: 0.0102 against a median of 0.0002 at row 100" in read_recording(tmp_path / "gap.csv").fs_note
    pd.DataFrame({"time [s]": 1e3 * np.arange(signal.size) / FS, "acc": signal}).to_csv(tmp_path / "ms.csv", index=False)
    rec = read_recording(tmp_path / "ms.csv")
    assert rec.fs_hz is None and "steps at 5 Hz, outside 100-1e+07 Hz" in rec.fs_note and "time [ms]" in rec.fs_note
    given = read_recording(tmp_path / "ms.csv", fs_hz=FS)
    assert given.fs_hz == FS and given.fs_note == ""
    pd.DataFrame({"time [s]": np.arange(signal.size) / FS, "acc": signal}).to_csv(tmp_path / "ok.csv", index=False)
    assert read_recording(tmp_path / "ok.csv").fs_note == ""


def test_a_time_column_gives_the_rate_and_refuses_another(tmp_path: Path, signal: np.ndarray) -> None:
    """A CSV or Parquet time column, evenly stepped (printed rounding allowed), gives fs_hz; a given
    fs_hz it contradicts is refused naming both; an uneven one (a gap) gives none."""
    t = np.arange(signal.size) / 25600.0
    pd.DataFrame({"Time (ms)": np.round(1e3 * t, 3), "acc": signal}).to_csv(tmp_path / "ms.csv", sep=";", index=False)
    rec = read_recording(tmp_path / "ms.csv")  # steps of 0.039 / 0.040 ms, the span exact to 1e-6
    assert rec.fs_hz == pytest.approx(25600.0, rel=1e-4) and rec.fs_source == "file"
    with pytest.raises(RecordingError, match=r"fs_hz=20480 given, but its time column \(in s unless .*\) steps at 25600 Hz"):
        read_recording(tmp_path / "ms.csv", fs_hz=20480.0)
    pd.DataFrame({"t": t, "acc": signal}).to_parquet(tmp_path / "t.parquet")
    assert read_recording(tmp_path / "t.parquet").fs_hz == pytest.approx(25600.0, rel=1e-9)
    gap = t.copy()
    gap[100:] += 0.01  # 256 samples lost
    pd.DataFrame({"time_s": gap, "acc": signal}).to_csv(tmp_path / "gap.csv", index=False)
    rec = read_recording(tmp_path / "gap.csv")
    assert rec.fs_hz is None and rec.channel == "acc"
    assert read_recording(tmp_path / "gap.csv", fs_hz=FS).fs_source == "given"

    # printed to the microsecond, the span's rounding is no rate of its own: whole Hz, and a given
    # fs_hz that agrees is the rate
    (tmp_path / "us.csv").write_text("time,acc\n" + "".join(f"{a:.6f},{b!r}\n" for a, b in zip(t, signal.tolist())))
    assert read_recording(tmp_path / "us.csv").fs_hz == 25600.0
    assert read_recording(tmp_path / "us.csv", fs_hz=25600.0 * (1 + 1e-4)).fs_hz == 25600.0 * (1 + 1e-4)
    # a column in another unit than its name says gives no rate (ms read as s: 25.6 Hz; epoch ns: 2.6e13 Hz)
    pd.DataFrame({"Time": 1e3 * t, "acc": signal}).to_csv(tmp_path / "ms_unnamed.csv", index=False)
    assert read_recording(tmp_path / "ms_unnamed.csv", fs_hz=25600.0).fs_source == "given"
    ns = (1.7e18 + 1e9 * t).astype(np.int64)
    pd.DataFrame({"timestamp": ns, "acc": signal}).to_csv(tmp_path / "ns.csv", index=False)
    assert read_recording(tmp_path / "ns.csv").fs_hz is None
    for name in ("time [µs]", "time [μs]"):  # the micro sign and the Greek mu
        pd.DataFrame({name: 1e6 * t, "acc": signal}).to_csv(tmp_path / "mu.csv", index=False)
        assert read_recording(tmp_path / "mu.csv").fs_hz == 25600.0
    pd.DataFrame({"time": pd.to_datetime(ns), "acc": signal}).to_parquet(tmp_path / "dt.parquet")
    assert read_recording(tmp_path / "dt.parquet").fs_hz == 25600.0
    pd.DataFrame({"time": t, "acc": signal}).set_index("time").to_parquet(tmp_path / "ix.parquet")
    assert read_recording(tmp_path / "ix.parquet").fs_hz == 25600.0
    lines = "".join(f"{a!r} {b!r}\n" for a, b in zip(t.tolist(), signal.tolist()))
    (tmp_path / "ws.txt").write_text("Time [s] Accel [g]\n" + lines)
    rec = read_recording(tmp_path / "ws.txt")  # a whitespace header whose names carry bracketed units
    assert rec.channel == "Accel [g]" and rec.fs_hz == 25600.0
    np.testing.assert_array_equal(rec.samples, signal)


def test_txt_without_header_whitespace(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "c.txt"
    np.savetxt(path, signal)
    np.testing.assert_allclose(read_recording(path).samples, signal, rtol=1e-12)


def test_parquet(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "d.parquet"
    pd.DataFrame({"x": signal.astype(np.float32)}).to_parquet(path)
    np.testing.assert_allclose(read_recording(path).samples, signal.astype(np.float32))


def test_npy(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "e.npy"
    np.save(path, signal)
    rec = read_recording(path)
    np.testing.assert_array_equal(rec.samples, signal)
    assert rec.samples.dtype == np.float64 and rec.samples.ndim == 1


@pytest.mark.parametrize("dtype,full_scale", [(np.int16, 32768), (np.int32, 2**31)])
def test_wav_integer_pcm_scaled_and_rate_from_file(tmp_path: Path, signal: np.ndarray, dtype, full_scale) -> None:
    path = tmp_path / "f.wav"
    pcm = np.round(signal / 2 * (full_scale - 1)).astype(dtype)
    scipy.io.wavfile.write(path, int(FS), pcm)
    rec = read_recording(path, scale=20.0)
    np.testing.assert_allclose(rec.samples, 20.0 * pcm / full_scale, rtol=1e-12)
    assert rec.fs_hz == FS and rec.fs_source == "file"
    assert np.abs(rec.samples).max() <= 20.0
    assert rec.unit == "full scale"  # fractions of the DAQ's range: no m/s^2 until a scale says which
    with pytest.raises(RecordingError, match="file says"):
        read_recording(path, fs_hz=FS * 2)  # a given rate that contradicts the header


def test_a_24_bit_wav_is_read_to_its_full_scale_and_named_so(tmp_path: Path, signal: np.ndarray) -> None:
    """24-bit PCM (scipy reads it into int32, in the top 24 bits): fractions of 2^23, said as 24-bit."""
    import wave

    codes = np.round(signal / np.abs(signal).max() * 0.9 * (2 ** 23 - 1)).astype(np.int64)
    with wave.open(str(tmp_path / "w24.wav"), "wb") as w:
        w.setnchannels(1), w.setsampwidth(3), w.setframerate(int(FS))
        w.writeframes(b"".join(int(v).to_bytes(3, "little", signed=True) for v in codes))
    rec = read_recording(tmp_path / "w24.wav", scale=2.0)
    np.testing.assert_allclose(rec.samples, 2.0 * codes / 2 ** 23, rtol=1e-12)
    assert rec.scaling == "24-bit PCM in int32 / 2147483648, x 2" and rec.fs_hz == FS


def test_wav_float_and_stereo_channel(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "g.wav"
    stereo = np.stack([signal, -2 * signal], axis=1).astype(np.float32)
    scipy.io.wavfile.write(path, 8000, stereo)
    rec = read_recording(path, channel="1")
    np.testing.assert_allclose(rec.samples, stereo[:, 1])
    assert rec.fs_hz == 8000.0
    with pytest.raises(RecordingError, match="channel"):
        read_recording(path)


def test_mat_only_vector_and_named_variable(tmp_path: Path, signal: np.ndarray) -> None:
    path = tmp_path / "h.mat"
    scipy.io.savemat(path, {"acc": signal, "fs": FS})  # fs is a 1x1 scalar, not a signal: acc's rate
    rec = read_recording(path)
    np.testing.assert_allclose(rec.samples, signal)
    assert rec.channel == "acc" and rec.fs_hz == FS and rec.fs_source == "file"
    two = tmp_path / "two.mat"
    scipy.io.savemat(two, {"acc": signal, "tach": signal[::-1]})
    np.testing.assert_allclose(read_recording(two, channel="tach").samples, signal[::-1])
    with pytest.raises(RecordingError, match="channel="):
        read_recording(two)


def _save_mat73(path: Path, variables: dict) -> None:
    """A MATLAB v7.3 file as MATLAB writes it: a 128-byte MATLAB header in a 512-byte user block
    before HDF5, every array stored with its axes reversed (MATLAB is column-major) and its class
    in a MATLAB_class attribute; a dict is a struct (an HDF5 group), a str a char array."""
    import h5py

    def put(group, name, value):
        if isinstance(value, dict):
            sub = group.create_group(name)
            sub.attrs["MATLAB_class"] = np.bytes_("struct")
            for k, v in value.items():
                put(sub, k, v)
        elif isinstance(value, str):
            d = group.create_dataset(name, data=np.frombuffer(value.encode("utf-16-le"), np.uint16)[:, None])
            d.attrs["MATLAB_class"] = np.bytes_("char")
        else:
            arr = np.atleast_2d(np.asarray(value, np.float64))
            arr = arr.T if arr.shape[0] == 1 else arr  # a vector saved from MATLAB is N x 1
            d = group.create_dataset(name, data=arr.T)  # HDF5 holds MATLAB's axes reversed
            d.attrs["MATLAB_class"] = np.bytes_("double")

    with h5py.File(path, "w", userblock_size=512) as f:
        for k, v in variables.items():
            put(f, k, v)
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Fri Dec 25 10:00:00 2026 HDF5 schema 1.00 ."
    with open(path, "r+b") as f:
        f.write(head.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM")


def test_mat_structs_and_v73_files_are_read_as_matlab_shows_them(tmp_path: Path, signal: np.ndarray) -> None:
    """A struct's fields are variables named struct.field (nested too), in a v5 file and in a v7.3
    (HDF5) one, which scipy's loadmat refuses; a v7.3 matrix of samples x channels keeps MATLAB's
    orientation, so daq:1 is its second column as in a v5 file; strings are left out."""
    other = np.cos(np.arange(signal.size))
    record = {"accel": signal, "fs": FS, "info": {"sensor": signal[::-1]}}
    scipy.io.savemat(tmp_path / "v5.mat", {"rec": record})
    _save_mat73(tmp_path / "v73.mat", {"rec": {**record, "operator": "A. Chen"},
                                      "daq": np.stack([other, signal], axis=1)})
    with pytest.raises(NotImplementedError):
        scipy.io.loadmat(tmp_path / "v73.mat")
    for name in ("v5.mat", "v73.mat"):
        rec = read_recording(tmp_path / name, channel="rec.accel", fs_hz=FS)
        np.testing.assert_array_equal(rec.samples, signal)
        assert rec.channel == "rec.accel"
        np.testing.assert_array_equal(read_recording(tmp_path / name, "rec.info.sensor").samples, signal[::-1])
        own = read_recording(tmp_path / name, channel="rec.accel")  # rec.fs beside it: the file's rate
        assert (own.fs_hz, own.fs_source) == (FS, "file")
        with pytest.raises(RecordingError, match="fs_hz=20480 given, but the file says 5000 Hz"):
            read_recording(tmp_path / name, channel="rec.accel", fs_hz=20480.0)
        assert read_recording(tmp_path / name, "rec.info.sensor").fs_hz is None  # no rate beside it
    with pytest.raises(RecordingError, match=r"2 1-D numeric variables \['rec.accel', 'rec.info.sensor'\]; name"):
        read_recording(tmp_path / "v5.mat")
    with pytest.raises(RecordingError, match=r"\['rec.accel', 'rec.info.sensor'\]; 2-D daq \(2000, 2\) \(channel=daq:k\)"):
        read_recording(tmp_path / "v73.mat")
    np.testing.assert_array_equal(read_recording(tmp_path / "v73.mat", "daq:1").samples, signal)
    from rubdx.mat_variables import mat_variables

    asked = mat_variables(tmp_path / "v73.mat", only="daq")  # a v7.3 file's other arrays are not read
    assert list(asked.arrays) == ["daq"] and sorted(asked.numeric) == ["daq", "rec.accel", "rec.fs", "rec.info.sensor"]
    with pytest.raises(RecordingError, match=r"no variable 'acc'; variables are \['daq', 'rec.accel', 'rec.fs'"):
        read_recording(tmp_path / "v73.mat", "acc")
    import h5py

    with h5py.File(tmp_path / "v73.mat", "a") as f:  # what MATLAB writes for z = 1i*(1:5), e = [], flag = true(1, 5)
        for name, data, cls in (("z", np.zeros((5, 1), [("real", "<f8"), ("imag", "<f8")]), "double"),
                                ("e", np.zeros(2, np.uint64), "double"), ("flag", np.ones((5, 1), np.uint8), "logical")):
            d = f.create_dataset(name, data=data)
            d.attrs["MATLAB_class"] = np.bytes_(cls)
        f["e"].attrs["MATLAB_empty"] = np.uint8(1)
    for name, why in (("z", "is complex"), ("e", "is empty"), ("flag", "is logical")):
        with pytest.raises(RecordingError, match=rf"variable '{name}' {why}: not a signal"):
            read_recording(tmp_path / "v73.mat", name)
    with pytest.raises(RecordingError, match=r"variable 'rec' is a struct: its fields are rec.accel, rec.fs, rec.info"):
        read_recording(tmp_path / "v73.mat", "rec")
    with pytest.raises(RecordingError, match=r"variable 'rec.operator' is text: not a signal"):
        read_recording(tmp_path / "v73.mat", "rec.operator")
    (tmp_path / "cut.mat").write_bytes((tmp_path / "v73.mat").read_bytes()[:700])  # a v7.3 file cut short
    with pytest.raises(RecordingError, match=r"cut.mat.*MATLAB v7.3"):
        read_recording(tmp_path / "cut.mat")


def test_what_is_no_signal_in_a_mat_file_is_left_out_and_named(tmp_path: Path, signal: np.ndarray) -> None:
    """An empty field (a pre-initialised rec.comment = []), a complex and a text field leave the one
    signal to be picked, and naming one of them says why it is none."""
    scipy.io.savemat(tmp_path / "r.mat", {"rec": {"accel": signal, "comment": np.zeros((0, 0)), "z": signal * 1j,
                                                  "who": "A. Chen"}})
    assert read_recording(tmp_path / "r.mat", fs_hz=FS).channel == "rec.accel"
    for name, why in (("rec.comment", "is empty"), ("rec.z", "is complex"), ("rec.who", "is text")):
        with pytest.raises(RecordingError, match=rf"variable '{name}' {why}: not a signal"):
            read_recording(tmp_path / "r.mat", name)


def test_mat_files_that_matlab_wrote_scipys_own(signal: np.ndarray) -> None:
    """Files MATLAB wrote, as scipy ships them for its own tests: a v7.3 (HDF5) double 1 x 9, pi/4 steps;
    a function handle alone and a class object alone are no signal, and the refusal says so."""
    data = Path(scipy.io.matlab.__file__).parent / "tests" / "data"
    if not (data / "testhdf5_7.4_GLNX86.mat").is_file():
        pytest.skip("this scipy ships no MATLAB test files")
    rec = read_recording(data / "testhdf5_7.4_GLNX86.mat", fs_hz=FS)
    np.testing.assert_allclose(rec.samples, np.arange(9) * np.pi / 4, rtol=1e-12)
    assert rec.channel == "testdouble"
    with pytest.raises(RecordingError, match="no 1-D numeric variable; sqr is a MATLAB object or function handle"):
        read_recording(data / "sqr.mat")
    with pytest.raises(RecordingError, match="testobject is a MATLAB object or function handle"):
        read_recording(data / "testobject_7.4_GLNX86.mat")
    with pytest.raises(RecordingError, match="variable 'sp_log_5_4' is a sparse matrix: not a signal"):
        read_recording(data / "logical_sparse.mat", "sp_log_5_4")


def test_tdms_channel_and_wf_increment(tmp_path: Path, signal: np.ndarray) -> None:
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "i.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("rig", "casing_x", signal, properties={"wf_increment": 1 / FS}),
                         ChannelObject("rig", "tacho", np.ones(10))])
    rec = read_recording(path, channel="rig/casing_x")
    np.testing.assert_allclose(rec.samples, signal)
    assert rec.fs_hz == pytest.approx(FS) and rec.fs_source == "file"
    with pytest.raises(RecordingError, match="GROUP/CHANNEL"):
        read_recording(path)
    single = tmp_path / "single.tdms"
    with TdmsWriter(single) as w:
        w.write_segment([ChannelObject("g", "c", signal, properties={"wf_increment": 1 / FS})])
    np.testing.assert_allclose(read_recording(single).samples, signal)
    assert read_recording(single).unit is None and rec.unit is None


@pytest.mark.parametrize("unit_string,unit", [("g", "g"), ("G", "g"), ("g's", "g"), ("m/s^2", "m/s2"), ("m/s²", "m/s2"),
                                              ("m/s/s", "m/s2"), ("mV", "mv"), ("Volts", "v"), ("[g]", "g"),
                                              ("(m/s^2)", "m/s2"), ("", None), ("Pa", None), ("EU", None)])
def test_a_tdms_channels_unit_string_states_its_unit(tmp_path: Path, signal: np.ndarray, unit_string, unit) -> None:
    """NI's unit_string property says what the values are, whatever the channel's name."""
    from nptdms import ChannelObject, TdmsWriter

    with TdmsWriter(tmp_path / "u.tdms") as w:
        w.write_segment([ChannelObject("rig", "casing_x", signal,
                                       properties={"wf_increment": 1 / FS, "unit_string": unit_string})])
    assert read_recording(tmp_path / "u.tdms").unit == unit


def test_a_float_wav_states_no_unit_and_a_column_its_names(tmp_path: Path, signal: np.ndarray) -> None:
    scipy.io.wavfile.write(tmp_path / "f.wav", int(FS), signal.astype(np.float32))
    assert read_recording(tmp_path / "f.wav").unit is None
    pd.DataFrame({"accel [g]": signal}).to_csv(tmp_path / "g.csv", index=False)
    assert read_recording(tmp_path / "g.csv", fs_hz=FS).unit == "g"


# --- every bad input is refused, naming the file ---------------------------------------------------

def _refused(path: Path, match: str, **kwargs) -> None:
    with pytest.raises(RecordingError, match=match) as info:
        read_recording(path, **kwargs)
    assert str(path) in str(info.value)
    assert info.value.path == path


def test_empty_file(tmp_path: Path) -> None:
    for name in ("empty.csv", "empty.txt"):
        (tmp_path / name).write_text("")
        _refused(tmp_path / name, "empty")
    (tmp_path / "empty.npy").write_bytes(b"")
    _refused(tmp_path / "empty.npy", "npy")
    np.save(tmp_path / "zero.npy", np.zeros(0))
    _refused(tmp_path / "zero.npy", "no samples")


def test_header_only_csv(tmp_path: Path) -> None:
    (tmp_path / "h.csv").write_text("acc_m_s2\n")
    _refused(tmp_path / "h.csv", "header line only")


def test_non_numeric_text(tmp_path: Path) -> None:
    (tmp_path / "n.csv").write_text("acc\n0.1\n0.2\nabc\n0.3\n")
    _refused(tmp_path / "n.csv", r"non-numeric value 'abc'.*line 4")
    (tmp_path / "words.csv").write_text("hello,world\nfoo,bar\nbaz,qux\n")  # no column to name with channel=
    _refused(tmp_path / "words.csv", r"2 columns \['hello', 'world'\], none of them all numbers")
    (tmp_path / "bin.txt").write_bytes(b"\x00\x01\x02garbage\xff")
    _refused(tmp_path / "bin.txt", "not a text file")


def test_text_in_a_spreadsheets_encoding_is_read(tmp_path: Path, signal: np.ndarray) -> None:
    """UTF-16 with its BOM ("Unicode text") and Windows-1252 (a header with ²) read as UTF-8 does."""
    text = "Beschleunigung [m/s²]\n" + "\n".join(repr(float(v)) for v in signal[:500]) + "\n"
    for name, data in (("utf16.txt", text.encode("utf-16")), ("cp1252.csv", text.encode("cp1252")),
                       ("utf8.csv", text.encode("utf-8"))):
        (tmp_path / name).write_bytes(data)
        rec = read_recording(tmp_path / name, fs_hz=FS)
        np.testing.assert_array_equal(rec.samples, signal[:500])
        assert rec.channel == "Beschleunigung [m/s²]"


@pytest.mark.parametrize("body", ["file,fs_hz,speed_hz,n_blades\nh1.npy,25600,45.2,20\nh2.npy,25600,47.0,20\n",
                                  "file,fs_hz\nh1.npy,25600\n"])  # one numeric column: not read as a signal
def test_a_metadata_csv_read_as_a_recording_says_to_give_it_as_meta(tmp_path: Path, body: str) -> None:
    """A folder's meta.csv passed on as a recording (meta= left out): named as what it is."""
    (tmp_path / "meta.csv").write_text(body)
    _refused(tmp_path / "meta.csv", f"a metadata CSV .* give it as meta={tmp_path / 'meta.csv'}")


def test_nan_and_inf_samples(tmp_path: Path, signal: np.ndarray) -> None:
    bad = signal.copy()
    bad[7] = np.nan
    np.save(tmp_path / "nan.npy", bad)
    _refused(tmp_path / "nan.npy", "NaN/inf.*index 7")
    (tmp_path / "inf.csv").write_text("1.0\n2.0\ninf\n")
    _refused(tmp_path / "inf.csv", "NaN/inf")


def test_constant_signal(tmp_path: Path) -> None:
    np.save(tmp_path / "c.npy", np.full(100, 3.5))
    _refused(tmp_path / "c.npy", "constant")


def test_object_npy_is_refused_not_unpickled(tmp_path: Path) -> None:
    path = tmp_path / "o.npy"
    np.save(path, np.array([1.0, "x", None], dtype=object), allow_pickle=True)
    _refused(path, "object array")


@pytest.mark.parametrize("ext", [".wav", ".mat", ".tdms", ".parquet", ".npz"])
def test_truncated_or_corrupt_binary(tmp_path: Path, signal: np.ndarray, ext: str) -> None:
    from nptdms import ChannelObject, TdmsWriter

    good = tmp_path / f"good{ext}"
    if ext == ".wav":
        scipy.io.wavfile.write(good, int(FS), (signal * 1000).astype(np.int16))
    elif ext == ".mat":
        scipy.io.savemat(good, {"acc": signal})
    elif ext == ".npz":
        np.savez(good, acc=signal)
    elif ext == ".tdms":
        with TdmsWriter(good) as w:
            w.write_segment([ChannelObject("g", "c", signal, properties={"wf_increment": 1 / FS})])
    else:
        pd.DataFrame({"x": signal}).to_parquet(good)
    data = good.read_bytes()
    truncated = tmp_path / f"truncated{ext}"
    truncated.write_bytes(data[: len(data) // 2])
    _refused(truncated, "truncated|damaged|not a readable")
    garbage = tmp_path / f"garbage{ext}"
    garbage.write_bytes(b"this is not a recording at all" * 3)
    _refused(garbage, "not a readable|damaged|no channel")


def test_unknown_extension_and_unreadable(tmp_path: Path) -> None:
    (tmp_path / "a.xlsx").write_text("1\n2\n")
    _refused(tmp_path / "a.xlsx", "unknown extension")
    _refused(tmp_path / "missing.csv", "no such file")
    (tmp_path / "dir.csv").mkdir()
    _refused(tmp_path / "dir.csv", "not a regular file")


# --- metadata CSV ---------------------------------------------------------------------------------

def test_metadata_csv_resolves_relative_paths_and_defaults(tmp_path: Path, signal: np.ndarray) -> None:
    sub = tmp_path / "run1"
    sub.mkdir()
    np.save(sub / "a.npy", signal)
    np.save(sub / "b.npy", signal)
    meta_path = sub / "meta.csv"
    meta_path.write_text("file,fs_hz,speed_rpm,n_blades,scale\n"
                         "a.npy,5000,2100,,2.0\n"
                         f"{sub / 'b.npy'},5000,,16,\n")
    meta = read_metadata(meta_path)
    a = meta_for(meta, sub / "a.npy")
    assert a is not None and a.speed_hz == pytest.approx(35.0) and a.n_blades is None and a.scale == 2.0
    b = meta_for(meta, sub / "b.npy")
    assert b is not None and b.speed_hz is None and b.n_blades == 16 and b.scale is None
    # empty cells take the command line's values (its defaults: 12 blades, no scale, read as 1), filled ones stay
    plain = Defaults.from_config({})
    assert resolve_meta(a.file, a, plain).n_blades == 12 and resolve_meta(b.file, b, plain).scale is None
    np.testing.assert_array_equal(read_meta_recording(resolve_meta(b.file, b, plain)).samples, signal)
    given = Defaults.from_config({"n_blades": 20, "scale": 9.80665, "channel": "acc", "speed_hz": 30.0})
    ra, rb = resolve_meta(a.file, a, given), resolve_meta(b.file, b, given)
    assert (ra.n_blades, ra.scale, ra.channel, ra.speed_hz) == (20, 2.0, "acc", pytest.approx(35.0))
    assert (rb.n_blades, rb.scale, rb.channel, rb.speed_hz, rb.fs_hz) == (16, 9.80665, "acc", 30.0, 5000.0)
    np.testing.assert_allclose(read_meta_recording(rb).samples, 9.80665 * signal)
    rec = read_meta_recording(a)
    np.testing.assert_allclose(rec.samples, 2.0 * signal)
    assert rec.fs_hz == 5000.0 and rec.fs_source == "given"


def test_a_metadata_sheets_other_columns_are_not_read_and_named(tmp_path: Path, signal: np.ndarray) -> None:
    """An operator's notes and a date beside rubdx's columns: the rows read as without them, and the
    ignored columns are named (Metadata.note), for the commands to print."""
    np.save(tmp_path / "a.npy", signal)
    (tmp_path / "meta.csv").write_text("file,fs_hz,Operator,date,notes\na.npy,5000,A. Chen,2026-12-25,\"loud, after rub\"\n")
    meta = read_metadata(tmp_path / "meta.csv")
    assert meta.ignored == ("date", "notes", "operator")
    assert meta_for(meta, tmp_path / "a.npy").fs_hz == 5000.0
    assert meta.note("m.csv") == ("meta=m.csv: column(s) ['date', 'notes', 'operator'] are not rubdx's "
                                  "(file, fs_hz, speed_hz, speed_rpm, n_blades, channel, scale): not read")
    (tmp_path / "plain.csv").write_text("file,fs_hz\na.npy,5000\n")
    assert read_metadata(tmp_path / "plain.csv").note("p") is None


def test_the_command_lines_fs_hz_reads_files_without_a_rate_and_leaves_a_files_own(tmp_path: Path,
                                                                                    signal: np.ndarray) -> None:
    """fs_hz=20480 for a folder of an NPY and a 5 kHz WAV: the NPY at 20480, the WAV at its own 5000
    (it was refused); a metadata row's fs_hz that contradicts the WAV is still refused."""
    np.save(tmp_path / "a.npy", signal)
    scipy.io.wavfile.write(tmp_path / "b.wav", int(FS), signal.astype(np.float32))
    cli = Defaults.from_config({"fs_hz": 20480.0})
    a = read_meta_recording(resolve_meta(tmp_path / "a.npy", None, cli))
    b = read_meta_recording(resolve_meta(tmp_path / "b.wav", None, cli))
    assert (a.fs_hz, a.fs_source) == (20480.0, "given") and (b.fs_hz, b.fs_source) == (FS, "file")
    (tmp_path / "meta.csv").write_text("file,fs_hz\nb.wav,20480\n")
    row = meta_for(read_metadata(tmp_path / "meta.csv"), tmp_path / "b.wav")
    with pytest.raises(RecordingError, match="fs_hz=20480 given, but the file says 5000 Hz"):
        read_meta_recording(resolve_meta(tmp_path / "b.wav", row, cli))


@pytest.mark.parametrize("body,match", [
    ("file,fs_hz\n", "no rows"),
    ("fs_hz\n5000\n", "'file' column"),
    ("file,fs_hz\na.npy,-3\n", "line 2: fs_hz"),
    ("file,speed_hz,speed_rpm\na.npy,35,3000\n", "disagree"),
    ("file,n_blades\na.npy,12.5\n", "whole number"),
    ("file,gain\na.npy,2\n", r"unknown metadata column\(s\) 'gain' \(is it scale\?\)"),
    ("File,Sample Rate,notes\na.npy,5000,x\n", r"'sample rate' \(is it fs_hz\?\)"),  # the notes alone would pass
    ("file,speed_hzz\na.npy,35\n", r"'speed_hzz' \(is it speed_hz\?\)"),
    ("file,rpm\na.npy,2100\n", r"'rpm' \(is it speed_rpm\?\)"),
    ("file\na.npy\na.npy\n", "listed twice"),
])
def test_metadata_csv_refusals(tmp_path: Path, body: str, match: str) -> None:
    path = tmp_path / "meta.csv"
    path.write_text(body)
    with pytest.raises(RecordingError, match=match) as info:
        read_metadata(path)
    assert str(path) in str(info.value)


def test_a_spreadsheets_metadata_csv_is_read(tmp_path: Path) -> None:
    """Semicolons, capitalised column names, a BOM and n/a cells read as the plain CSV does."""
    (tmp_path / "meta.csv").write_bytes("\ufeffFile;FS_Hz;Speed_RPM;N_Blades\na.npy;20480;2100;n/a\n".encode())
    (row,) = read_metadata(tmp_path / "meta.csv").values()
    assert row.file == (tmp_path / "a.npy").resolve() and row.fs_hz == 20480.0
    assert row.speed_hz == pytest.approx(35.0) and row.n_blades is None
    (tmp_path / "m1252.csv").write_bytes("file,fs_hz\nmessung_ä.npy,20480\n".encode("cp1252"))
    (row,) = read_metadata(tmp_path / "m1252.csv").values()
    assert row.file.name == "messung_ä.npy"


def test_a_predictions_table_is_not_read_as_a_recording(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("file,status,error,label\na.npy,ok,,normal\n")
    _refused(tmp_path / "p.csv", "a predictions table of rubdx predict")


def test_a_column_name_states_its_unit_in_brackets_or_as_its_last_word() -> None:
    cases = {"accel [g]": "g", "acc (mm/s^2)": "mm/s2", "Beschleunigung [m/s²]": "m/s2", "a_g": "g", "accel_G": "g",
             "ch1 [mV]": "mv", "x (in/s²)": "in/s2", "acc [ m/s^2 ]": "m/s2", "acc": None, "time_s": None,
             "rig/casing_x": None, "0": None, None: None, "acc_x_mm_s2": "mm/s2", "acc_x_m_s2": "m/s2",
             "a mm s^2": "mm/s2", "motor_in_s2": None, "acc_x_s2": None, "speed_m_s": None}
    assert {k: named_unit(k) for k in cases} == cases
    assert NAMED_UNITS["g"] == 9.80665 and NAMED_UNITS["mm/s2"] == 1e-3 and NAMED_UNITS["v"] is None


def test_npz_and_multichannel_arrays(tmp_path: Path, signal: np.ndarray) -> None:
    """An .npz archive's only 1-D array, or the one ``channel`` names; a 2-D array (in .npy, .npz or
    .mat) holds its channels along its shorter axis and ``channel`` picks one (an index, or
    ``name:k``); without one it is refused naming the choice. A 1-D .npy ignores a channel meant
    for the folder's other formats, as before."""
    other = np.cos(np.arange(signal.size) * 0.02)
    np.savez(tmp_path / "one.npz", acc=signal)
    np.savez(tmp_path / "two.npz", acc=signal, tach=other)
    np.savez(tmp_path / "multi.npz", daq=np.stack([signal, other], axis=1))
    np.save(tmp_path / "rows.npy", np.stack([signal, other, signal]))
    scipy.io.savemat(tmp_path / "cols.mat", {"daq": np.stack([signal, other], axis=1)})
    np.save(tmp_path / "flat.npy", signal)
    np.savez(tmp_path / "timed.npz", t=np.arange(signal.size) / FS, daq=np.stack([signal, other], axis=1))
    np.save(tmp_path / "big.npy", np.zeros((300, 200)))  # a feature matrix, not 200 channels
    np.savez(tmp_path / "mixed.npz", acc=signal, obj=np.array([{"a": 1}], dtype=object))
    assert np.array_equal(read_recording(tmp_path / "mixed.npz", "acc", fs_hz=FS).samples, signal)  # never unpickled
    assert np.array_equal(read_recording(tmp_path / "rows.npy", "2.0", fs_hz=FS).samples, signal)  # a CSV cell's 2.0
    assert np.array_equal(read_recording(tmp_path / "one.npz", fs_hz=FS).samples, signal)
    assert np.array_equal(read_recording(tmp_path / "two.npz", "tach", fs_hz=FS).samples, other)
    assert np.array_equal(read_recording(tmp_path / "multi.npz", "daq:1", fs_hz=FS).samples, other)
    assert np.array_equal(read_recording(tmp_path / "rows.npy", "1", fs_hz=FS).samples, other)
    assert np.array_equal(read_recording(tmp_path / "cols.mat", "daq:0", fs_hz=FS).samples, signal)
    assert np.array_equal(read_recording(tmp_path / "flat.npy", "acc", fs_hz=FS).samples, signal)
    for name, channel, match in [("two.npz", None, "2 1-D numeric variables"),
                                 ("multi.npz", None, r"no 1-D numeric variable; 2-D daq \(2000, 2\) \(channel=daq:k\)"),
                                 ("timed.npz", None, r"\['t'\]; 2-D daq"), ("big.npy", "0", "not a DAQ's channels"),
                                 ("mixed.npz", "obj", "not a numeric array"),
                                 ("multi.npz", "daq", r"2 channels along its shorter axis; choose one with channel=daq:0\.\.1"),
                                 ("rows.npy", None, r"3 channels .* channel=0\.\.2"),
                                 ("rows.npy", "3", "has channels 0..2"), ("cols.mat", "daq:x", "has channels 0..1"),
                                 ("one.npz", "acc:0", "one channel"), ("one.npz", "nope", "no variable 'nope'")]:
        with pytest.raises(RecordingError, match=match):
            read_recording(tmp_path / name, channel, fs_hz=FS)
