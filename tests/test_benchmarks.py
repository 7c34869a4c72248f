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


def test_bench_batch_runs():
    out = _run("bench_batch.py", "--n", "2", "--jobs", "1", "--model", "design")
    assert "design: 2 missions, 1 thread(s)" in out and "control periods/s" in out


def test_bench_gym_runs():
    pytest.importorskip("gymnasium")
    out = _run("bench_gym.py", "--steps", "20", "--repeat", "1", "--models", "design")
    assert "PickUpTransportEnv" in out and "vector env, 4 envs, 2 thread(s)" in out


def test_bench_all_runs_without_the_slow_parts(tmp_path):
    js = tmp_path / "r.json"
    out = _run(
        "bench_all.py", "--skip-cold", "--skip-peers", "--repeat", "1", "--sizes", "2",
        "--horizon", "0.05", "--jobs", "1", "--json", str(js),
    )  # fmt: skip
    assert "paper's mission:" in out and "batch of" in out
    assert js.is_file() and '"batch"' in js.read_text()
