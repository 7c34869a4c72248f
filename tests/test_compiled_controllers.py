"""The compiled-controller registry (controllers.compiled.CONTROLLERS): its dispatch
matches it, and the kernel, the packing and the configuration read it."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from slungload.config import COMPILED_CONTROLLERS, MissionError, default_mission, mission_from_dict
from slungload.controllers import compiled as cc
from slungload.models import layout as ly
from slungload.simulation.mission import pack


def _branch_targets(dispatcher: str = "compiled_control_into") -> dict[int, str]:
    """``{id: name of the function called}`` of a dispatcher's if-chain."""
    tree = ast.parse(inspect.getsource(cc))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == dispatcher)
    out = {}
    for node in fn.body:
        if not isinstance(node, ast.If):
            continue
        t = node.test
        ids = [t] if isinstance(t, ast.Compare) else t.values  # kind == a (or kind == b)
        call = node.body[0].value
        name = call.func.attr if isinstance(call.func, ast.Attribute) else call.func.id
        for c in ids:
            out[c.comparators[0].value] = name
    return out


def test_every_registered_controller_has_a_dispatch_branch_and_no_more() -> None:
    got = _branch_targets()
    assert sorted(got) == list(range(len(cc.CONTROLLERS)))
    assert got[cc.CONTROLLER_IDS["cut"]] == "cut_into"
    assert (
        got[cc.CONTROLLER_IDS["paper"]] == got[cc.CONTROLLER_IDS["motor-aware"]] == "control_into"
    )


def test_every_controller_with_states_of_its_own_has_a_state_rates_branch_and_no_other() -> None:
    got = _branch_targets("compiled_state_rates_into")
    want = [i for i, c in enumerate(cc.CONTROLLERS) if c.states]
    assert sorted(got) == want and want  # hanging-load has its integral
    assert all(name == "own_state_rates_into" for name in got.values())


def test_the_layout_ids_and_the_configuration_follow_the_registry() -> None:
    assert cc.CONTROLLER_IDS["paper"] == ly.CTRL_MISSION
    assert cc.CONTROLLER_IDS["cut"] == ly.CTRL_CUT
    assert COMPILED_CONTROLLERS == tuple(c.name for c in cc.CONTROLLERS if c.selectable)
    assert "cut" not in COMPILED_CONTROLLERS  # fly(controller="cut")'s, not a mission's
    with pytest.raises(MissionError, match='"paper", "motor-aware"'):
        mission_from_dict({"controller": {"name": "nope"}})


@pytest.mark.parametrize("name", list(COMPILED_CONTROLLERS))
def test_the_mission_packs_its_controllers_id(name) -> None:
    m = default_mission().with_updates({"controller.name": name})
    assert pack(m)["S"][ly.S_CTRL] == cc.CONTROLLER_IDS[name]


def test_the_cut_and_an_unknown_id() -> None:
    a = pack(default_mission())
    x = a["x0"].copy()
    flags = a["flags0"].copy()
    T = float(a["Tpull"])  # (the pull: the transport path is not read)
    args = (0.0, x, flags, T, a["cpull"], T, a["cpull"].copy(), 1.0, a["Pc"])
    u, diag = np.zeros(ly.NU), np.zeros(ly.ND)
    cc.compiled_control(cc.CONTROLLER_IDS["cut"], *args, a["Gn"], a["M"], u, diag)
    np.testing.assert_array_equal(u[ly.U_W : ly.U_W + 4], a["Pc"][ly.P_WMIN])
    assert np.isnan(diag).all()
    cc.compiled_control(len(cc.CONTROLLERS), *args, a["Gn"], a["M"], u, diag)
    assert np.isnan(u).all()  # never flown: the run stops as diverged
    cc.compiled_control(cc.CONTROLLER_IDS["paper"], *args, a["Gn"], a["M"], u, diag)
    assert np.isfinite(u).all()
