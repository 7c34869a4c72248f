"""A batch gives exactly the single runs' results, uses threads, and survives failures."""

from __future__ import annotations

import numpy as np
import pytest

from slungload import default_mission, fly
from slungload.simulation.batch import fly_batch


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
    assert not out[1].ok and out[1].status in ("diverged", "chattering", "crashed")
    assert done[-1] == (3, 3)


def test_reduce_keeps_only_what_it_returns_in_mission_order():
    base = default_mission().with_updates(
        {"pull.duration": 2.0, "transport.duration": 2.0, "transport.target": [0.0, 0.0, 1.5]}
    )
    missions = [base.with_updates({"load.mass": mass}) for mass in (0.05, 0.3, 0.1)]
    finals = fly_batch(missions, jobs=2, reduce=lambda r: (r.mission.load.mass, r.log[-1]))
    assert [f[0] for f in finals] == [0.05, 0.3, 0.1]
    for (_, last), m in zip(finals, missions, strict=True):
        np.testing.assert_array_equal(last, fly(m).log[-1])  # the whole final row
    assert not np.array_equal(finals[0][1], finals[1][1])  # and they differ by mission


def test_stop_time_ends_the_run_there_with_the_full_runs_prefix():
    base = default_mission().with_updates(
        {"pull.duration": 2.0, "transport.duration": 2.0, "transport.target": [0.0, 0.0, 1.5]}
    )
    full = fly(base)
    cut = fly(base.with_updates({"integration.stop_time": 2.5}))
    assert cut.ok and cut.t_final == 2.5
    n = cut.log.shape[0] - 1  # the last row is the closing one at t = 2.5
    np.testing.assert_array_equal(cut.log[:n], full.log[:n])
    assert full.log[n, 0] == 2.5


def test_one_job_flies_in_the_callers_thread_with_the_same_results():
    import threading

    base = default_mission().with_updates({"integration.stop_time": 1.0})
    missions = [base.with_updates({"load.mass": mass}) for mass in (0.05, 0.2)]
    seen = []

    def keep(r):
        seen.append(threading.get_ident())
        return r.log

    done = []
    one = fly_batch(missions, jobs=1, reduce=keep, progress=lambda i, n: done.append((i, n)))
    assert set(seen) == {threading.get_ident()} and done == [(1, 2), (2, 2)]
    seen.clear()
    two = fly_batch(missions, jobs=2, reduce=keep)
    assert threading.get_ident() not in seen  # the pool's threads flew them
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_bad_job_count_is_refused_before_anything_flies():
    import pytest

    flown = []
    for jobs in (0, -1):
        with pytest.raises(ValueError, match="jobs: must be >= 1"):
            fly_batch([default_mission()], jobs=jobs, reduce=flown.append)
    assert flown == []


def test_every_entry_is_checked_before_the_first_flight():
    import pytest

    flown = []
    m = default_mission().with_updates({"integration.stop_time": 0.1})
    with pytest.raises(TypeError, match=r"missions\[2\]: must be a slungload Mission"):
        fly_batch([m, m, "x"], jobs=1, reduce=flown.append)
    with pytest.raises(TypeError, match=r"plants\[1\]: must be a Mission or None"):
        fly_batch([m, m], jobs=1, plants=[None, {}], reduce=flown.append)
    with pytest.raises(TypeError, match="jobs: must be an int"):
        fly_batch([m], jobs="2", reduce=flown.append)
    air = m.with_updates({"load.position": [-0.5, -0.2, 0.5]})  # a start that cannot fly
    with pytest.raises(ValueError, match=r"plants\[2\]: load.position: the load starts"):
        fly_batch([m, m, m], jobs=1, plants=[None, None, air], reduce=flown.append)
    with pytest.raises(ValueError, match=r"missions\[1\]: load.position: the load starts"):
        fly_batch([m, air], jobs=1, reduce=flown.append)
    assert flown == []


class NaNAfter:
    """A controller of the interface that breaks down at t = 0.05 s."""

    def command(self, obs):
        from slungload.controllers.interface import Command

        U = 0.65 * 9.81 if obs.t < 0.05 else float("nan")
        return Command(thrust=U, torque=[0.0, 0.0, 0.0]) if U == U else {"thrust": U}


@pytest.mark.slow
def test_a_failing_controller_names_its_flight_in_the_batch(monkeypatch):
    import pytest

    monkeypatch.setenv("SLUNGLOAD_ALLOW_CODE", "1")  # (its own module:Class controller)

    from slungload.simulation.stepper import ControllerError

    m = default_mission().with_updates({"integration.stop_time": 0.1})
    bad = m.with_updates({"controller.name": "test_batch:NaNAfter"})
    with pytest.raises(ControllerError, match=r"missions\[2\]: "):
        fly_batch([m, m, bad, m], jobs=1)
