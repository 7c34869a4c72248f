"""Hostile input, seeded (issue 18): every case ends as a one-line error (exit 2) or a
clean run (exit 0, or 1 with its one-line report), never a traceback, a hang or a
memory error. The cases run through the ``slungload`` command in a worker process
(tests/fuzz_worker.py) under a memory cap, each under a time cap."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from slungload.config import default_mission

SEED = 18
FIELD_CASES = 330
MEMORY_CAP = 8 * 2**30  # bytes of address space for the worker (the budget is 4 GB)
TIME_CAP_S = 120

BAD_VALUES: list[object] = [
    "x", True, [1.0, 2.0], {"a": 1}, float("nan"), float("inf"), float("-inf"), 1e308,
    -1e308, 5e-324, 0, -1, 10**19, -(10**19), 1e-9, 1e9, "", [],
]  # fmt: skip


def leaves(d: dict, prefix: tuple = ()) -> list[tuple]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out += leaves(v, (*prefix, k))
        else:
            out.append((*prefix, k))
    return out


def plain(m) -> dict:
    """The mission as a TOML-writable dict (tuples as lists, no None)."""
    return json.loads(json.dumps(m.model_dump(exclude_none=True)))


def field_cases(tmp: Path, n: int, rng: np.random.Generator) -> list[dict]:
    base = plain(default_mission())
    paths = leaves(base)
    combos = [(p, i) for p in paths for i in range(len(BAD_VALUES))]
    picks = rng.choice(len(combos), size=min(n, len(combos)), replace=False)
    cases = []
    for j in picks:
        path, i = combos[int(j)]
        d = copy.deepcopy(base)
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = BAD_VALUES[i]
        f = tmp / f"field-{j}.toml"
        f.write_bytes(tomli_w.dumps(d).encode())
        name = ".".join(path) + f" = {BAD_VALUES[i]!r}"
        cases.append(mission_case(name, f, tmp))
    return cases


def mission_case(name: str, f: Path, tmp: Path) -> dict:
    out = tmp / "out" / str(abs(hash(name)))
    argv = ["run", "--mission", str(f), "--model", "design", "--no-figures", "--quiet"]
    return {"name": name, "argv": [*argv, "--out", str(out)]}


def structural_cases(tmp: Path) -> list[dict]:
    files: dict[str, bytes | None] = {
        "empty file": b"",
        "binary garbage": bytes(range(256)) * 4,
        "invalid utf-8": b"[load]\nmass = 0.1 # \xff\xfe\n",
        "array nested 5000 deep": b"x = " + b"[" * 5000 + b"]" * 5000,
        "table nested 300 deep": "".join(f"[{'.'.join(['a'] * k)}]\n" for k in (300,)).encode(),
        "2 MB of comments": b"# " + b"x" * 2_000_000 + b"\n",
        "duplicate key": b"[load]\nmass = 0.1\nmass = 0.2\n",
        "unknown section": b"[nosuch]\nx = 1\n",
        "unknown key": b"[load]\nweight = 1.0\n",
        "top-level value": b"x = 1\n",
        "a section as a value": b"load = 3\n",
        "controller os:abort": b'[controller]\nname = "os:abort"\n',
        "controller signal:pause": b'[controller]\nname = "signal:pause"\n',
        "controller builtins:exit": b'[controller]\nname = "builtins:exit"\n',
        "controller 100k name": b'[controller]\nname = "' + b"a" * 100_000 + b':X"\n',
        "gust sample 1e-9": b"[wind]\ngust_wind_speed = 2.0\nsample_period = 1e-9\n",
        "gust sample 5e-324": b"[wind]\ngust_wind_speed = 2.0\nsample_period = 5e-324\n",
        "substeps 1e6": b"[integration]\nsubsteps = 1000000\n",
        "hold 4900": b"[transport]\nhold = 4900.0\n",
        "huge gains": b"[gains.transport]\nk_E_psi_L = 1e308\n",
        "fault at nan": b"[motor_fault]\nrotor = 1\nthrust_loss = 0.3\ntime = nan\n",
        "seed 2**64": b"[wind]\nseed = 18446744073709551616\n",
        "load under the surface": b"[load]\nposition = [0.0, 0.0, -1.0]\n",
        "cable of 1e-300": b"[cable]\nlength = 1e-300\n",
    }
    cases = []
    for name, data in files.items():
        f = tmp / f"struct-{len(cases)}.toml"
        f.write_bytes(data)
        cases.append(mission_case(name, f, tmp))
    fifo = tmp / "fifo.toml"
    os.mkfifo(fifo)
    for name, path in (
        ("a FIFO", fifo),
        ("a directory", tmp),
        ("/dev/zero", Path("/dev/zero")),
        ("a missing file", tmp / "nosuch.toml"),
    ):
        cases.append(mission_case(name, path, tmp))
    return cases


def argument_cases(tmp: Path) -> list[dict]:
    o = str(tmp / "args-out")
    mc = ["montecarlo", "--model", "design", "--no-figures", "--quiet", "--out", o]
    run = ["run", "--model", "design", "--no-figures", "--quiet"]
    argvs = {
        "n 1e10": [*mc, "--n", "10000000000"],
        "n 0": [*mc, "--n", "0"],
        "seed 23 digits": [*mc, "--seed", "12345678901234567890123"],
        "seed -1": [*mc, "--seed", "-1"],
        "jobs 0": [*mc, "--jobs", "0"],
        "backend foo": [*mc, "--backend", "foo"],
        "scheduler without dask backend": [*mc, "--scheduler", "tcp://localhost:1"],
        "model foo": [*run, "--model", "foo", "--out", o],
        "gains /dev/zero": [*run, "--gains", "/dev/zero", "--out", o],
        "gains missing": [*run, "--gains", "nosuch-set", "--out", o],
        "out empty": [*run, "--out", ""],
        "out under a file": [*run, "--out", "/dev/null/x"],
        "out 300 bytes": [*run, "--out", str(tmp / ("x" * 300))],
        "replay not a run": [*run, "--replay", str(tmp), "--out", o],
        "margins slow": ["margins", "--model", "slow"],
        "animate missing": ["animate", str(tmp / "nosuch")],
        "unknown command": ["nosuch"],
        "unknown option": ["run", "--nosuch"],
    }
    return [{"name": k, "argv": v} for k, v in argvs.items()]


@pytest.mark.slow
def test_hostile_input_ends_in_one_line_or_a_clean_run(tmp_path):
    rng = np.random.default_rng(SEED)
    cases = [
        *field_cases(tmp_path, FIELD_CASES, rng),
        *structural_cases(tmp_path),
        *argument_cases(tmp_path),
    ]
    assert len(cases) >= 300
    cases_file, results_file = tmp_path / "cases.json", tmp_path / "results.json"
    cases_file.write_text(json.dumps(cases))
    env = {**os.environ, "SLUNGLOAD_LOG_DIR": str(tmp_path)}
    env.pop("SLUNGLOAD_ALLOW_CODE", None)
    worker = Path(__file__).with_name("fuzz_worker.py")
    subprocess.run(
        [sys.executable, str(worker), str(cases_file), str(results_file), str(MEMORY_CAP),
         str(TIME_CAP_S)],
        check=True, timeout=3600, env=env, cwd=tmp_path,
    )  # fmt: skip
    results = json.loads(results_file.read_text())
    assert len(results) == len(cases)
    bad = []
    for r in results:
        lines = [x for x in r["stderr"].splitlines() if x.strip()]
        if r["code"] not in (0, 1, 2) or "Traceback" in r["stderr"]:
            bad.append((r["name"], r["code"], r["stderr"][-300:]))
        elif r["code"] == 2 and not (len(lines) == 1 and lines[0].startswith("error:")):
            bad.append((r["name"], "not one line", r["stderr"][-300:]))
        elif r["code"] == 1 and not any(x.startswith("run stopped:") for x in lines):
            bad.append((r["name"], "exit 1 without its report", r["stderr"][-300:]))
    counts = {c: sum(r["code"] == c for r in results) for c in (0, 1, 2)}
    (tmp_path / "summary.json").write_text(json.dumps({"cases": len(results), **counts}))
    print(f"fuzz: {len(results)} cases, exit 0/1/2: {counts}, bad: {len(bad)}")
    assert not bad, bad[:10]
    assert not list(tmp_path.glob("slungload-error-*.log"))
