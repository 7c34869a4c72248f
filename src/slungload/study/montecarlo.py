"""Monte Carlo robustness studies: sample the uncertainties, fly, tabulate, summarise.

A study is the nominal mission (the controller's model, with its gains), a plant model,
a seed and a number of runs. Run ``i`` draws its uncertainties from
``numpy.random.default_rng([seed, i])``, so every run can be repeated on its own, in
any order, on any machine, and a study can be resumed or extended without redoing the
runs it has (:func:`run_study`). The distributions are the mission's ``[montecarlo]``
table (:class:`slungload.config.MonteCarlo`); what each uncertainty draws and changes
is one entry of :data:`slungload.study.uncertainties.UNCERTAINTIES`.

What the plant gets and the controller does not know: load mass, cable length, initial
load position, wind (steady, with a random horizontal direction, plus Dryden gusts)
with drag on load and airframe, motor time constants and a degraded rotor. What the
controller gets: sensor delay and noise.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from slungload._checks import install_hint, is_int
from slungload.config import Mission, MissionError, mission_to_toml
from slungload.study.uncertainties import (  # noqa: F401  (the study's names for them)
    FEEDS,
    INPUT_KEYS,
    INPUT_UNITS,
    UNCERTAINTIES,
    run_missions,
    sample_inputs,
)

if TYPE_CHECKING:
    from slungload.simulation.mission import FlightResult

#: Version of the row layout written to the checkpoint and tables.
STUDY_FORMAT = 1

#: Run metrics kept per row (dotted paths into :func:`FlightResult.metrics`).
METRIC_KEYS: tuple[str, ...] = (
    "t_final_s",
    "t_switch_s",
    "events",
    "max_rotor_speed_rad_s",
    "pull.t_taut_s",
    "pull.max_quad_error_m",
    "pull.rms_quad_error_m",
    "pull.max_rotor_speed_rad_s",
    "pull.longest_time_at_rotor_limit_s",
    "impact.speed_along_cable_m_s",
    "impact.energy_lost_J",
    "transport.max_load_error_m",
    "transport.rms_load_error_m",
    "transport.final_load_error_m",
    "transport.max_psi_L",
    "transport.max_psi_R",
    "transport.slack_episodes",
    "transport.landings",
    "transport.max_rotor_speed_rad_s",
    "transport.longest_time_at_rotor_limit_s",
    "transport.arrived_on_time",
)

#: the error columns of the rows that the summary gives percentiles of (values in m),
#: with the names the summary and the figures show them under
ERROR_LABELS: dict[str, str] = {
    "transport_final_load_error_m": "transport: final load error",
    "transport_max_load_error_m": "transport: max load error",
    "transport_rms_load_error_m": "transport: rms load error",
    "pull_max_quad_error_m": "pull: max quadrotor error",
}


def _col(key: str) -> str:
    return key.replace(".", "_")


#: All columns of a row, in order.
COLUMNS: tuple[str, ...] = (
    ("index", "seed", "status", "success", "failure")
    + INPUT_KEYS
    + tuple(_col(k) for k in METRIC_KEYS)
)


@dataclass(frozen=True)
class Study:
    """What identifies a study (a resumed study must match it exactly, except ``n``)."""

    mission: Mission  # nominal mission, gains included: the controller's model
    model: str  # plant model: os4, design, slow
    seed: int
    gain_set: str = "mission"

    def __post_init__(self) -> None:
        # checked here, before a study directory is made for it
        from slungload.simulation.packing import MODEL_IDS

        if not isinstance(self.mission, Mission):
            raise TypeError(f"mission: must be a slungload Mission (got {type(self.mission)})")
        if self.model not in MODEL_IDS:
            raise ValueError(f"model: must be one of {', '.join(MODEL_IDS)} (got {self.model!r})")
        if not is_int(self.seed) or self.seed < 0:
            raise ValueError(f"seed: must be a whole number >= 0 (got {self.seed!r})")
        if not isinstance(self.gain_set, str):
            raise TypeError(f"gain_set: must be a str (got {self.gain_set!r})")
        from slungload.simulation.mission import flight_error

        if msg := flight_error(self.mission, self.model):
            raise MissionError(f"mission: {msg}")

    def identity(self) -> dict[str, Any]:
        from slungload import __version__

        return {
            "format": STUDY_FORMAT,
            "model": self.model,
            "seed": self.seed,
            "gain_set": self.gain_set,
            "mission_toml": mission_to_toml(self.mission),
            "slungload_version": __version__,
        }


# ------------------------------------------------------------------ sampling


def _support(d: Any) -> tuple[float, ...]:
    """The values a distribution can take at its ends (its mean for a normal one)."""
    if d.kind == "fixed":
        return (d.value,)
    if d.kind in ("uniform", "loguniform"):
        return (d.low, d.high)
    return (d.mean,)


def support_error(m: Mission) -> str | None:
    """The message naming a distribution of ``m.montecarlo`` that makes no valid mission, else None.

    A distribution that reaches, at an end of its range, a value that makes no valid
    mission (every run there would be an invalid sample) is named in one line. Each is tried
    alone, the other quantities left as in the nominal mission; a normal distribution only
    at its mean; the fault's loss and time with a fault on rotor 1, if faults can happen.
    Checked before a study flies.

    Parameters
    ----------
    m : Mission
        The study's nominal mission, with its ``montecarlo`` distributions.

    Returns
    -------
    str or None
        The one-line message, or None if every distribution's ends make valid missions.
    """
    mc = m.montecarlo
    neutral = dict(sample_inputs(m, 0, 0))  # the raw draws: wind direction, seeds
    for keys, value, nominal in FEEDS.values():
        for k in keys:
            neutral[k] = value(m, nominal(m))
    neutral["fault_rotor"] = 0
    for name, (keys, value, _) in FEEDS.items():
        is_fault = name.startswith("fault_")
        if is_fault and mc.fault_probability == 0.0:
            continue
        d = getattr(mc, name)
        for v in _support(d):
            inputs = dict(neutral)
            if is_fault:
                # the other fault input at a value that is always valid, so that an error
                # is the distribution's under test (it named the other one)
                inputs.update(fault_rotor=1, fault_thrust_loss=0.5, fault_time=0.0)
            for k in keys:
                inputs[k] = value(m, v)
            try:
                run_missions(m, inputs)
            except MissionError as e:
                return (
                    f"montecarlo.{name}: its {d.kind} distribution reaches {v:g}, which makes "
                    f"no valid mission ({e})"
                )
    return None


# ------------------------------------------------------------------ one run


def _get(d: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        d = d.get(part) if isinstance(d, dict) else None  # type: ignore[assignment]
    return d


def run_one(m: Mission, model: str, seed: int, index: int) -> dict[str, Any]:
    """Fly run ``index`` of the study and return its row (:data:`COLUMNS`).

    Never raises for a bad sample or a failed flight: the row says so in ``status``.

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    index : int
        The run to fly.

    Returns
    -------
    dict
        The run's row (columns :data:`COLUMNS`; units in the column names' suffixes, ``_m``,
        ``_s``, ``_rad_s``, ...).

    Raises
    ------
    StudyInterrupted
        If the flight was stopped with the study (no row to keep).
    """
    from slungload.simulation.mission import fly
    from slungload.simulation.stepper import ControllerError

    inputs = sample_inputs(m, seed, index)
    row: dict[str, Any] = {"index": index, "seed": seed}
    row.update(inputs)
    try:
        flown, plant = run_missions(m, inputs)
    except MissionError as e:
        row.update(status="invalid sample", success=False, failure=str(e))
        for k in METRIC_KEYS:
            row[_col(k)] = None
        return row
    try:
        result = fly(flown, model=model, plant=plant)
    except ControllerError as e:  # a user controller's invalid command, in this run only
        row.update(status="controller error", success=False, failure=str(e))
        for k in METRIC_KEYS:
            row[_col(k)] = None
        return row
    if result.status == "interrupted":  # stopped with the study: no row to keep
        raise StudyInterrupted(f"run {index} was stopped with the study")
    met = result.metrics(conditions=False)
    row["status"] = result.status
    row["failure"] = "" if result.ok else result.failure_report()
    for k in METRIC_KEYS:
        v = _get(met, k)
        row[_col(k)] = float(v) if isinstance(v, float | np.floating) else v
    row["success"] = succeeded(met, m)
    return row


def succeeded(metrics: dict[str, Any], m: Mission) -> bool:
    """The study's rule for a run's success, from its :func:`FlightResult.metrics`.

    Status ``ok``, arrived on time, final load error below
    ``m.montecarlo.success_final_error``.

    Parameters
    ----------
    metrics : dict
        The run's metrics (:func:`slungload.analysis.metrics.compute_metrics`).
    m : Mission
        The study's nominal mission, with ``montecarlo.success_final_error`` (m).

    Returns
    -------
    bool
        Whether the run succeeded.
    """
    transport = metrics.get("transport") or {}
    fe = transport.get("final_load_error_m")
    return bool(
        metrics.get("status") == "ok"
        and transport.get("arrived_on_time")
        and fe is not None
        and fe < m.montecarlo.success_final_error
    )


def sampled_missions(m: Mission, seed: int, n: int) -> list[tuple[int, Mission, Mission]]:
    """``(index, flown, plant)`` of runs ``0 .. n-1`` of the study seeded ``seed``.

    The missions come from :func:`sample_inputs` and :func:`run_missions`, leaving out the
    samples that are not valid missions: the same plants for every gain set flown on them.

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    seed : int
        The study's seed.
    n : int
        Number of runs: runs ``0 .. n-1``.

    Returns
    -------
    list of tuple of (int, Mission, Mission)
        ``(index, flown, plant)`` of each valid sample, by index.
    """
    out = []
    for i in range(n):
        try:
            flown, plant = run_missions(m, sample_inputs(m, seed, i))
        except MissionError:
            continue
        out.append((i, flown, plant))
    return out


def run_chunk(m: Mission, model: str, seed: int, indices: Sequence[int]) -> list[dict[str, Any]]:
    """Rows of ``indices``, in order (the unit of work sent to a Dask worker).

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    indices : sequence of int
        The runs to fly.

    Returns
    -------
    list of dict
        The runs' rows (:func:`run_one`), in the order of ``indices``.
    """
    return [run_one(m, model, seed, i) for i in indices]


def replay(m: Mission, model: str, seed: int, index: int) -> FlightResult:
    """Fly run ``index`` again and return its :class:`FlightResult` (for plots).

    Parameters
    ----------
    m : Mission
        The study's nominal mission.
    model : {"os4", "design", "slow"}
        Plant model.
    seed : int
        The study's seed.
    index : int
        The run to fly again.

    Returns
    -------
    FlightResult
        The run's flight (times in s, log in SI units).
    """
    from slungload.simulation.mission import fly

    flown, plant = run_missions(m, sample_inputs(m, seed, index))
    return fly(flown, model=model, plant=plant)


# ------------------------------------------------------------------ backends


def local_backend(
    study: Study, indices: Sequence[int], jobs: int, on_row: Callable[[dict[str, Any]], None]
) -> None:
    """Fly on this machine: ``jobs`` threads (the compiled kernel releases the GIL).

    Parameters
    ----------
    study : Study
        The study.
    indices : sequence of int
        The runs to fly.
    jobs : int
        Number of worker threads.
    on_row : callable
        ``on_row(row)``, called with each run's row as it finishes.
    """
    m, model, seed = study.mission, study.model, study.seed
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(run_one, m, model, seed, i) for i in indices]
        try:
            for fut in as_completed(futures):
                on_row(fut.result())
        except BaseException:
            for f in futures:
                f.cancel()
            from slungload.simulation.mission import stop_flights

            stop_flights()  # the flights under way end within a control period
            raise


class StudyInterrupted(RuntimeError):
    """A run stopped because the study was interrupted (its row is not recorded)."""


class SchedulerUnreachable(ValueError):
    """The Dask scheduler's address is malformed or nobody answers there."""


