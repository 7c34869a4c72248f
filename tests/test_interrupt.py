"""SIGTERM and Ctrl-C stop a command inside a long compiled flight too, keep what is
whole, and exit 143 or 130 (issue 18). How fast (0.6-0.7 s on this machine) is measured
and reported in docs/reliability.md; the tests only ask for well before the flight's
end."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.config import mission_to_toml
from slungload.simulation.mission import stop_flights

EXE = str(Path(sys.executable).with_name("slungload"))


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    """The compiled core in the cache first: a cold compile is not what is timed here."""
    r = subprocess.run([EXE, "mission"], capture_output=True, timeout=600)
    assert r.returncode == 0
    fly(default_mission().with_updates({"pull.duration": 2.0, "transport.duration": 1.0}))


def long_mission(tmp_path: Path) -> Path:
    """A design-model flight of about ten seconds of compiled work (a 1000 s hold)."""
    f = tmp_path / "long.toml"
    f.write_text(mission_to_toml(default_mission().with_updates({"transport.hold": 1000.0})))
    return f


def stop_after(
    cmd: list[str], delay_s: float, sig: int, started: Path | None = None
) -> tuple[int, float, str]:
    """Signal the command ``delay_s`` after it starts (after the file ``started``
    appears, if given: a loaded machine may still be importing at a fixed delay)."""
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if started is not None:
        t_end = time.monotonic() + 120.0
        while not started.exists() and time.monotonic() < t_end and p.poll() is None:
            time.sleep(0.05)
    time.sleep(delay_s)
    assert p.poll() is None, p.stderr.read()  # still flying when the signal comes
    t0 = time.monotonic()
    p.send_signal(sig)
    p.wait(timeout=30)
    return p.returncode, time.monotonic() - t0, p.stderr.read()


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
@pytest.mark.parametrize("quiet", [True, False])
def test_a_long_flight_stops_within_a_second(tmp_path, sig, code, quiet):
    out = tmp_path / "run"
    cmd = [EXE, "run", "--mission", str(long_mission(tmp_path)), "--model", "design",
           "--no-figures", "--out", str(out), *(["--quiet"] if quiet else [])]  # fmt: skip
    rc, took, err = stop_after(cmd, 3.0, sig, started=tmp_path / ".run.lock")
    assert rc == code, err
    # well before the flight's own end (about 10 s of compiled work remain): stopped,
    # not waited for (how fast is measured, not asserted: docs/reliability.md)
    assert took < 5.0, took
    assert "Traceback" not in err
    assert not out.exists()  # nothing half-written: the run had not been written yet
    assert [e.name for e in tmp_path.iterdir() if e.name.startswith(".run.")] in (
        [],
        [".run.lock"],
    )


@pytest.mark.slow
def test_a_study_stops_within_a_second_and_records_no_stopped_run(tmp_path):
    f = long_mission(tmp_path)
    out = tmp_path / "study"
    cmd = [EXE, "montecarlo", "--mission", str(f), "--model", "design", "--n", "3",
           "--jobs", "2", "--seed", "3", "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    rc, took, err = stop_after(cmd, 2.0, signal.SIGTERM, started=out / "study.json")
    assert rc == 143 and took < 5.0, (rc, took, err)  # (each run: about 10 s)
    assert "resume" in err
    rows = (out / "runs.jsonl").read_text().splitlines() if (out / "runs.jsonl").exists() else []
    assert all(json.loads(r)["status"] != "interrupted" for r in rows)  # none recorded


def test_stop_flights_ends_a_running_flight_as_interrupted():
    """The mechanism: a flight in a worker thread, asked to stop, ends at the end of its
    current control period with status "interrupted", its log whole to there."""
    from concurrent.futures import ThreadPoolExecutor

    m = default_mission().with_updates({"transport.hold": 300.0})
    with ThreadPoolExecutor(1) as pool:
        fut = pool.submit(fly, m)
        for _ in range(200):  # until the worker's flight has registered
            time.sleep(0.01)
            if stop_flights():
                break
        r = fut.result(timeout=60)
    assert r.status == "interrupted"
    assert r.t_final < m.longest_flight_s
    t = r.timeseries()["t"]
    assert np.all(np.diff(t) >= 0.0) and t[-1] == pytest.approx(r.t_final)
    assert np.all(np.isfinite(r.log[:, 4:40]))


def test_a_signal_whose_exception_was_lost_still_stops_the_next_flight():
    """A signal handler's exception raised while a finalizer runs (numba compiling) is
    dropped by Python; the handler has also asked every flight to stop, and one that
    starts afterwards stops at once (the command then exits as signalled)."""
    from slungload.simulation import mission as ms

    try:
        ms.stop_flights(lock=False)  # what the commands' handlers do
        r = fly(default_mission())
        assert r.status == "interrupted"
        assert r.t_final <= default_mission().integration.control_period + 1e-12
    finally:
        ms._STOP_REQUESTED[0] = False
    assert fly(default_mission().with_updates({"integration.stop_time": 0.1})).ok
