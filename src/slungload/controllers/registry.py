"""The controller a mission names (``[controller] name``), ready to fly.

A mission file is data that people share, so naming a controller runs code only by
consent (docs/reliability.md):

- the built-in controllers (``"paper"``, ``"motor-aware"``, ``"sreenath-lee-kumar"``);
- a controller **registered** by an installed package under the entry-point group
  ``slungload.controllers`` (``name = "package.module:Class"`` in its
  ``[project.entry-points."slungload.controllers"]``): installing the package is the
  consent;
- any other ``"module:Class"`` only if the user allows code for this run:
  ``--allow-code`` on the command line, ``SLUNGLOAD_ALLOW_CODE=1`` in the environment,
  or ``allow_code=True`` from Python. Without it the mission is refused in one line and
  nothing is imported.
"""

from __future__ import annotations

import importlib
import os
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from slungload.config import COMPILED_CONTROLLERS, CONTROLLER_ENTRY_POINTS, Mission, MissionError

#: the entry-point group through which packages register controllers
ENTRY_POINT_GROUP = CONTROLLER_ENTRY_POINTS
#: the environment variable that allows a mission's ``module:Class`` to run
ALLOW_CODE_ENV = "SLUNGLOAD_ALLOW_CODE"
BUILT_IN = (*COMPILED_CONTROLLERS, "sreenath-lee-kumar")


def registered_controllers() -> dict[str, EntryPoint]:
    """The controllers installed packages register, by name; reading them imports nothing.

    They are registered in the entry-point group :data:`ENTRY_POINT_GROUP`.

    Returns
    -------
    dict of str to importlib.metadata.EntryPoint
        The entry points, by name.
    """
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def code_allowed(allow_code: bool | None = None) -> bool:
    """Whether a mission may name an unregistered ``module:Class``.

    Parameters
    ----------
    allow_code : bool or None, optional
        The answer if given. Default: None, the environment variable
        :data:`ALLOW_CODE_ENV` set to 1, true or yes.

    Returns
    -------
    bool
        True if it may.
    """
    if allow_code is not None:
        return bool(allow_code)
    return os.environ.get(ALLOW_CODE_ENV, "").strip().lower() in ("1", "true", "yes")


def consent_error(m: Mission, allow_code: bool | None = None) -> str | None:
    """Why the controller ``m`` names may not be loaded, or None; nothing is imported.

    Parameters
    ----------
    m : Mission
        The mission, whose ``controller.name`` is checked.
    allow_code : bool or None, optional
        Consent to import an unregistered ``module:Class`` (:func:`code_allowed`).
        Default: None, the environment variable :data:`ALLOW_CODE_ENV`.

    Returns
    -------
    str or None
        The reason, one line naming the field and how to allow it; None if the controller
        is built in, registered or allowed.
    """
    name = m.controller.name
    if name in BUILT_IN or name in registered_controllers() or code_allowed(allow_code):
        return None
    return (
        f"controller.name: {name!r} would import and run code from the mission file;"
        " refused (allow it for this run with --allow-code, or "
        f"{ALLOW_CODE_ENV}=1; or register the controller through the"
        f" {ENTRY_POINT_GROUP!r} entry point of an installed package)"
    )


def make_controller(m: Mission, allow_code: bool | None = None) -> Any | None:
    """The controller object of ``m.controller``, or ``None`` for a compiled controller.

    The compiled controllers are ``"paper"`` and ``"motor-aware"``. A registered name or,
    with consent (:func:`code_allowed`), a ``"module:Class"`` is imported and called with
    ``options`` as keyword arguments.

    Parameters
    ----------
    m : Mission
        The mission, whose ``[controller]`` (name and options) is built.
    allow_code : bool or None, optional
        Consent to import an unregistered ``module:Class`` (:func:`code_allowed`).
        Default: None, the environment variable :data:`ALLOW_CODE_ENV`.

    Returns
    -------
    object or None
        The controller object (with a method ``command(obs)``), or None for a compiled
        controller.

    Raises
    ------
    MissionError
        Naming the field on any failure, and before importing anything when consent is
        missing.
    """
    c = m.controller
    if c.name in COMPILED_CONTROLLERS:  # (its options, its own gains: the schema checked them)
        return None
    if c.name == "sreenath-lee-kumar":
        from slungload.controllers.sreenath import SLKGains, SreenathLeeKumar

        known = set(SLKGains.__dataclass_fields__)
        bad = sorted(set(c.options) - known)
        if bad:
            raise MissionError(
                f"controller.options: unknown gain {bad[0]!r} of the baseline "
                f"(accepted: {', '.join(sorted(known))})"
            )
        for key, value in c.options.items():
            if not value > 0.0:  # each gain is a stiffness or a damping of its loop
                raise MissionError(f"controller.options.{key}: must be > 0 (got {value})")
        return SreenathLeeKumar(SLKGains(**c.options))
    if msg := consent_error(m, allow_code):
        raise MissionError(msg)
    registered = registered_controllers()
    target = registered[c.name].value if c.name in registered else c.name
    module, _, attr = target.partition(":")
    if not module or not attr:
        raise MissionError(f'controller.name: must be "module:Class" (got {c.name!r})')
    try:
        factory = getattr(importlib.import_module(module), attr)
    except Exception as e:  # (whatever the module raises on import: one line)
        raise MissionError(
            f"controller.name: cannot import {c.name!r} ({type(e).__name__}: {e})"
        ) from None
    if not callable(factory):
        raise MissionError(f"controller.name: {c.name} is not a class or a function")
    try:
        obj = factory(**c.options)
    except (TypeError, ValueError) as e:
        raise MissionError(f"controller.options: {c.name} rejected them ({e})") from None
    except Exception as e:  # a constructor failing otherwise: still one line
        raise MissionError(
            f"controller.name: constructing {c.name} raised {type(e).__name__}: {e}"
        ) from None
    if not callable(getattr(obj, "command", None)):
        raise MissionError(f"controller.name: {c.name} has no method command(obs)")
    return obj
