"""Issue 19's gate: the five reference flights are bit-identical to the stored
fingerprints (tests/reference_flights.py; design and OS4, the paper's and tuned gains,
wind with gusts, sensor noise and a rotor fault)."""

from __future__ import annotations

import json
import platform

import pytest
from reference_flights import DATA, fly_all


@pytest.mark.slow
def test_reference_flights_are_bit_identical() -> None:
    stored = json.loads(DATA.read_text())
    if stored["machine"] != platform.machine():
        pytest.skip(f"fingerprints are of a {stored['machine']} build ({platform.machine()})")
    now = fly_all()
    assert set(now) == set(stored["flights"])
    for name, fp in now.items():
        want = stored["flights"][name]
        assert fp == want, f"{name}: {fp} != stored {want}"
