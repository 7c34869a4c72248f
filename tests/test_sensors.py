"""Sensor delay and noise: seeded, repeatable, and what the controller sees."""

from __future__ import annotations

import numpy as np

from slungload import default_mission, fly
from slungload.models import layout as ly
from slungload.models.sensors import measure, start_sensors
from slungload.simulation.packing import settings_vector


def test_delay_returns_the_state_of_n_periods_ago():
    m = default_mission().with_updates({"sensors.delay": 0.003})
    S = settings_vector(m, "design")
    assert S[ly.S_DELAY] == 3
    x0 = np.zeros(ly.NX)
    buf = start_sensors(x0, S)
    seen = []
    for tick in range(8):
        x = np.full(ly.NX, float(tick))
        seen.append(measure(x, buf, tick, S)[0])
    assert seen == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_noise_has_the_set_spread_keeps_rotations_proper_and_repeats_with_the_seed():
    m = default_mission().with_updates(
        {"sensors.noise_position": 0.01, "sensors.noise_attitude": 0.02, "sensors.seed": 7}
    )
    S = settings_vector(m, "design")
    x = np.zeros(ly.NX)
    x[ly.ROT : ly.ROT + 9] = np.eye(3).ravel()

    def draw():
        buf = start_sensors(x, S)
        return np.array([measure(x, buf, k, S) for k in range(4000)])

    a, b = draw(), draw()
    np.testing.assert_array_equal(a, b)
    assert abs(np.std(a[:, ly.RQ]) - 0.01) < 0.001
    assert np.all(a[:, ly.VQ] == 0.0)  # no velocity noise set
    R = a[123, ly.ROT : ly.ROT + 9].reshape(3, 3)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1) < 1e-12
    # R = exp(hat(n)) with n ~ N(0, 0.02² I) rad: the rotation vectors have that spread
    from scipy.spatial.transform import Rotation

    rv = Rotation.from_matrix(a[:, ly.ROT : ly.ROT + 9].reshape(-1, 3, 3)).as_rotvec()
    np.testing.assert_allclose(np.std(rv, axis=0), 0.02, rtol=0.05)
    assert np.all(np.abs(np.mean(rv, axis=0)) < 0.002)
    S2 = settings_vector(m.with_updates({"sensors.seed": 8}), "design")
    buf = start_sensors(x, S2)
    assert not np.array_equal(measure(x, buf, 0, S2), a[0])


def test_noisy_delayed_flight_is_repeatable_and_worse_than_the_clean_one(paper_flight):
    m = default_mission().with_updates(
        {"sensors.delay": 0.001, "sensors.noise_position": 0.001, "sensors.noise_rate": 0.01}
    )
    r1, r2 = fly(m), fly(m)
    assert r1.ok
    np.testing.assert_array_equal(r1.log, r2.log)
    e_clean = paper_flight.metrics()["transport"]["max_load_error_m"]
    e_noisy = r1.metrics()["transport"]["max_load_error_m"]
    assert e_noisy > 10 * e_clean
    assert e_noisy < 0.1  # still flies the mission


def test_published_transport_attitude_gains_do_not_survive_a_two_millisecond_delay():
    """A finding, pinned: Table 2 read as K/epsilon (k_psi_R = 281) loses the attitude
    loop to a 2 ms sensor delay; read as k (28.1) it survives 4 ms."""
    fast = fly(default_mission().with_updates({"sensors.delay": 0.002}))
    slow = fly(default_mission().with_updates({"sensors.delay": 0.004, "gains.table_values": "k"}))
    assert fast.status != "ok" or fast.metrics()["transport"]["max_load_error_m"] > 0.25
    assert slow.ok and slow.metrics()["transport"]["max_load_error_m"] < 0.01
