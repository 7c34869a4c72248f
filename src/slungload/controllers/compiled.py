"""The compiled controllers: their registry and the kernel's dispatch on ``S_CTRL``.

A compiled controller is a function of the signature of
:func:`slungload.controllers.mission.control_into`,

    ``control_into(t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u,
    diag, work) -> saturated``,

which fills the input ``u`` (layout ``U_*``: the rotor commands, the commanded thrust,
its direction and the torque) and the diagnostics ``diag`` (``D_*``; NaN where it has
none) from the measured state, using the controller's model ``Pc``, the gains ``Gn``
and ``CONTROL_ROWS`` rows of scratch ``work``, and one :class:`CompiledController`
record. Registering one is a line of :data:`CONTROLLERS` (its id, ``S_CTRL``, is its
position) and a branch in :func:`compiled_control_into` (and, for a controller with
states of its own, in :func:`compiled_state_rates_into`); numba compiles only calls it
can see, so the branch is written out, and a test checks it against the registry. The
mission's ``[controller] name``, the kernel, batches, studies, the reference integrator
and the margins read the names and ids from here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slungload._jit import njit_noalloc
from slungload.controllers import hanging_load
from slungload.controllers.mission import CONTROL_ROWS, control_into
from slungload.controllers.spec import CompiledController
from slungload.models.layout import NU, P_WMIN, U_W

PAPER = CompiledController("paper", "the paper's laws, eqs. 17-42 (Sec. 4)")
CUT = CompiledController(
    "cut", "thrust cut: every rotor at its lower speed limit", paper_conditions=False,
    selectable=False,
)  # fmt: skip
MOTOR_AWARE = CompiledController(
    "motor-aware",
    "the paper's laws with the motor-aware additions (docs/motor-aware.md; its gains"
    " in [gains.motor])",
)

#: every compiled controller; a controller's id (``S_CTRL``) is its position here
CONTROLLERS: tuple[CompiledController, ...] = (PAPER, CUT, MOTOR_AWARE, hanging_load.HANGING_LOAD)

#: controller name -> id
CONTROLLER_IDS: dict[str, int] = {c.name: i for i, c in enumerate(CONTROLLERS)}

#: the names a mission's ``[controller] name`` may give for a compiled controller
COMPILED_NAMES: tuple[str, ...] = tuple(c.name for c in CONTROLLERS if c.selectable)


def controller_spec(name: str) -> CompiledController:
    """The registered compiled controller called ``name``.

    Parameters
    ----------
    name : str
        Its name.

    Returns
    -------
    CompiledController
        Its record.

    Raises
    ------
    ValueError
        Naming the registered controllers, if ``name`` is none of them.
    """
    if name not in CONTROLLER_IDS:
        raise ValueError(f"controller: must be one of {', '.join(CONTROLLER_IDS)} (got {name!r})")
    return CONTROLLERS[CONTROLLER_IDS[name]]


@njit_noalloc(forceinline=True)
def cut_into(Pc, u, diag):
    """The thrust cut: every rotor commanded to its lower speed limit (rad/s), no
    wrench and no diagnostics (NaN). Returns False (nothing saturated)."""
    for i in range(NU):
        u[i] = 0.0
    for i in range(4):
        u[U_W + i] = Pc[P_WMIN]
    for i in range(diag.shape[0]):
        diag[i] = np.nan
    return False


@njit_noalloc(forceinline=True)
def compiled_control_into(
    kind, t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag, work
):
    """The ``control_into`` of compiled controller ``kind`` (its position in
    :data:`CONTROLLERS`); returns whether a rotor saturated. An id that is none commands
    NaN (the run then stops as diverged)."""
    if kind == 1:
        return cut_into(Pc, u, diag)
    if kind == 0 or kind == 2:  # the motor-aware additions are switched on by Gn
        return control_into(
            t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag, work
        )
    if kind == 3:
        return hanging_load.control_into(
            t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag, work
        )
    for i in range(NU):
        u[i] = np.nan
    for i in range(diag.shape[0]):
        diag[i] = np.nan
    return False


@njit_noalloc(forceinline=True)
def compiled_state_rates_into(
    kind, t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, dx
):
    """The rates of compiled controller ``kind``'s own states (its record's ``states``)
    into ``dx[XC : XC + len(states)]``; nothing for a controller without states (the
    motor-aware controller's rates are ``motor_aware.state_rates_into``'s). Called by
    the kernel's derivative after those, with the input ``u`` held over the period."""
    if kind == 3:
        hanging_load.own_state_rates_into(
            t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, dx
        )


@njit(cache=True)
def compiled_control(kind, t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag):
    """:func:`compiled_control_into` with its scratch allocated, for Python callers
    (the loop analysis)."""
    return compiled_control_into(
        kind, t, x, flags, t_switch, cpull, Tpull, ctrans, Ttrans, Pc, Gn, M, u, diag,
        np.empty((CONTROL_ROWS, 3)),
    )  # fmt: skip
