"""The five reference flights that guard refactoring of the compiled core (issue 19's
gate): their logs, events and status must stay the same bit for bit.

``python tests/reference_flights.py`` prints the fingerprints and, with ``--write``,
stores them in ``tests/data/reference-flights.json``. Regenerate only for a change that
is meant to alter flights, and say so in its commit. The fingerprints are of this
project's build machine (numba compiles for the CPU it runs on: another CPU may round
differently, and the test then says so instead of passing).
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).parent / "data" / "reference-flights.json"


def missions() -> dict[str, tuple[Any, str]]:
    """name -> (mission, model): design and OS4, the paper's gains and tuned ones, one
    with wind, gusts, sensor noise and a rotor fault."""
    from slungload import default_mission
    from slungload.gainsets import load_gain_set, with_gains

    paper = default_mission()
    # os4-motor-aware, the motor-aware controller (the default on OS4 until session 18)
    os4 = with_gains(paper, load_gain_set("os4-motor-aware")).with_updates(
        {"flight": {"model": "os4", "gain_set": "os4-motor-aware"}}
    )
    return {
        "design-paper": (paper, "design"),
        "os4-paper": (paper.with_updates({"transport.duration": 10.0}), "os4"),
        "os4-tuned-integral": (with_gains(paper, load_gain_set("os4-tuned-integral")), "os4"),
        "os4-motor-aware": (os4, "os4"),
        "os4-motor-aware-wind-fault": (
            os4.with_updates(
                {
                    "wind.steady": [1.5, -0.5, 0.0],
                    "wind.gust_wind_speed": 2.0,
                    "sensors.noise_position": 0.001,
                    "sensors.noise_rate": 0.005,
                    "sensors.delay": 0.002,
                    "motor_fault.rotor": 2,
                    "motor_fault.thrust_loss": 0.2,
                    "motor_fault.time": 14.0,
                }
            ),
            "os4",
        ),
    }


def fingerprint(r: Any) -> dict[str, Any]:
    """The flight's status, sizes and the sha256 of its log and event rows."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(r.log).tobytes())
    for e in r.events:  # (the event table's times and kinds; its other columns are logged)
        h.update(repr((e.t, e.kind)).encode())
    return {
        "status": r.status,
        "log_rows": int(r.log.shape[0]),
        "events": len(r.events),
        "t_final_s": float(r.log[-1, 0]),
        "sha256": h.hexdigest(),
    }


def fly_all() -> dict[str, dict[str, Any]]:
    from slungload import fly

    return {name: fingerprint(fly(m, model=model)) for name, (m, model) in missions().items()}


def main() -> None:
    out = {"machine": platform.machine(), "python": platform.python_version(), "flights": fly_all()}
    print(json.dumps(out, indent=2))
    if "--write" in sys.argv:
        tmp = DATA.with_suffix(".tmp")
        tmp.write_text(json.dumps(out, indent=2) + "\n")
        tmp.replace(DATA)


if __name__ == "__main__":
    main()
