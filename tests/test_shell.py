"""The shell's helpers: the compile cache's housekeeping and the progress bar."""

from __future__ import annotations

import io
import os
import time
from pathlib import Path

from rich.console import Console

from slungload import _numba_cache as nc
from slungload._progress import progress_bar

DAY = 86400.0


def _cache(root: Path, name: str, age_days: float, now: float) -> Path:
    d = root / f"slungload-{name}"
    (d / "simulation_x").mkdir(parents=True)
    (d / "simulation_x" / "kernel.fly_loop-1.py311.nbi").write_bytes(b"")
    t = now - age_days * DAY
    os.utime(d, (t, t))
    return d


def test_prune_removes_only_stale_caches_beyond_the_newest(tmp_path):
    now = time.time()
    current = _cache(tmp_path, "current", 100.0, now)  # in use, however old
    recent = _cache(tmp_path, "recent", 1.0, now)
    old = [_cache(tmp_path, f"old{i}", 20.0 + i, now) for i in range(4)]
    other = tmp_path / "not-ours"
    other.mkdir()
    os.utime(other, (now - 400 * DAY, now - 400 * DAY))
    removed = nc.prune_stale(tmp_path, keep=current, now=now)
    # kept: current, recent and the newest stale one (KEEP = 3 in all)
    assert sorted(removed) == sorted(old[1:])
    assert current.exists() and recent.exists() and old[0].exists() and other.exists()
    assert not any(p.exists() for p in old[1:])


def test_prune_keeps_what_was_used_recently_up_to_a_count(tmp_path):
    now = time.time()
    dirs = [_cache(tmp_path, f"v{i:02d}", 0.1 * i, now) for i in range(nc.MAX_KEEP + 3)]
    removed = nc.prune_stale(tmp_path, keep=dirs[-1], now=now)  # the oldest is in use
    # kept: the one in use and the MAX_KEEP - 1 most recently used
    assert sorted(removed) == sorted(dirs[nc.MAX_KEEP - 1 : -1])
    assert all(d.exists() for d in dirs[: nc.MAX_KEEP - 1] + [dirs[-1]])


def test_kernels_cached_and_the_first_run_notice(tmp_path, monkeypatch):
    assert not nc.kernels_cached(tmp_path)
    d = _cache(tmp_path, "v", 0.0, time.time())
    assert nc.kernels_cached(d)
    monkeypatch.setattr(nc, "CACHE_DIR", tmp_path / "empty")
    (tmp_path / "empty").mkdir()
    notice = nc.first_run_notice()
    assert notice is not None and "compiling" in notice and str(tmp_path / "empty") in notice
    monkeypatch.setattr(nc, "CACHE_DIR", d)
    assert nc.first_run_notice() is None


def _console(terminal: bool) -> tuple[Console, io.StringIO]:
    buf = io.StringIO()
    return Console(file=buf, force_terminal=terminal, width=100), buf


def test_progress_bar_on_a_terminal_counts_and_shows_fields(monkeypatch):
    monkeypatch.setattr(nc, "first_run_notice", lambda: None)
    con, buf = _console(True)
    detail = "best {task.fields[best]}"
    with progress_bar(con, "tuning", 10, count=True, detail=detail, best="-") as up:
        assert up is not None
        up(3, best="0.125")
        up(10, total=10)
    text = buf.getvalue()
    assert "tuning" in text and "best" in text


def test_no_bar_when_quiet_or_not_a_terminal_and_the_notice_unless_quiet(monkeypatch):
    monkeypatch.setattr(nc, "first_run_notice", lambda: "compiling the simulation kernels: X")
    con, buf = _console(False)
    with progress_bar(con, "flying", 1.0) as up:
        assert up is None
    assert "compiling the simulation kernels" in buf.getvalue()
    con, buf = _console(True)
    with progress_bar(con, "flying", 1.0, quiet=True) as up:
        assert up is None
    assert buf.getvalue() == ""
