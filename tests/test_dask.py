"""The Dask backend's edges (issue 18): addresses checked before connecting, a port
where something else listens refused within the timeout, and a study whose cluster has
lost every worker stopped with a status instead of waiting forever."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from slungload import default_mission
from slungload.study.montecarlo import (
    NoWorkers,
    SchedulerUnreachable,
    Study,
    connect,
    dask_backend,
)

distributed = pytest.importorskip("dask.distributed")


@pytest.mark.parametrize(
    "address",
    ["inproc://x", "http://127.0.0.1:8786", "tls://127.0.0.1", "tcp://:8786", "tcp://host:99999"],
)
def test_addresses_of_another_kind_are_refused_before_connecting(address):
    t0 = time.monotonic()
    with pytest.raises(SchedulerUnreachable, match="--scheduler: .* is not an address like"):
        connect(address, timeout_s=30.0)
    assert time.monotonic() - t0 < 1.0  # nothing was tried


@pytest.mark.slow
def test_a_port_that_is_not_a_dask_scheduler_is_refused_within_the_timeout():
    """A server that accepts connections and never speaks Dask's protocol: the
    handshake would hang; the study gives up after the timeout."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    port = srv.getsockname()[1]
    held = []

    def accept():
        while True:
            try:
                held.append(srv.accept()[0])  # accepted, never answered
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    t0 = time.monotonic()
    try:
        with pytest.raises(SchedulerUnreachable, match="no Dask scheduler answers"):
            connect(f"tcp://127.0.0.1:{port}", timeout_s=1.0)
    finally:
        srv.close()
        for c in held:
            c.close()
    assert time.monotonic() - t0 < 6.0


@pytest.mark.slow
def test_a_cluster_without_workers_stops_the_study_with_a_status():
    m = default_mission().with_updates({"transport.hold": 200.0})
    study = Study(mission=m, model="design", seed=1, gain_set="paper")
    rows = []
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        client.wait_for_workers(1)

        def retire():
            time.sleep(1.0)
            cluster.scale(0)  # every worker gone, the runs still to fly pending

        threading.Thread(target=retire, daemon=True).start()
        t0 = time.monotonic()
        with pytest.raises(NoWorkers, match="no worker for 2 s"):
            dask_backend(study, list(range(40)), client, rows.append, chunk=1,
                         no_worker_timeout_s=2.0)  # fmt: skip
        assert time.monotonic() - t0 < 60.0
