"""Tests for slungload.analysis.io: atomic writes, time-series CSV, JSON."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from slungload.analysis import io as sio
from slungload.analysis.io import (
    TIMESERIES_COLUMNS,
    atomic_write_bytes,
    atomic_write_text,
    prepare_output_dir,
    read_timeseries_csv,
    write_json,
    write_timeseries_csv,
)


def make_timeseries(n_pull: int = 50, n_tr: int = 80, seed: int = 0) -> dict[str, np.ndarray]:
    """Pull rows, an event row pair at the switch (same t), transport rows with a slack
    interval bounded by duplicate-t event rows, awkward floats and NaNs."""
    rng = np.random.default_rng(seed)
    t_pull = np.linspace(0.0, 8.0, n_pull)
    t_tr = np.linspace(8.0, 28.0, n_tr)
    t = np.concatenate([t_pull, t_tr])  # 8.0 appears twice: before / after the switch
    phase = np.concatenate([np.zeros(n_pull, int), np.ones(n_tr, int)])
    mode = phase.copy()
    slack = (t > 12.0) & (t < 13.0) & (phase == 1)
    mode[slack] = 0
    # duplicate-t rows at the slack -> taut event
    i_ev = int(np.flatnonzero(slack)[-1])
    t = np.insert(t, i_ev + 1, t[i_ev])
    phase = np.insert(phase, i_ev + 1, 1)
    mode = np.insert(mode, i_ev + 1, 1)
    n = t.size
    ts: dict[str, np.ndarray] = {"t": t, "phase": phase, "mode": mode}
    ts["load_on_ground"] = (phase == 0).astype(int)
    ts["quadrotor_on_ground"] = (t < 0.5).astype(int)
    for c in TIMESERIES_COLUMNS:
        if c not in ts:
            ts[c] = rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n)
    ts["x_Qd"][phase == 1] = np.nan
    ts["y_Qd"][phase == 1] = np.nan
    ts["z_Qd"][phase == 1] = np.nan
    for c in ("x_Ld", "y_Ld", "z_Ld"):
        ts[c][phase == 0] = np.nan
    ts["psi_L"][mode == 0] = np.nan
    # values whose text form is awkward
    ts["U"][:6] = [0.1, 1 / 3, -0.0, 5e-324, 1.7976931348623157e308, 2.0**-1074]
    ts["tension"][0] = math.inf
    ts["tension"][1] = -math.inf
    ts["extra_key"] = np.arange(n, dtype=float)  # not part of the CSV
    return ts


def assert_same_bits(a: np.ndarray, b: np.ndarray) -> None:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape
    # compare the bit patterns: exact, distinguishes -0.0 and treats NaN == NaN
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    fa, fb = a[~np.isnan(a)], b[~np.isnan(b)]
    np.testing.assert_array_equal(fa.view(np.uint64), fb.view(np.uint64))


# ----------------------------------------------------------------------------------------
# CSV
# ----------------------------------------------------------------------------------------


@pytest.fixture(params=["fast", "pure-python"])
def codec(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test with the pydantic_core fast paths and with the pure-Python fallback."""
    if request.param == "pure-python":
        monkeypatch.setattr(sio, "_to_json", None)
        monkeypatch.setattr(sio, "_from_json", None)
    return request.param


def test_csv_round_trip_is_exact(tmp_path: Path, codec: str) -> None:
    ts = make_timeseries()
    path = tmp_path / "ts.csv"
    assert write_timeseries_csv(ts, path) == path
    back = read_timeseries_csv(path)
    assert tuple(back) == TIMESERIES_COLUMNS
    assert "extra_key" not in back
    for c in TIMESERIES_COLUMNS:
        if c in ("phase", "mode", "load_on_ground", "quadrotor_on_ground"):
            assert back[c].dtype.kind == "i"
            np.testing.assert_array_equal(back[c], ts[c])
        else:
            assert_same_bits(back[c], ts[c])
    # duplicate-t event rows survive, in order
    assert np.sum(np.diff(back["t"]) == 0) == 2
    assert np.all(np.diff(back["t"]) >= 0)
    assert np.signbit(back["U"][2]) and back["U"][2] == 0.0
    assert back["tension"][0] == math.inf and back["tension"][1] == -math.inf


