"""The code is ruff clean (lint and format, the rules of pyproject.toml), so CI holds it
there: a change that is not fails here, not in a reviewer's eye."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = [p for p in ("src", "tests", "benchmarks", "studies", "examples") if (ROOT / p).is_dir()]


def _ruff(*args: str) -> subprocess.CompletedProcess:
    pytest.importorskip("ruff")  # a test extra
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, *PATHS], cwd=ROOT, capture_output=True, text=True
    )


def test_ruff_lint() -> None:
    r = _ruff("check", "--no-cache")
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_format() -> None:
    r = _ruff("format", "--check", "--no-cache")
    assert r.returncode == 0, r.stdout + r.stderr
