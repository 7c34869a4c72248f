"""The benchmark scripts still run (tiny sizes; they print figures and assert nothing,
so what is checked here is that they work, not how fast anything is)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script: str, *args: str) -> str:
    r = subprocess.run(
        [sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


@pytest.mark.slow
def test_bench_batch_runs():
    out = _run("bench_batch.py", "--n", "2", "--jobs", "1", "--model", "design")
    assert "design: 2 missions, 1 thread(s)" in out and "control periods/s" in out


@pytest.mark.slow
def test_bench_gym_runs():
    pytest.importorskip("gymnasium")
    out = _run(
        "bench_gym.py", "--steps", "20", "--repeat", "1", "--models", "design", "--envs", "8",
        "--seconds", "0.2",
    )  # fmt: skip
    assert "PickUpTransportEnv" in out and "vector env, 4 envs, 2 thread(s)" in out
    assert "make_vec, 8 envs, 2 thread(s), a[0] = 0.02" in out and "control periods/s" in out


@pytest.mark.slow
def test_bench_all_runs_without_the_slow_parts(tmp_path):
    js = tmp_path / "r.json"
    out = _run(
        "bench_all.py", "--skip-cold", "--skip-peers", "--repeat", "1", "--sizes", "2",
        "--horizon", "0.05", "--jobs", "1", "--json", str(js),
    )  # fmt: skip
    assert "paper's mission:" in out and "batch of" in out
    assert js.is_file() and '"batch"' in js.read_text()


def _can_profile() -> bool:
    """perf and gdb are there, and may sample and attach to a sibling process."""
    import os
    import shutil

    if shutil.which("perf") is None or shutil.which("gdb") is None:
        return False
    if os.geteuid() == 0:
        return True

    def setting(name: str, default: int) -> int:
        try:
            return int(Path("/proc/sys/kernel", name).read_text())
        except (OSError, ValueError):
            return default

    return setting("perf_event_paranoid", 3) <= 2 and setting("yama/ptrace_scope", 0) == 0


@pytest.mark.slow
@pytest.mark.skipif(not _can_profile(), reason="needs perf and gdb, and the right to use them")
def test_profile_kernel_names_the_compiled_functions():
    out = _run("profile_kernel.py", "--model", "design", "--horizon", "0.2", "--seconds", "1")
    shares = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] == "%":
            shares[parts[2]] = float(parts[0])
    # the kernel's loop and the plant's derivative are compiled functions of their own
    # (gdb named the sampled addresses), and they take a real share of the time
    assert shares.get("slungload.simulation.kernel.fly_loop", 0.0) > 5.0, out
    assert shares.get("slungload.models.plant.rhs_into", 0.0) > 2.0, out
    assert sum(shares.values()) <= 100.5


@pytest.mark.slow
def test_compile_cost_prints_the_generated_codes_cost():
    out = _run("compile_cost.py", "--skip-mission", "--sizes", "20", "--split", "1", "2")
    rows = [line.split() for line in out.splitlines() if line.strip().endswith("ns")]
    # one row per (size, split): 20 statements in 1 and in 2 functions, each compiled
    # for real in a child of its own (a positive time per statement)
    assert [(r[0], r[1]) for r in rows] == [("20", "1"), ("20", "2")], out
    assert all(float(r[r.index("ms") - 1]) > 0.0 for r in rows)
    r = subprocess.run(
        [sys.executable, str(BENCH / "compile_cost.py"), "--sizes", "0"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode != 0 and "--sizes: must be whole numbers >= 1" in r.stderr


@pytest.mark.slow
def test_bench_team_runs():
    out = _run("bench_team.py", "--n", "2", "--horizon", "0.2")
    for model in ("slow", "design"):
        for method in ("compiled", "dop853"):
            assert f"{model} ({method}): 2 vehicles" in out, out
        assert f"{model}: compiled against dop853, the bodies' positions differ by" in out
    assert "x real time" in out
    out = _run("bench_team.py", "--n", "2", "--horizon", "0.2", "--models", "slow",
               "--montecarlo", "2", "--jobs", "1")  # fmt: skip
    assert "slow: team study, 2 runs in 1 processes" in out and "runs/hour" in out