def test_csv_header_and_text_format(tmp_path: Path, codec: str) -> None:
    ts = make_timeseries()
    path = tmp_path / "ts.csv"
    write_timeseries_csv(ts, path)
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(TIMESERIES_COLUMNS)
    assert len(lines) == 1 + ts["t"].size
    rows = [line.split(",") for line in lines[1:]]
    idx = {c: i for i, c in enumerate(TIMESERIES_COLUMNS)}
    assert rows[0][idx["phase"]] == "pull"
    assert rows[-1][idx["phase"]] == "transport"
    assert {r[idx["mode"]] for r in rows} == {"slack", "taut"}
    assert {r[idx["load_on_ground"]] for r in rows} == {"0", "1"}
    # NaN is an empty field, not "nan"
    assert rows[-1][idx["x_Qd"]] == ""
    assert "nan" not in path.read_text().lower()
    # every row has the full number of fields
    assert all(len(r) == len(TIMESERIES_COLUMNS) for r in rows)


def test_csv_rejects_missing_column_and_unequal_lengths(tmp_path: Path) -> None:
    ts = make_timeseries()
    del ts["psi_R"]
    with pytest.raises(KeyError, match="psi_R"):
        write_timeseries_csv(ts, tmp_path / "a.csv")
    ts = make_timeseries()
    ts["w1"] = ts["w1"][:-1]
    with pytest.raises(ValueError, match="length"):
        write_timeseries_csv(ts, tmp_path / "b.csv")
    ts = make_timeseries()
    ts["phase"] = ts["phase"].copy()
    ts["phase"][3] = 7
    with pytest.raises(ValueError, match="phase"):
        write_timeseries_csv(ts, tmp_path / "c.csv")
    assert list(tmp_path.iterdir()) == []


def test_csv_single_row_and_all_nan_column(tmp_path: Path, codec: str) -> None:
    ts = {c: np.array([np.nan]) for c in TIMESERIES_COLUMNS}
    ts["t"] = np.array([0.25])
    ts["phase"], ts["mode"], ts["load_on_ground"] = np.array([1]), np.array([0]), np.array([1])
    ts["quadrotor_on_ground"] = np.array([0])
    path = tmp_path / "one.csv"
    write_timeseries_csv(ts, path)
    empty = len(TIMESERIES_COLUMNS) - 5  # (the last column, quadrotor_on_ground, is 0)
    assert path.read_text().splitlines()[1] == "0.25,transport,slack,1" + "," * empty + ",0"
    back = read_timeseries_csv(path)
    for c in TIMESERIES_COLUMNS:
        np.testing.assert_array_equal(back[c], ts[c])


def test_csv_empty_time_series(tmp_path: Path) -> None:
    ts = {c: np.empty(0) for c in TIMESERIES_COLUMNS}
    path = tmp_path / "empty.csv"
    write_timeseries_csv(ts, path)
    back = read_timeseries_csv(path)
    assert tuple(back) == TIMESERIES_COLUMNS
    assert all(v.size == 0 for v in back.values())


