"""A batch gives exactly the single runs' results, uses threads, and survives failures."""

from __future__ import annotations

import numpy as np

from slungload import default_mission, fly
from slungload.simulation.batch import fly_batch


def test_batch_equals_single_runs_bit_for_bit():
    base = default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.0, 0.0, 1.5]}
    )
    missions = [base.with_updates({"load.mass": mass}) for mass in (0.05, 0.1, 0.2, 0.3)]
    batch = fly_batch(missions, jobs=2)
    for m, r in zip(missions, batch, strict=True):
        single = fly(m)
        np.testing.assert_array_equal(r.log, single.log)
        assert r.mission == m
    # different inputs really gave different flights
    assert not np.array_equal(batch[0].log[-1], batch[3].log[-1])


def test_a_diverging_run_in_a_batch_is_reported_and_does_not_stop_the_others():
    base = default_mission().with_updates(
        {"pull.duration": 3.0, "transport.duration": 3.0, "transport.target": [0.0, 0.0, 1.5]}
    )
    bad = default_mission().with_updates(
        {"gains.transport.k_p": 1e6, "integration.control_period": 0.05}
    )
    done = []
    out = fly_batch([base, bad, base], jobs=2, progress=lambda i, n: done.append((i, n)))
    assert out[0].ok and out[2].ok
    assert not out[1].ok and out[1].status in ("diverged", "chattering")
    assert done[-1] == (3, 3)
