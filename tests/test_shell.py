"""The shell's helpers: the compile cache's housekeeping and the progress bar."""

from __future__ import annotations

import io
import os
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console

from slungload import _numba_cache as nc
from slungload._progress import progress_bar

DAY = 86400.0


def _cache(root: Path, key: int, age_days: float, now: float, marker: bool = True) -> Path:
    """A fake cache ``slungload-<16 hex>`` last used ``age_days`` ago."""
    d = root / f"slungload-{key:016x}"
    (d / "simulation_x").mkdir(parents=True)
    (d / "simulation_x" / "kernel.fly_loop-1.py311.nbi").write_bytes(b"")
    t = now - age_days * DAY
    if marker:
        (d / nc.MARKER).touch()
        os.utime(d / nc.MARKER, (t, t))
    os.utime(d, (t, t))
    return d


def test_prune_removes_only_stale_caches_beyond_the_newest(tmp_path):
    now = time.time()
    current = _cache(tmp_path, 1, 100.0, now)  # in use, however old
    recent = _cache(tmp_path, 2, 1.0, now)
    old = [_cache(tmp_path, 10 + i, 20.0 + i, now) for i in range(4)]
    unmarked = _cache(tmp_path, 99, 30.0, now, marker=False)  # made before the marker
    removed = nc.prune_stale(tmp_path, keep=current, now=now)
    # kept: current, recent and the newest stale one (KEEP = 3 in all)
    assert sorted(removed) == sorted(old[1:] + [unmarked])
    assert current.exists() and recent.exists() and old[0].exists()
    assert not any(p.exists() for p in old[1:] + [unmarked])


def test_prune_touches_nothing_but_its_own_caches(tmp_path):
    # a NUMBA_CACHE_DIR shared with other files: look-alikes of every kind stay
    now = time.time()
    current = _cache(tmp_path, 1, 0.0, now)
    ancient = now - 400 * DAY
    lookalikes = [tmp_path / "slungload-mc", tmp_path / "slungload-paper-checkout"]
    lookalikes.append(tmp_path / f"slungload-{7:016x}")  # the name, but no cache in it
    for d in lookalikes:
        (d / "data").mkdir(parents=True)
        (d / "data" / "runs.csv").write_text("x\n")
        os.utime(d, (ancient, ancient))
    f = tmp_path / f"slungload-{8:016x}"
    f.write_text("a file")
    os.utime(f, (ancient, ancient))
    assert nc.prune_stale(tmp_path, keep=current, now=now) == []
    assert all(d.exists() for d in lookalikes) and f.exists()


def test_prune_keeps_what_was_used_recently_up_to_a_count(tmp_path):
    now = time.time()
    dirs = [_cache(tmp_path, i, 0.1 * i, now) for i in range(nc.MAX_KEEP + 3)]
    removed = nc.prune_stale(tmp_path, keep=dirs[-1], now=now)  # the oldest is in use
    # kept: the one in use and the MAX_KEEP - 1 most recently used
    assert sorted(removed) == sorted(dirs[nc.MAX_KEEP - 1 : -1])
    assert all(d.exists() for d in dirs[: nc.MAX_KEEP - 1] + [dirs[-1]])


