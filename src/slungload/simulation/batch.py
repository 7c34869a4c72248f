"""Fly many missions at once on the compiled fast path, on all cores.

The compiled kernel releases the GIL, so a pool of threads runs one flight per core
with no copies of the model or pickling; each flight owns its arrays, and a batch
gives exactly the results the single runs give (tests/test_batch.py).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from slungload._checks import is_int
from slungload.config import Mission, MissionError, load_start_error
from slungload.simulation.mission import FlightResult, flight_error, fly
from slungload.simulation.stepper import ControllerError


def fly_batch(
    missions: Sequence[Mission],
    model: str = "design",
    jobs: int | None = None,
    plants: Sequence[Mission | None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    reduce: Callable[[FlightResult], Any] | None = None,
) -> list[Any]:
    """Fly every mission of ``missions`` on ``model``; results in the same order.

    A flight that diverges is returned with its status; it does not stop the others.
    Every mission's start is checked before the first flight.

    Parameters
    ----------
    missions : sequence of Mission
        The missions to fly.
    model : {"design", "os4", "slow"}, optional
        Plant model of every flight (as in :func:`slungload.fly`). Default: ``"design"``.
    jobs : int or None, optional
        Worker threads. Default: None, the number of cores.
    plants : sequence of (Mission or None), or None, optional
        Per-mission plant parameters (see :func:`slungload.fly`), one entry per mission.
        Default: None (each mission is its own plant).
    progress : callable or None, optional
        ``progress(done, total)`` (numbers of flights) is called as flights finish.
        Default: None.
    reduce : callable or None, optional
        ``reduce(result)``, if given, is applied in the worker to each
        :class:`FlightResult` and its value kept instead (so a batch of thousands need not
        hold every log in memory). Default: None.

    Returns
    -------
    list
        One entry per mission, in the order of ``missions``: its :class:`FlightResult`
        (times in s, log in SI units), or ``reduce``'s value of it.

    Raises
    ------
    ~slungload.simulation.stepper.ControllerError
        A controller of the interface that fails (an invalid command) stops the batch, the
        error naming the flight's index.
    """
    n = len(missions)
    if plants is not None and len(plants) != n:
        raise ValueError(f"plants: must have one entry per mission ({n}), got {len(plants)}")
    # every entry before the first flight, not when its turn comes
    for i, m in enumerate(missions):
        if not isinstance(m, Mission):
            raise TypeError(f"missions[{i}]: must be a slungload Mission (got {type(m).__name__})")
    for i, p in enumerate(plants or ()):
        if p is not None and not isinstance(p, Mission):
            raise TypeError(f"plants[{i}]: must be a Mission or None (got {type(p).__name__})")
    for i, m in enumerate(missions):  # what each flight needs; a plant brings the start
        p = None if plants is None else plants[i]
        if p is not None and (msg := load_start_error(p)):
            raise MissionError(f"plants[{i}]: {msg}")
        if msg := flight_error(m, model, start=p is None):
            raise MissionError(f"missions[{i}]: {msg}")
    if jobs is not None and not is_int(jobs):
        raise TypeError(f"jobs: must be an int or None (got {jobs!r})")
    if jobs is None:
        jobs = os.cpu_count() or 1
    if jobs < 1:
        raise ValueError(f"jobs: must be >= 1 (got {jobs})")
    results: list[Any] = [None] * n

    def one(i: int) -> None:
        try:
            r = fly(missions[i], model=model, plant=None if plants is None else plants[i])
        except ControllerError as e:  # say which flight, in a batch of thousands
            raise ControllerError(f"missions[{i}]: {e}") from e
        results[i] = r if reduce is None else reduce(r)

    if jobs == 1 or n <= 1:
        # in the caller's thread: a pool's start and hand-offs cost more than a short
        # flight (a 1 s rollout on OS4 takes about 1 ms)
        for i in range(n):
            one(i)
            if progress is not None:
                progress(i + 1, n)
        return results
    with ThreadPoolExecutor(max_workers=min(jobs, n)) as pool:
        try:
            for done, _ in enumerate(pool.map(one, range(n)), start=1):
                if progress is not None:
                    progress(done, n)
        except BaseException:  # Ctrl-C, SIGTERM: the flights under way stop too
            from slungload.simulation.mission import stop_flights

            pool.shutdown(wait=False, cancel_futures=True)
            stop_flights()
            raise
    return results
