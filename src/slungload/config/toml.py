"""Missions and gain sets as TOML: reading (bounded, one-line errors) and writing
(commented TOML that loads back to an equal mission)."""

from __future__ import annotations

import json
import math
import os
import tomllib
from pathlib import Path
from typing import Any

from pydantic import (
    BaseModel,
)

from slungload.config.errors import MissionError, one_line
from slungload.config.schema import Gains, Mission, mission_from_dict

MAX_INPUT_BYTES = 1_000_000


def read_toml_file(path: str | Path, what: str = "mission file") -> dict[str, Any]:
    """The TOML table of the file at ``path``, checked before it is read whole.

    The file must be a regular file (not a directory, device or FIFO, which could block or
    never end) of at most :data:`MAX_INPUT_BYTES`, UTF-8, TOML, not nested beyond what the
    parser can take.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    what : str, optional
        What the file is, for the messages. Default: ``"mission file"``.

    Returns
    -------
    dict of str to object
        The file's TOML table.

    Raises
    ------
    MissionError
        With one line naming the file, if it cannot be read or is not such a file.
    """
    import stat as stat_

    source = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise MissionError(one_line(f"{source}: file not found")) from None
    except OSError as exc:
        raise MissionError(one_line(f"{source}: cannot read: {exc.strerror or exc}")) from None
    if stat_.S_ISDIR(st.st_mode):
        raise MissionError(one_line(f"{source}: is a directory, not a {what}"))
    if not stat_.S_ISREG(st.st_mode):
        raise MissionError(one_line(f"{source}: not a regular file (a device or a pipe?)"))
    if st.st_size > MAX_INPUT_BYTES:
        raise MissionError(
            one_line(
                f"{source}: {st.st_size:,} bytes, over the {MAX_INPUT_BYTES:,} a {what} may have"
            )
        )
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        raise MissionError(one_line(f"{source}: cannot read: {exc.strerror or exc}")) from None
    if len(raw) > MAX_INPUT_BYTES:  # it grew since the check
        raise MissionError(
            one_line(f"{source}: over the {MAX_INPUT_BYTES:,} bytes a {what} may have")
        )
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise MissionError(one_line(f"{source}: not UTF-8 text: {exc.reason}")) from None
    except tomllib.TOMLDecodeError as exc:
        raise MissionError(one_line(f"{source}: invalid TOML: {exc}")) from None
    except RecursionError:
        raise MissionError(one_line(f"{source}: invalid TOML: nested too deeply")) from None


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission TOML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The mission TOML file.

    Returns
    -------
    Mission
        The validated mission.

    Raises
    ------
    MissionError
        On any problem.
    """
    data = read_toml_file(path)
    try:
        return mission_from_dict(data, source=str(path))
    except RecursionError:
        raise MissionError(one_line(f"{path}: a value nested too deeply")) from None


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write non-finite float {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
        )
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _toml_table(
    model: BaseModel, name: str, lines: list[str], about: str | None = None, array: bool = False
) -> None:
    cls = type(model)
    lines.append(f"[[{name}]]" if array else f"[{name}]")
    doc = about or cls.__doc__
    if doc:
        lines.insert(len(lines) - 1, f"# {one_line(doc)}")
    subtables: list[tuple[str, BaseModel, str | None]] = []
    for key, info in cls.model_fields.items():
        if info.exclude:  # read for older files, never written (integration.crash_depth)
            continue
        value = getattr(model, key)
        if isinstance(value, BaseModel):
            subtables.append((f"{name}.{key}", value, info.description))
            continue
        lines.append(f"# {one_line(info.description or key)}")
        if value is None:  # (TOML has no null: an unset optional key stays out)
            lines.append(f"# {key} is unset")
            continue
        lines.append(f"{key} = {_toml_value(value)}")
    for sub_name, sub, sub_about in subtables:
        lines.append("")
        _toml_table(sub, sub_name, lines, sub_about)


def mission_to_toml(m: Mission) -> str:
    """The full mission as commented TOML; :func:`load_mission` reads it back equal.

    Parameters
    ----------
    m : Mission
        The mission.

    Returns
    -------
    str
        The TOML text (every key listed, units in brackets in the comments).
    """
    lines = [
        "# slungload mission. Every key is listed; units in brackets.",
    ]
    for key, info in Mission.model_fields.items():
        value = getattr(m, key)
        if isinstance(value, tuple) and not value:
            # an empty array of tables ([[quadrotors]]) is a top-level key: it goes
            # before every table
            lines[1:1] = [f"# {one_line(info.description or key)}", f"{key} = []"]
    for key in Mission.model_fields:
        value = getattr(m, key)
        if isinstance(value, tuple):  # an array of tables, one [[key]] each
            for item in value:
                lines.append("")
                _toml_table(item, key, lines, array=True)
            continue
        lines.append("")
        _toml_table(value, key, lines)
    return "\n".join(lines) + "\n"


def gains_to_toml(g: Gains, header: str = "") -> str:
    """A gain set as commented TOML (a ``[gains]`` table).

    It is readable by :func:`load_gains` and usable as a mission file on its own
    (``run --mission`` or ``--gains``).

    Parameters
    ----------
    g : Gains
        The gain set.
    header : str, optional
        Text written first, each line as a comment. Default: ``""`` (none).

    Returns
    -------
    str
        The TOML text.
    """
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    _toml_table(g, "gains", lines)
    return "\n".join(lines) + "\n"


def load_gains(path: str | Path) -> Gains:
    """Read the ``[gains]`` table of a TOML file (a gain file or a whole mission file).

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.

    Returns
    -------
    Gains
        The validated gain set.

    Raises
    ------
    MissionError
        One line naming the file and the field, if the file is missing, not TOML, has no
        ``[gains]`` table, or a gain is invalid.
    """
    p = Path(path)
    data = read_toml_file(p, "gain file")
    if "gains" not in data:
        raise MissionError(f"{p}: gains: missing (a gain file holds a [gains] table)")
    # validated as the motor-aware controller's, which takes every gain; the controller a
    # set is flown by is chosen where it is applied (gainsets.with_gains)
    d = {"gains": data["gains"], "controller": {"name": "motor-aware"}}
    return mission_from_dict(d, source=str(p)).gains
