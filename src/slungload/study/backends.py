"""Where a study's runs fly: threads on this machine (:func:`local_backend`) or a Dask
cluster (:func:`dask_backend`), each yielding rows as runs finish."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Any

from slungload._checks import install_hint
from slungload.study.runs import (
    Study,
    run_chunk,
    run_one,
)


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
