"""The run directory changes as one unit (issue 18, analysis.rundir): a kill leaves the
previous run or the new one, never a mix; a second writer is refused; a planted link's
target is untouched; a killed run's leftovers go at the next start."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from slungload.analysis.rundir import DirectoryLock, RunDirectory, lock_path
from slungload.config import default_mission, mission_to_toml

EXE = str(Path(sys.executable).with_name("slungload"))


def mission_file(tmp_path: Path, duration: float) -> Path:
    """A short design-model mission whose transport lasts ``duration`` s: the runs of
    two such files differ in every file they write."""
    m = default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": duration, "transport.target": [0, 0, 1.5]}
    )
    f = tmp_path / f"m{duration:g}.toml"
    f.write_text(mission_to_toml(m), encoding="utf-8")
    return f


def start(f: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [EXE, "run", "--mission", str(f), "--model", "design", "--out", str(out), "--quiet"]
    return subprocess.Popen(
        [*cmd, *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def which_run(out: Path) -> float:
    """The transport duration of the one run ``out`` holds; fails on a mix."""
    d = tomllib.loads((out / "mission.toml").read_text())["transport"]["duration"]
    metrics = json.loads((out / "metrics.json").read_text())
    t_last = float((out / "timeseries.csv").read_text().rstrip().rsplit("\n", 1)[1].split(",")[0])
    # all three files from the same flight: 3 s pull, d s transport
    assert metrics["t_final_s"] == pytest.approx(t_last)
    assert t_last == pytest.approx(3.0 + d, abs=0.01), (d, t_last)
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert len(figs) == 9, figs  # the figures whole, none from another run
    return d


@pytest.mark.slow
def test_a_kill_at_any_moment_leaves_one_whole_run(tmp_path):
    out = tmp_path / "run"
    old, new = mission_file(tmp_path, 2.0), mission_file(tmp_path, 2.5)
    p = start(old, out)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    t0 = time.monotonic()
    p = start(new, out)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    whole = time.monotonic() - t0  # how long a run takes here
    assert which_run(out) == 2.5
    rng = np.random.default_rng(18)
    seen = set()
    for i in range(8):
        f = (old, new)[i % 2]
        p = start(f, out)
        time.sleep(rng.uniform(0.3, 1.1) * whole)
        p.send_signal(signal.SIGKILL if i % 3 else signal.SIGTERM)
        p.wait(timeout=60)
        seen.add(which_run(out))  # one run, the previous or this one
    assert seen <= {2.0, 2.5}
    # the next start clears what the killed ones left; a finished run leaves nothing
    p = start(new, out)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    assert which_run(out) == 2.5
    left = sorted(e.name for e in tmp_path.iterdir() if e.name.startswith(".run."))
    assert left == [lock_path(out).name]
    assert not [e for e in out.iterdir() if e.name.startswith(".")]


def test_a_second_writer_is_refused_in_one_line(tmp_path):
    out = tmp_path / "run"
    lock = DirectoryLock(out)
    assert lock.acquire() is None
    try:
        r = subprocess.run(
            [EXE, "run", "--model", "design", "--out", str(out), "--no-figures", "--quiet"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert f"another slungload process (pid {os.getpid()})" in lines[0]
        assert not out.exists()  # nothing flown, nothing written
        study = tmp_path / "study"
        slock = DirectoryLock(study)
        assert slock.acquire() is None
        r = subprocess.run(
            [EXE, "montecarlo", "--model", "design", "--n", "2", "--out", str(study), "--quiet"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert r.returncode == 2 and "another slungload process" in r.stderr, r.stderr
        slock.release()
    finally:
        lock.release()
    assert RunDirectory(out).open() is None  # free again


def test_a_planted_link_is_replaced_not_written_through(tmp_path):
    from typer.testing import CliRunner

    from slungload.cli import app

    out = tmp_path / "run"
    out.mkdir()
    target = tmp_path / "precious.json"
    target.write_text("keep me")
    (out / "metrics.json").symlink_to(target)
    (out / "mission.toml").write_text("old")
    r = CliRunner().invoke(
        app, ["run", "--model", "design", "--out", str(out), "--no-figures", "--quiet"]
    )
    assert r.exit_code == 0, r.output
    assert target.read_text() == "keep me"
    assert not (out / "metrics.json").is_symlink()
    assert json.loads((out / "metrics.json").read_text())["status"] == "ok"


def test_leftovers_of_a_killed_run_and_a_half_swap_are_put_right(tmp_path):
    out = tmp_path / "run"
    # a kill between the two renames of the fallback swap: the previous run set aside
    aside = tmp_path / ".run.old-99999"
    aside.mkdir()
    (aside / "mission.toml").write_text("previous")
    staged = tmp_path / ".run.new-99998"  # a killed writer's staging directory
    staged.mkdir()
    (staged / "metrics.json").write_text("half")
    rd = RunDirectory(out)
    assert rd.open() is None
    try:
        assert (out / "mission.toml").read_text() == "previous"  # put back
        assert not staged.exists() and not aside.exists()
        (out / ".metrics.abc.tmp.json").write_text("half")  # an atomic write's temporary
    finally:
        rd.close()
    rd = RunDirectory(out)
    assert rd.open() is None
    rd.close()
    assert not (out / ".metrics.abc.tmp.json").exists()
    # files no run writes make the directory the user's: refused, untouched
    (out / "notes.txt").write_text("mine")
    msg = RunDirectory(out).open()
    assert msg is not None and "notes.txt" in msg
    assert (out / "notes.txt").read_text() == "mine"


def test_the_current_directory_is_not_a_run_directory(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from slungload.cli import app

    monkeypatch.chdir(tmp_path)
    for out in (".", "", str(tmp_path.parent)):
        r = CliRunner().invoke(app, ["run", "--model", "design", "--out", out, "--quiet"])
        assert r.exit_code == 2 and "current directory" in r.output, (out, r.output)
    assert list(tmp_path.iterdir()) == []