#: the address schemes of a Dask scheduler a study may name (``tls``: the certificates
#: come from Dask's own configuration, ``distributed.comm.tls``)
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def connect(scheduler: str, timeout_s: float = 20.0) -> Any:
    """A ``dask.distributed.Client`` of the cluster at ``scheduler``.

    The address is ``tcp://HOST:PORT``, ``tls://``, ``ws://`` or ``wss://``. The connection
    and the handshake together must finish within ``timeout_s``, so that a port where
    something else listens does not hang. TLS settings (``tls://``) are Dask's own
    configuration (``distributed.comm.tls.ca-file``, ``...client.cert``,
    ``...client.key``: a ``~/.config/dask/*.yaml`` file or
    ``DASK_DISTRIBUTED__COMM__TLS__...`` variables).

    Parameters
    ----------
    scheduler : str
        The scheduler's address.
    timeout_s : float, optional
        How long to wait for a Dask scheduler to answer (s). Default: 20.0.

    Returns
    -------
    dask.distributed.Client
        The connected client.

    Raises
    ------
    SchedulerUnreachable
        Naming ``--scheduler``, if the address is malformed or of another scheme, or if no
        Dask scheduler has answered within ``timeout_s``.
    RuntimeError
        If dask.distributed is not installed.
    """
    try:
        from dask.distributed import Client
        from distributed.comm import parse_address
        from distributed.comm.addressing import parse_host_port
    except ImportError as e:  # pragma: no cover - depends on the install
        raise RuntimeError(f"--backend dask needs dask.distributed: {install_hint('dask')}") from e
    try:
        scheme, location = parse_address(scheduler)
        if scheme not in SCHEDULER_SCHEMES:
            raise ValueError(f"scheme {scheme!r}; accepted: {', '.join(SCHEDULER_SCHEMES)}")
        host, port = parse_host_port(location)
        if not host or not port or not 0 < int(port) < 65536:
            raise ValueError("it needs a host and a port of 1 .. 65535")
    except (ValueError, TypeError) as e:
        raise SchedulerUnreachable(
            f"--scheduler: {scheduler!r} is not an address like tcp://HOST:PORT ({e})"
        ) from None
    box: dict[str, Any] = {}

    def attempt() -> None:
        try:
            box["client"] = Client(scheduler, timeout=f"{timeout_s}s")
        except Exception as e:  # handed back below, whatever the transport raised
            box["error"] = e

    th = threading.Thread(target=attempt, name="slungload-dask-connect", daemon=True)
    th.start()
    th.join(timeout_s + 2.0)  # (Client's own timeout covers the connection only)
    if "client" in box:
        return box["client"]
    e = box.get("error")
    why = f"{type(e).__name__}: {e}" if e is not None else f"no handshake in {timeout_s:g} s"
    raise SchedulerUnreachable(
        f"--scheduler: no Dask scheduler answers at {scheduler} ({why})"
    ) from None


