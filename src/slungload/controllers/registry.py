"""The controller a mission names (``[controller] name``), ready to fly."""

from __future__ import annotations

import importlib
from typing import Any

from slungload.config import COMPILED_CONTROLLERS, Mission, MissionError


def make_controller(m: Mission) -> Any | None:
    """The controller object of ``m.controller``, or ``None`` for a compiled controller
    (``"paper"``, ``"motor-aware"``). ``"module:Class"`` is imported and called with
    ``options`` as keyword arguments. Raises :class:`MissionError` naming the field on
    any failure."""
    c = m.controller
    if c.name in COMPILED_CONTROLLERS:
        if c.options:
            raise MissionError(
                f"controller.options: the {c.name} controller takes its gains from [gains]"
            )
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
    module, _, attr = c.name.partition(":")
    if not module or not attr:
        raise MissionError(f'controller.name: must be "module:Class" (got {c.name!r})')
    try:
        factory = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise MissionError(f"controller.name: cannot import {c.name!r} ({e})") from None
    if not callable(factory):
        raise MissionError(f"controller.name: {c.name} is not a class or a function")
    try:
        obj = factory(**c.options)
    except (TypeError, ValueError) as e:
        raise MissionError(f"controller.options: {c.name} rejected them ({e})") from None
    if not callable(getattr(obj, "command", None)):
        raise MissionError(f"controller.name: {c.name} has no method command(obs)")
    return obj
