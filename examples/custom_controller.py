"""Fly the paper's mission with a controller of your own.

    python examples/custom_controller.py

A controller is any object with ``command(obs) -> Command``, called once per control
period (1 ms) with the measured state and the active reference
(slungload.controllers.interface). This one is a plain PD position controller on the
quadrotor with a small-angle attitude PD: it knows nothing of the cable, yet it picks the
load up, because the pull path ends L above the load and the transport reference is
followed L above the load's path. Compare its metrics with the paper's controller's.

The same controller can be named in a mission file and flown by `slungload run` on the
design model, as here (``PYTHONPATH=examples slungload run --model design --mission
FILE``; on OS4, the command line's default model, this naive PD crashes in the pull):

    [controller]
    name = "custom_controller:NaivePD"      # module on PYTHONPATH : class
    options = { kp = 6.0, kd = 4.0 }
"""

from __future__ import annotations

import numpy as np

from slungload import default_mission, fly
from slungload.controllers.interface import Command, Observation
from slungload.simulation.stepper import fly_with


class NaivePD:
    """Quadrotor position PD (kp 1/s², kd 1/s) plus an attitude PD on the thrust
    direction (kR N m/rad, kW N m s/rad) and on the yaw rate."""

    def __init__(self, kp: float = 6.0, kd: float = 4.0, kR: float = 4.0, kW: float = 0.3):
        self.kp, self.kd, self.kR, self.kW = kp, kd, kR, kW

    def reset(self, mission) -> None:
        self.mQ = mission.quadrotor.mass + mission.load.mass  # carry the load's weight too
        self.g = mission.environment.gravity

    def command(self, obs: Observation) -> Command:
        if obs.ref_Q is not None:
            ref = obs.ref_Q
        else:  # transport: fly L above the load reference
            ref = obs.ref_L[:5].copy()
            ref[0, 2] += obs.mission.cable.length
        a = ref[2] - self.kp * (obs.r_Q - ref[0]) - self.kd * (obs.v_Q - ref[1])
        F = self.mQ * (a + np.array([0.0, 0.0, self.g]))
        b3 = F / np.linalg.norm(F)
        z = obs.R[:, 2]
        # rotate the body z axis towards b3: error in the body frame, small-angle PD
        e = obs.R.T @ np.cross(z, b3)
        torque = self.kR * e - self.kW * obs.Omega
        return Command(thrust=float(F @ z), torque=torque)


def main() -> None:
    m = default_mission()
    mine = fly_with(m, NaivePD(), model="design")
    paper = fly(m, model="design")
    for name, r in (("naive PD", mine), ("paper", paper)):
        t = r.metrics(conditions=False)["transport"]
        print(
            f"{name:9s}: {r.status}, max load error {1e3 * t['max_load_error_m']:.1f} mm, "
            f"final {1e3 * t['final_load_error_m']:.2f} mm, slack episodes {t['slack_episodes']}"
        )


if __name__ == "__main__":
    main()