class NoWorkers(RuntimeError):
    """The cluster has had no worker for longer than the study waits."""


#: how long a study waits with no worker in its cluster before it stops (s)
NO_WORKER_TIMEOUT_S = 60.0


def dask_backend(
    study: Study,
    indices: Sequence[int],
    client: Any,
    on_row: Callable[[dict[str, Any]], None],
    chunk: int = 8,
    no_worker_timeout_s: float = NO_WORKER_TIMEOUT_S,
) -> None:
    """Send the runs, in chunks of ``chunk``, to the Dask cluster of ``client``.

    The client is one of :func:`connect`. Needs the ``dask`` extra here and slungload on
    the workers.

    Parameters
    ----------
    study : Study
        The study.
    indices : sequence of int
        The runs to fly.
    client : dask.distributed.Client
        The cluster's client (:func:`connect`).
    on_row : callable
        ``on_row(row)``, called with each run's row as it arrives.
    chunk : int, optional
        Runs per unit of work sent to a worker. Default: 8.
    no_worker_timeout_s : float, optional
        How long the cluster may have no worker before the study stops (s). Default:
        :data:`NO_WORKER_TIMEOUT_S` (60 s).

    Raises
    ------
    NoWorkers
        When the cluster has had no worker for ``no_worker_timeout_s`` seconds (the rows
        received are kept).
    """
    from dask.distributed import as_completed as dask_completed

    m, model, seed = study.mission, study.model, study.seed
    chunks = [list(indices[i : i + chunk]) for i in range(0, len(indices), chunk)]
    futures = [
        client.submit(run_chunk, m, model, seed, c, pure=False, key=f"slungload-{c[0]}")
        for c in chunks
    ]
    pending = dask_completed(futures, timeout=None)
    alone_since: float | None = None
    while True:
        batch = pending.next_batch(block=False)
        for fut in batch:
            for row in fut.result():
                on_row(row)
        if pending.is_empty():
            return
        if not batch:
            # a cluster whose workers have all gone would wait forever: stop, resumable
            workers = len(client.scheduler_info().get("workers", {}))
            now = time.monotonic()
            if workers:
                alone_since = None
            elif alone_since is None:
                alone_since = now
            elif now - alone_since > no_worker_timeout_s:
                raise NoWorkers(
                    f"the Dask cluster has had no worker for {no_worker_timeout_s:g} s; the"
                    " finished runs are kept: start workers and run the same command again"
                )
            time.sleep(0.2)


