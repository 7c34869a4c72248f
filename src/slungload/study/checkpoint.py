"""A study run to its directory: the checkpoint (``runs.jsonl``, one row per finished
run, appended and flushed), resuming and extending it, and refusing a directory that
holds another study (:func:`run_study`)."""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from slungload._checks import is_int
from slungload.study.backends import (
    connect,
    dask_backend,
    local_backend,
)
from slungload.study.runs import (
    Study,
)


class StudyMismatch(ValueError):
    """The output directory holds a different study."""


CHECKPOINT = "runs.jsonl"
STUDY_FILE = "study.json"


def read_checkpoint(path: Path) -> dict[int, dict[str, Any]]:
    """Rows already flown.

    A torn last line from an interruption is ignored, and so is a whole line that is not a
    row (its run is flown again; the rows after it are kept).

    Parameters
    ----------
    path : pathlib.Path
        The checkpoint file (``runs.jsonl``).

    Returns
    -------
    dict of int to dict
        The rows by run index; empty if the file does not exist.
    """
    rows: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return rows
    with path.open(encoding="utf-8", errors="replace") as f:
        for line in f:
            if not line.endswith("\n"):
                break  # torn write: the run is flown again
            try:
                row = json.loads(line)
                rows[int(row["index"])] = row
            except (json.JSONDecodeError, TypeError, KeyError, ValueError):
                continue
    return rows


def check_study_dir(out: Path, study: Study) -> None:
    """Raise :class:`StudyMismatch` if ``out`` holds another study.

    Parameters
    ----------
    out : pathlib.Path
        The study's directory.
    study : Study
        The study to be flown there.

    Raises
    ------
    StudyMismatch
        If ``out`` holds another study, or a study record that cannot be read.
    """
    f = out / STUDY_FILE
    if not f.exists():
        return
    try:
        have = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise StudyMismatch(
            f"--out: {f} cannot be read as a study record ({e}); choose another --out or delete it"
        ) from None
    if not isinstance(have, dict):
        raise StudyMismatch(f"--out: {f} is not a study record; choose another --out or delete it")
    want = study.identity()
    for key in ("format", "model", "seed", "gain_set", "mission_toml"):
        if have.get(key) != want[key]:
            what = "mission" if key == "mission_toml" else key
            raise StudyMismatch(
                f"--out: {out} holds another study (its {what} differs: "
                f"{have.get(key) if key != 'mission_toml' else '...'!s} vs "
                f"{want[key] if key != 'mission_toml' else '...'!s}); choose another --out "
                "or delete it"
            )


def _jsonable(row: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in row.items():
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


def run_study(
    study: Study,
    n: int,
    out: str | os.PathLike[str],
    jobs: int | None = None,
    backend: str = "local",
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Fly runs ``0 .. n-1`` of ``study`` (skipping those already in ``out``).

    Each finished run is appended to ``out/runs.jsonl`` at once, so an interrupted study
    resumes where it stopped.

    Parameters
    ----------
    study : Study
        The study: nominal mission, plant model, seed and gain set.
    n : int
        Number of runs (>= 1): runs ``0 .. n-1``.
    out : str or os.PathLike
        The study's directory; ``out/runs.jsonl`` holds the finished runs.
    jobs : int or None, optional
        Worker threads of the local backend (>= 1). Default: None, the number of cores.
    backend : {"local", "dask"}, optional
        Fly on this machine or on a Dask cluster. Default: ``"local"``.
    scheduler : str or None, optional
        The Dask scheduler's address (``tcp://HOST:PORT``), which the ``"dask"`` backend
        needs. Default: None.
    progress : callable or None, optional
        ``progress(done, total)`` (numbers of runs, those resumed included), called as
        runs finish. Default: None.

    Returns
    -------
    rows : list of dict
        The runs' rows (columns :data:`COLUMNS`), sorted by index; units in the column
        names' suffixes (``_m``, ``_s``, ``_rad_s``, ...).
    info : dict
        The counts (``flown_now``, ``resumed``) and the wall time of this call
        (``wall_s``, s).
    """
    if not isinstance(study, Study):
        raise TypeError(f"study: must be a Study (got {type(study).__name__})")
    if not is_int(n) or n < 1:
        raise ValueError(f"n: must be a whole number >= 1 (got {n!r})")
    if not isinstance(out, str | os.PathLike):
        raise TypeError(f"out: must be a path (got {out!r})")
    out = Path(out)
    if backend not in ("local", "dask"):
        raise ValueError(f"backend: must be local or dask (got {backend!r})")
    if backend == "dask" and not scheduler:
        raise ValueError("scheduler: the dask backend needs --scheduler ADDRESS")
    if jobs is not None and (not is_int(jobs) or jobs < 1):
        raise ValueError(f"jobs: must be an int >= 1 or None (got {jobs!r})")  # as fly_batch
    jobs = jobs or os.cpu_count() or 1
    # the cluster first: a scheduler that does not answer leaves no study behind
    client = connect(scheduler or "") if backend == "dask" else None
    try:
        return _run_study(study, n, out, jobs, client, progress)
    finally:
        if client is not None:
            client.close()


def _run_study(
    study: Study,
    n: int,
    out: Path,
    jobs: int,
    client: Any,
    progress: Callable[[int, int], None] | None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    from slungload.analysis.io import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    check_study_dir(out, study)
    if not (out / STUDY_FILE).exists():
        atomic_write_text(out / STUDY_FILE, json.dumps(study.identity(), indent=1) + "\n")
    ckpt = out / CHECKPOINT
    done = read_checkpoint(ckpt)
    _truncate_torn_tail(ckpt)
    todo = [i for i in range(n) if i not in done]
    lock = threading.Lock()
    count = [sum(1 for i in done if i < n)]
    if progress is not None:
        progress(count[0], n)
    t0 = time.perf_counter()
    with ckpt.open("a", encoding="utf-8") as f:

        def on_row(row: dict[str, Any]) -> None:
            clean = _jsonable(row)
            with lock:
                f.write(json.dumps(clean) + "\n")
                f.flush()
                done[int(clean["index"])] = clean
                count[0] += 1
                if progress is not None:
                    progress(count[0], n)

        if todo:
            if client is None:
                local_backend(study, todo, jobs, on_row)
            else:
                dask_backend(study, todo, client, on_row)
    wall = time.perf_counter() - t0
    rows = [done[i] for i in range(n)]
    info = {"flown_now": len(todo), "resumed": n - len(todo), "wall_s": wall}
    return rows, info


def _truncate_torn_tail(path: Path) -> None:
    """Drop a partial last line, so appended rows start on a line of their own."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        with path.open("r+b") as f:
            f.truncate(cut)