def test_csv_30k_rows_take_the_fast_parser(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A run's log (30k rows, NaN runs, labels) is read by the fast parser, bit-exact;
    its speed is the business of benchmarks, not of this test."""
    n = 30_000
    rng = np.random.default_rng(1)
    ts = {c: rng.standard_normal(n) for c in TIMESERIES_COLUMNS}
    ts["t"] = np.linspace(0, 28, n)
    ts["phase"] = (ts["t"] > 8).astype(int)
    ts["mode"] = np.ones(n, int)
    ts["load_on_ground"] = np.zeros(n, int)
    ts["quadrotor_on_ground"] = np.zeros(n, int)
    ts["psi_L"][::3] = np.nan
    write_timeseries_csv(ts, tmp_path / "big.csv")

    def no_slow_path(*args: object) -> None:
        raise AssertionError("the slow parser was used")

    monkeypatch.setattr(sio, "_read_body_slow", no_slow_path)
    back = read_timeseries_csv(tmp_path / "big.csv")
    assert_same_bits(back["psi_L"], ts["psi_L"])
    np.testing.assert_array_equal(back["phase"], ts["phase"])


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("x_Q", "true", "non-numeric value in column 'x_Q'"),
        ("x_Q", "null", "non-numeric value in column 'x_Q'"),
        ("x_Q", "false", "non-numeric value in column 'x_Q'"),
        ("phase", "7", r"column 'phase' has unknown codes \[7\]"),
        ("mode", "-1", r"column 'mode' has unknown codes \[-1\]"),
        ("load_on_ground", "2", "column 'load_on_ground' must be 0 or 1"),
        ("phase", "taut", "bad value 'taut' in column 'phase'"),  # a label of another column
        ("mode", "transport", "bad value 'transport' in column 'mode'"),
        ("x_Q", "pull", "non-numeric value in column 'x_Q'"),
    ],
)
def test_csv_reader_refuses_what_the_writer_would_not_write(
    tmp_path: Path, codec: str, field: str, value: str, message: str
) -> None:
    """JSON's words in a number column, and codes the writer refuses, are errors on both
    parsers (the fast one had read null as NaN, true as 1 and any integer as a phase)."""
    path = tmp_path / "ts.csv"
    write_timeseries_csv(make_timeseries(), path)
    lines = path.read_text().splitlines()
    j = lines[0].split(",").index(field)
    row = lines[2].split(",")
    row[j] = value
    lines[2] = ",".join(row)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=message):
        read_timeseries_csv(path)


# ----------------------------------------------------------------------------------------
# atomic writes
# ----------------------------------------------------------------------------------------


def test_atomic_write_through_a_symlink_keeps_the_link(tmp_path: Path) -> None:
    """Writing to a link replaces the file it points to (atomically, beside it), and the
    link stays a link; a dangling link gets its target created."""
    store = tmp_path / "store"
    store.mkdir()
    (store / "metrics.json").write_text("old")
    link = tmp_path / "metrics.json"
    link.symlink_to(store / "metrics.json")
    assert atomic_write_text(link, "new") == link
    assert link.is_symlink() and (store / "metrics.json").read_text() == "new"
    assert sorted(p.name for p in store.iterdir()) == ["metrics.json"]
    dangling = tmp_path / "later.txt"
    dangling.symlink_to(store / "later.txt")
    atomic_write_text(dangling, "made")
    assert dangling.is_symlink() and (store / "later.txt").read_text() == "made"


def test_atomic_write_creates_and_replaces(tmp_path: Path) -> None:
    p = tmp_path / "f.txt"
    atomic_write_text(p, "one\n")
    assert p.read_text() == "one\n"
    atomic_write_text(p, "two\n")
    assert p.read_text() == "two\n"
    atomic_write_bytes(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["f.txt"]


def test_atomic_write_keeps_old_file_when_replace_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = tmp_path / "f.txt"
    p.write_text("old content")

    def boom(src, dst):  # noqa: ANN001
        # the temporary file is complete at this point and lives next to the target
        assert Path(src).parent == tmp_path
        assert Path(src).read_text() == "new content"
        raise OSError("simulated crash before rename")

    monkeypatch.setattr(sio.os, "replace", boom)
    with pytest.raises(OSError, match="simulated crash"):
        atomic_write_text(p, "new content")
    assert p.read_text() == "old content"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["f.txt"]


def test_atomic_write_keeps_old_file_when_fsync_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = tmp_path / "f.bin"
    p.write_bytes(b"old")

    def boom(fd):  # noqa: ANN001
        raise OSError("disk full")

    monkeypatch.setattr(sio.os, "fsync", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(p, b"new" * 1000)
    assert p.read_bytes() == b"old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["f.bin"]


def test_csv_writer_failure_leaves_old_csv(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "ts.csv"
    ts = make_timeseries(seed=1)
    write_timeseries_csv(ts, p)
    before = p.read_bytes()
    monkeypatch.setattr(sio.os, "replace", lambda s, d: (_ for _ in ()).throw(OSError("x")))
    with pytest.raises(OSError):
        write_timeseries_csv(make_timeseries(seed=2), p)
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["ts.csv"]


def test_atomic_write_permissions(tmp_path: Path) -> None:
    p = tmp_path / "f.txt"
    atomic_write_text(p, "a")
    mask = os.umask(0)
    os.umask(mask)
    assert (p.stat().st_mode & 0o777) == (0o666 & ~mask)
    os.chmod(p, 0o640)
    atomic_write_text(p, "b")
    assert (p.stat().st_mode & 0o777) == 0o640


# ----------------------------------------------------------------------------------------
# JSON
# ----------------------------------------------------------------------------------------


def test_write_json_nan_and_numpy(tmp_path: Path) -> None:
    obj = {
        "nan": float("nan"),
        "inf": math.inf,
        "np_nan": np.float64("nan"),
        "np_float": np.float32(1.5),
        "np_int": np.int64(7),
        "np_bool": np.bool_(True),
        "arr": np.array([[1.0, np.nan], [np.inf, -2.5]]),
        "int_arr": np.arange(3, dtype=np.int32),
        "nested": [{"x": (np.float64(0.1), -np.inf)}],
        "path": tmp_path,
        3: "int key",
    }
    p = tmp_path / "m.json"
    write_json(obj, p)
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert '\n  "nan": null' in text  # indent 2
    data = json.loads(text)
    assert data["nan"] is None and data["inf"] is None and data["np_nan"] is None
    assert data["np_float"] == 1.5 and isinstance(data["np_float"], float)
    assert data["np_int"] == 7 and isinstance(data["np_int"], int)
    assert data["np_bool"] is True
    assert data["arr"] == [[1.0, None], [None, -2.5]]
    assert data["int_arr"] == [0, 1, 2]
    assert data["nested"] == [{"x": [0.1, None]}]
    assert data["path"] == str(tmp_path)
    assert data["3"] == "int key"


def test_write_json_serialisation_error_leaves_old_file(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    write_json({"a": 1}, p)
    with pytest.raises(TypeError):
        write_json({"a": 2, "bad": object()}, p)
    assert json.loads(p.read_text()) == {"a": 1}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["m.json"]


def test_prepare_output_dir(tmp_path: Path) -> None:
    out = prepare_output_dir(tmp_path / "a" / "b")
    assert out == tmp_path / "a" / "b"
    assert (out / "figures").is_dir()
    (out / "keep.txt").write_text("x")
    assert prepare_output_dir(str(out)) == out
    assert (out / "keep.txt").read_text() == "x"
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(NotADirectoryError):
        prepare_output_dir(f)


def test_csv_is_streamed_in_chunks_byte_for_byte(tmp_path: Path, monkeypatch) -> None:
    """The writer formats a chunk of rows at a time (its memory stays that of a chunk):
    any chunk size writes the same bytes, and a bad code in a late chunk is refused
    before anything is written."""
    import slungload.analysis.io as io_mod

    ts = make_timeseries()
    whole = tmp_path / "whole.csv"
    write_timeseries_csv(ts, whole)
    monkeypatch.setattr(io_mod, "CSV_CHUNK_ROWS", 7)
    chunked = tmp_path / "chunked.csv"
    write_timeseries_csv(ts, chunked)
    assert chunked.read_bytes() == whole.read_bytes()
    bad = dict(ts)
    bad["mode"] = ts["mode"].copy()
    bad["mode"][-1] = 5
    with pytest.raises(ValueError, match="unknown codes"):
        write_timeseries_csv(bad, tmp_path / "bad.csv")
    assert not (tmp_path / "bad.csv").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