# ------------------------------------------------------------------ the study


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


# ------------------------------------------------------------------ summary


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate ``k / n`` (scipy's ``binomtest``).

    Parameters
    ----------
    k : int
        Number of successes.
    n : int
        Number of runs.
    confidence : float, optional
        The confidence level. Default: 0.95.

    Returns
    -------
    tuple of (float, float)
        The interval's low and high ends (rates, 0 .. 1).
    """
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


PERCENTILES = (50, 90, 95, 99)


def _percentiles(values: Iterable[Any]) -> dict[str, float | int | None]:
    a = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if a.size == 0:
        return {"runs": 0, **{f"p{p}": None for p in PERCENTILES}, "max": None}
    out: dict[str, float | int | None] = {"runs": int(a.size)}
    for p in PERCENTILES:
        out[f"p{p}"] = float(np.percentile(a, p))
    out["max"] = float(a.max())
    return out


def summarise(rows: Sequence[dict[str, Any]], study: Study) -> dict[str, Any]:
    """Summarise a study's rows: success rate, statuses, errors, sensitivities.

    Parameters
    ----------
    rows : sequence of dict
        The study's rows (as :func:`run_study` returns them).
    study : Study
        The study the rows belong to.

    Returns
    -------
    dict
        Success rate (Wilson 95 % interval), status counts, error percentiles (m), and
        each varied input's rank correlation with the final load error (failures ranked
        worst), with the success rate in each quarter of its range: where the controller
        breaks.
    """
    from scipy.stats import spearmanr

    n = len(rows)
    k = sum(1 for r in rows if r["success"])
    lo, hi = wilson_interval(k, n)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    errors = {key: _percentiles(r[key] for r in rows) for key in ERROR_LABELS}
    # failures rank above every success
    fe = np.array(
        [
            r["transport_final_load_error_m"]
            if r["success"] and r["transport_final_load_error_m"] is not None
            else np.inf
            for r in rows
        ],
        float,
    )
    big = np.nanmax(np.where(np.isfinite(fe), fe, np.nan)) if np.isfinite(fe).any() else 1.0
    fe_rank = np.where(np.isfinite(fe), fe, 10.0 * big + 1.0)
    ok = np.array([bool(r["success"]) for r in rows])
    sensitivity: dict[str, Any] = {}
    for key in INPUT_KEYS:
        if key.endswith("_seed"):
            continue
        x = np.array([float(r[key]) for r in rows])
        if n < 4 or np.ptp(x) == 0.0:
            continue
        rho = spearmanr(x, fe_rank).statistic if np.ptp(fe_rank) > 0 else float("nan")
        edges = np.quantile(x, [0.0, 0.25, 0.5, 0.75, 1.0])
        bins = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 3)
        quarters = []
        for b in range(4):
            sel = bins == b
            quarters.append(
                {
                    "from": float(edges[b]),
                    "to": float(edges[b + 1]),
                    "runs": int(sel.sum()),
                    "success_rate": float(ok[sel].mean()) if sel.any() else None,
                }
            )
        sensitivity[key] = {
            "unit": INPUT_UNITS[key],
            "spearman_vs_final_error": float(rho) if np.isfinite(rho) else None,
            "quarters": quarters,
        }
    order = sorted(
        range(n),
        key=lambda i: (
            rows[i]["success"],
            -(fe_rank[i]),
        ),
    )
    worst = [int(rows[i]["index"]) for i in order[: min(5, n)]]
    return {
        "model": study.model,
        "gain_set": study.gain_set,
        "seed": study.seed,
        "runs": n,
        "successes": k,
        "success_rate": k / n if n else None,
        "success_rate_ci95": [lo, hi],
        "success_rule": (
            "status ok, arrived on time, final load error < "
            f"{study.mission.montecarlo.success_final_error} m"
        ),
        "statuses": statuses,
        "errors_m": errors,
        "sensitivity": sensitivity,
        "worst_runs": worst,
    }


def summary_markdown(s: dict[str, Any]) -> str:
    """The summary as a short Markdown report.

    Parameters
    ----------
    s : dict
        The summary of :func:`summarise`.

    Returns
    -------
    str
        The report (errors in mm).
    """
    lo, hi = s["success_rate_ci95"]
    lines = [
        f"# Monte Carlo study: {s['runs']} runs, {s['model']} model, gains {s['gain_set']}, "
        f"seed {s['seed']}",
        "",
        f"Success: {s['successes']}/{s['runs']} = {100 * s['success_rate']:.1f} % "
        f"(95 % Wilson interval {100 * lo:.1f} .. {100 * hi:.1f} %); rule: {s['success_rule']}.",
        "",
        "Statuses: " + ", ".join(f"{k}: {v}" for k, v in sorted(s["statuses"].items())),
        "",
        "| error (mm) | runs | p50 | p90 | p95 | p99 | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, p in s["errors_m"].items():

        def mm(v: Any) -> str:
            return "-" if v is None else f"{1e3 * v:.3g}"

        lines.append(
            f"| {ERROR_LABELS.get(key, key)} | {p['runs']} | {mm(p['p50'])} | {mm(p['p90'])} | "
            f"{mm(p['p95'])} | {mm(p['p99'])} | {mm(p['max'])} |"
        )
    lines += [
        "",
        "Sensitivity (Spearman rank correlation of each input with the final load error,"
        " failures ranked worst; success rate by quarter of the input's range):",
        "",
        "| input | rho | success by quarter (low -> high) |",
        "|---|---|---|",
    ]
    items = sorted(
        s["sensitivity"].items(),
        key=lambda kv: -abs(kv[1]["spearman_vs_final_error"] or 0.0),
    )
    for key, v in items:
        rho = v["spearman_vs_final_error"]
        qs = " / ".join(
            "-" if q["success_rate"] is None else f"{100 * q['success_rate']:.0f} %"
            for q in v["quarters"]
        )
        unit = f" ({v['unit']})" if v["unit"] else ""
        rng = f"{v['quarters'][0]['from']:.3g} .. {v['quarters'][-1]['to']:.3g}{unit}"
        lines.append(f"| {key} [{rng}] | {'-' if rho is None else f'{rho:+.2f}'} | {qs} |")
    lines += ["", f"Worst runs (index): {', '.join(map(str, s['worst_runs']))}", ""]
    return "\n".join(lines)


def parquet_available() -> bool:
    """Whether pyarrow, which writes ``runs.parquet``, is installed.

    It comes with the ``parquet`` extra: ``pip install "slungload[parquet]"``.

    Returns
    -------
    bool
        Whether pyarrow can be imported.
    """
    import importlib.util

    try:
        return importlib.util.find_spec("pyarrow") is not None
    except (ImportError, ValueError):
        return False


def write_tables(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``runs.csv`` and, with pyarrow installed, ``runs.parquet``, each written atomically.

    Each has one row per run, :data:`COLUMNS`; pyarrow: :func:`parquet_available`. Without
    pyarrow an older ``runs.parquet`` in ``out`` is removed, since it would no longer match.

    Parameters
    ----------
    rows : sequence of dict
        The runs' rows.
    out : pathlib.Path
        The study's directory.

    Returns
    -------
    list of pathlib.Path
        The paths written.
    """
    import csv
    import io

    from slungload.analysis.io import atomic_write_bytes

    paths = []
    if parquet_available():
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = {c: [r.get(c) for r in rows] for c in COLUMNS}
        sink = pa.BufferOutputStream()
        pq.write_table(pa.table(cols), sink)
        paths.append(atomic_write_bytes(out / "runs.parquet", sink.getvalue().to_pybytes()))
    else:
        (out / "runs.parquet").unlink(missing_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else _csv_value(r.get(c)) for c in COLUMNS])
    paths.append(atomic_write_bytes(out / "runs.csv", buf.getvalue().encode("utf-8")))
    return paths


def _csv_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)
