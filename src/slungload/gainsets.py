"""Named gain sets: the published Tables 1-2 and tuned sets shipped with the package.

``--gains NAME`` selects a built-in set, ``--gains FILE`` a TOML file with a
``[gains]`` table (what ``slungload tune`` writes). Each built-in set other than
``paper`` is a file in ``slungload/data/`` with a header saying how it was obtained.
"""

from __future__ import annotations

import warnings
from importlib import resources
from pathlib import Path

from slungload.config import (
    Gains,
    Mission,
    MissionError,
    load_gains,
    mission_from_dict,
    motor_aware_settings,
)
from slungload.models.plant import PLANTS

#: built-in gain sets: name -> data file (None: the paper's Tables 1 and 2)
BUILTIN: dict[str, str | None] = {
    "paper": None,
    # the next three were tuned on [S1]'s rotor inflow (os4.inflow = "s1"), whose extra
    # vertical damping they rely on: on the physical inflow they are unstable
    # (docs/margins.md)
    # `slungload tune --model os4` on the paper's mission, three rounds from a slow
    # hand-picked start (the header of the file says what each measured);
    # see docs/reproduction.md
    "os4-tuned": "os4-tuned.toml",
    # os4-tuned plus integral action on the load error (k_i = 15 1/s^3, scanned)
    "os4-tuned-integral": "os4-tuned-integral.toml",
    # three rounds of `slungload tune --robust` from os4-tuned-integral, on sampled plants
    # of the Monte Carlo study (the last within the paper's bounds on the nominal
    # mission): most runs survive the uncertainties; docs/robustness.md
    "os4-robust": "os4-robust.toml",
    # the motor-aware controller (docs/motor-aware.md) with gains chosen with margins as
    # constraints, on the physical rotor inflow (the default on OS4 until session 18)
    "os4-motor-aware": "os4-motor-aware.toml",
    # the same with the torque observer (MA5) at 5 rad/s (the default's 2): holds a rotor
    # losing 40 %, gives up motors x2 (the file's header, docs/robustness.md)
    "os4-motor-aware-observer": "os4-motor-aware-observer.toml",
    # os4-motor-aware with the taut transport flown by an LQR state feedback designed with
    # the motors in it (MA7): what `slungload run` flies on OS4 (docs/state-feedback.md,
    # studies/taut_lqr.py)
    "os4-state-feedback": "os4-state-feedback.toml",
}

#: names kept for files written before: old name -> (built-in set, why it went)
RENAMED: dict[str, tuple[str, str]] = {
    "os4-motor-aware-inflow": (
        "os4-motor-aware",
        "its vertical force observer (MA6) is part of os4-motor-aware now",
    ),
}

#: the set `slungload run` flies by default on each model (the best known for the
#: paper's mission; "paper" until a tuned set is shipped): each plant's ``default_gains``
DEFAULT_FOR_MODEL: dict[str, str] = {p.name: p.default_gains for p in PLANTS if p.default_gains}


def gain_set_names() -> list[str]:
    """The names of the built-in gain sets, sorted.

    Returns
    -------
    list of str
        The names of :data:`BUILTIN`.
    """
    return sorted(BUILTIN)


def load_gain_set(spec: str) -> Gains:
    """A built-in set by name, or the ``[gains]`` table of a TOML file.

    Parameters
    ----------
    spec : str
        The name of a built-in set, or the path of a TOML file with a ``[gains]`` table. A
        name in :data:`RENAMED` gives the set it became.

    Returns
    -------
    Gains
        The gain set.

    Warns
    -----
    FutureWarning
        For a name in :data:`RENAMED` (shown to command-line users too).
    """
    if spec in RENAMED:
        new, why = RENAMED[spec]
        warnings.warn(f"gain set {spec!r} is now {new!r} ({why})", FutureWarning, stacklevel=2)
        spec = new
    if spec in BUILTIN:
        name = BUILTIN[spec]
        if name is None:
            return Gains()
        with resources.as_file(resources.files("slungload") / "data" / name) as p:
            return load_gains(p)
    p = Path(spec)
    if p.suffix.lower() != ".toml" and not p.exists():
        raise MissionError(
            f"gain set {spec!r}: neither a built-in set ({', '.join(gain_set_names())}) nor a"
            " TOML file"
        )
    return load_gains(p)


def with_gains(m: Mission, g: Gains) -> Mission:
    """``m`` flown with gain set ``g`` (validated again).

    Parameters
    ----------
    m : Mission
        The mission. A set with the motor-aware controller's settings
        (:func:`slungload.config.motor_aware_settings`) is flown by that controller, any
        other by the paper's, when ``m`` names one of the two; any other controller (a
        registered compiled one, or one of the interface) stays.
    g : Gains
        The gain set.

    Returns
    -------
    Mission
        ``m`` with the gains ``g`` (and the controller as above), validated again.

    Raises
    ------
    MissionError
        One line naming the field, if ``m``'s controller cannot fly ``g`` (the
        motor-aware settings of a set given to another controller).
    """
    if not isinstance(m, Mission) or not isinstance(g, Gains):
        raise TypeError(
            f"with_gains: needs a Mission and a Gains (got {type(m).__name__}, {type(g).__name__})"
        )
    d = {**m.model_dump(), "gains": g.model_dump()}
    if m.controller.name in ("paper", "motor-aware"):  # the gain set's own controller
        d["controller"] = {"name": "motor-aware" if motor_aware_settings(g) else "paper"}
    # one line naming the field (a motor-aware set given to another controller, ...)
    return mission_from_dict(d, source="the gain set")
