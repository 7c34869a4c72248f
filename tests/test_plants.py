"""The plant registry (models.plant.PLANTS): its compiled dispatch matches it, and every
name and capability the shell shows is read from it.

The physics of each plant is tested in its own file (test_os4.py, test_contact.py,
test_first_order_motors.py); here the wiring."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from slungload import gainsets
from slungload.config import MissionError, default_mission, mission_from_dict
from slungload.models import layout as ly
from slungload.models import plant as pl
from slungload.simulation.packing import initial_state, plant_parameters


def _branches(fn_name: str) -> dict[int, str]:
    """``{id: module of the function called}`` of the if-chain of ``fn_name``."""
    tree = ast.parse(inspect.getsource(pl))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == fn_name)
    out = {}
    for node in fn.body:
        if not isinstance(node, ast.If):
            continue
        (k,) = node.test.comparators
        call = node.body[0].value
        mod_alias = call.func.value.id  # e.g. ``design`` in design.design_forces_into
        out[k.value] = getattr(pl, mod_alias).__name__
    return out


@pytest.mark.parametrize("fn", ["plant_forces_into", "plant_rotors_into"])
def test_each_dispatch_branch_calls_the_module_of_the_plant_with_that_id(fn) -> None:
    got = _branches(fn)
    want = {i: p.parameters.__module__ for i, p in enumerate(pl.PLANTS)}
    assert got == want


def test_the_built_in_ids_keep_their_layout_constants() -> None:
    assert pl.MODEL_IDS["design"] == ly.MODEL_DESIGN
    assert pl.MODEL_IDS["slow"] == ly.MODEL_SLOW
    assert pl.MODEL_IDS["os4"] == ly.MODEL_OS4
    assert len(set(pl.MODEL_IDS)) == len(pl.PLANTS)  # names unique


def test_states_and_scratch_are_sized_by_the_largest_plant() -> None:
    assert pl.NX_MAX == ly.NX + max(p.n_actuator for p in pl.PLANTS)
    assert pl.PLANT_WORK >= max(p.n_work for p in pl.PLANTS)
    m = default_mission()
    for p in pl.PLANTS:
        x, _ = initial_state(m, p.name)
        assert x.shape == (ly.NX + p.n_actuator,)
        if p.n_actuator:  # the actuators start at rest at the hover speed
            P = plant_parameters(m, p.name)
            want = p.actuator_trim(np.full(4, p.hover_speed(P)), P)
            np.testing.assert_array_equal(x[ly.NX :], want)


@pytest.mark.parametrize("name", list(pl.MODEL_IDS))
def test_every_plant_gives_finite_derivatives_and_an_unknown_id_gives_nan(name) -> None:
    m = default_mission()
    P = plant_parameters(m, name)
    x, _ = initial_state(m, name, P)
    x[ly.RQ + 2] = 1.0  # airborne, slack, load resting
    u = np.zeros(ly.NU)
    u[ly.U_UD] = 5.0
    u[ly.U_QZD + 2] = 1.0
    w = np.full(4, 300.0)
    h = np.ones(4)
    wind = np.zeros(3)
    dx = np.zeros(pl.NX_MAX)
    pl.rhs(x, w, u, P, pl.MODEL_IDS[name], False, True, dx[: x.size], wind, h)
    assert np.isfinite(dx[: x.size]).all()
    bad = np.zeros(x.size)
    pl.rhs(x, w, u, P, len(pl.PLANTS), False, True, bad, wind, h)
    assert np.isnan(bad[ly.VQ : ly.VQ + 3]).all()  # reported as diverged, never flown
    ws, U = pl.actual_rotors(x, w, u, P, pl.MODEL_IDS[name], wind, h)
    assert np.isfinite(ws).all() and np.isfinite(U)


def test_the_shell_reads_the_models_from_the_registry() -> None:
    from slungload.cli.options import MODELS
    from slungload.envs.pickup import PickUpTransportEnv

    assert MODELS == tuple(pl.MODEL_IDS)
    for p in pl.PLANTS:
        assert gainsets.DEFAULT_FOR_MODEL.get(p.name) == p.default_gains
        assert mission_from_dict({"flight": {"model": p.name}}).flight.model == p.name
        if p.attitude:
            PickUpTransportEnv(model=p.name).close()
        else:
            with pytest.raises(ValueError, match="model: must be one of"):
                PickUpTransportEnv(model=p.name)
    with pytest.raises(MissionError, match=r"flight\.model: .*\"design\""):
        mission_from_dict({"flight": {"model": "nope"}})
    with pytest.raises(ValueError, match="model: must be one of"):
        default_mission("nope")


def test_plant_settings_are_checked_against_the_named_plants_own_model() -> None:
    with pytest.raises(MissionError, match=r"plant\.settings\.nope: is not a registered plant"):
        mission_from_dict({"plant": {"settings": {"nope": {}}}})
    with pytest.raises(MissionError, match=r"plant\.settings\.os4: the os4 plant takes no"):
        mission_from_dict({"plant": {"settings": {"os4": {"x": 1.0}}}})


def test_a_plants_settings_survive_the_mission_file() -> None:
    import tomllib

    from slungload.config import mission_to_toml

    m = mission_from_dict({"plant": {"settings": {"first-order-motors": {"time_constant": 0.03}}}})
    back = mission_from_dict(tomllib.loads(mission_to_toml(m)))
    assert back == m
    assert pl.plant_spec("first-order-motors").settings_of(back).time_constant == 0.03
    assert plant_parameters(back, "first-order-motors")[ly.P_PLANT] == 0.03