def test_kernels_cached_and_the_first_run_notice(tmp_path, monkeypatch):
    assert not nc.kernels_cached(tmp_path)
    # the index of the flight loop, for this source (wherever installed) and this Python
    sub = tmp_path / "slungload_simulation"
    sub.mkdir()
    py = f"py{sys.version_info.major}{sys.version_info.minor}"
    (sub / "kernel.fly_loop-1.py27.nbi").write_bytes(b"")  # another Python's
    assert not nc.kernels_cached(tmp_path)
    (sub / f"kernel.fly_loop-1.{py}.nbi").write_bytes(b"")
    assert nc.kernels_cached(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setattr(nc, "CACHE_DIR", empty)
    notice = nc.first_run_notice()
    assert notice is not None and "compiling" in notice and str(empty) in notice
    assert "not writable" not in notice
    monkeypatch.setattr(nc, "CACHE_DIR", tmp_path / "missing")  # could not be made
    assert "not writable" in nc.first_run_notice()
    monkeypatch.setattr(nc, "CACHE_DIR", tmp_path)
    assert nc.first_run_notice() is None


@pytest.mark.slow
def test_a_copy_of_the_package_elsewhere_uses_the_same_compile_cache(tmp_path):
    """The cache is keyed by the package's source, not by where it is installed: the
    same files imported from another directory (a regular install beside an editable
    one) load the compiled flight loop instead of compiling it again."""
    import shutil
    import subprocess

    pkg = Path(nc.__file__).resolve().parent
    shutil.copytree(pkg, tmp_path / "slungload", ignore=shutil.ignore_patterns("__pycache__"))
    code = (
        "import slungload, sys\n"
        "from slungload import default_mission, fly\n"
        "from slungload.simulation import kernel as kn\n"
        "fly(default_mission().with_updates({'integration.stop_time': 0.05}))\n"
        "print(slungload.__file__, sum(kn.fly_loop.stats.cache_misses.values()),"
        " sum(kn.fly_loop.stats.cache_hits.values()))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(nc.CACHE_DIR.parent)}
    here = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert here.returncode == 0, here.stderr  # (compiles it if this session has not)
    env["PYTHONPATH"] = str(tmp_path)
    there = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert there.returncode == 0, there.stderr
    path, misses, hits = there.stdout.split()
    assert Path(path).resolve() == (tmp_path / "slungload" / "__init__.py").resolve()
    assert (int(misses), int(hits) > 0) == (0, True)


def test_the_cache_in_use_is_marked_at_import():
    assert (nc.CACHE_DIR / nc.MARKER).is_file()
    assert time.time() - (nc.CACHE_DIR / nc.MARKER).stat().st_mtime < 3600.0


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
    # the count and the field's value as last set (not the template's "-")
    assert "tuning" in text and "10/10" in text and "best 0.125" in text, text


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


SIGTERM_SCRIPT = """
import os, signal, sys, time
from pathlib import Path
from slungload.analysis.io import atomic_output
if sys.argv[2] == "handler":
    from slungload.cli.options import exit_on_sigterm
    exit_on_sigterm()
with atomic_output(Path(sys.argv[1])) as tmp:
    tmp.write_bytes(b"half a video")
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(30)
"""


def test_sigterm_during_an_atomic_write_leaves_no_temporary_file(tmp_path):
    """With the commands' handler, SIGTERM mid-write exits 143 and removes the temporary
    file, the old output untouched; without it (Python's default) the file stays."""
    import subprocess

    for mode, code, left in (("handler", 143, 1), ("default", -15, 2)):
        d = tmp_path / mode
        d.mkdir()
        (d / "flight.mp4").write_bytes(b"old")
        r = subprocess.run(
            [sys.executable, "-c", SIGTERM_SCRIPT, str(d / "flight.mp4"), mode],
            capture_output=True, timeout=120,
        )  # fmt: skip
        assert r.returncode == code, r.stderr
        assert len(list(d.iterdir())) == left
        assert (d / "flight.mp4").read_bytes() == b"old"


def test_a_terminated_study_exits_143_with_the_resume_hint(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from slungload.cli import app
    from slungload.cli.options import Terminated
    from slungload.study import montecarlo

    def stopped(*args: object, **kw: object) -> None:
        raise Terminated(143)

    monkeypatch.setattr(montecarlo, "run_study", stopped)
    r = CliRunner().invoke(app, ["montecarlo", "--n", "2", "--out", str(tmp_path / "mc")])
    assert r.exit_code == 143, r.output
    # stopped before the study began (no study record): nothing to resume
    assert "interrupted: nothing was written" in r.stderr

    def begun(study: object, n: int, out: object, *args: object, **kw: object) -> None:
        from pathlib import Path

        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "study.json").write_text("{}")
        raise Terminated(143)

    monkeypatch.setattr(montecarlo, "run_study", begun)
    r = CliRunner().invoke(app, ["montecarlo", "--n", "2", "--out", str(tmp_path / "mc2")])
    assert r.exit_code == 143, r.output
    assert "interrupted: finished runs are kept" in r.stderr


def test_an_unwritable_cache_falls_back_to_the_temporary_directory(monkeypatch):
    """Issue 18: with an unwritable cache and home, every command failed at import
    ("cannot cache function 'fma': no locator available"). A cache directory that takes
    no files is replaced by one in the temporary directory (a compile per boot)."""
    import tempfile
    from pathlib import Path

    import numba

    from slungload import _numba_cache

    before = numba.config.CACHE_DIR
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/proc/slungload-nowhere")  # no one writes there
    try:
        target = _numba_cache.configure()
        assert Path(tempfile.gettempdir()) in target.parents
        assert target.name.startswith("slungload-") and target.is_dir()
    finally:
        numba.config.CACHE_DIR = before
