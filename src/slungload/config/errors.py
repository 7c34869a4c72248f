"""Mission errors: :class:`MissionError` and its one-line messages, which name the
offending field by its dotted path, its unit and its accepted range."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import (
    BaseModel,
    ValidationError,
)
from pydantic.fields import FieldInfo


class MissionError(ValueError):
    """An invalid mission: the message is one line naming the field (dotted path)."""


def fmt_num(x: Any) -> str:
    """A number as an error message shows it: ``repr`` of a float or int, else ``str``.

    Parameters
    ----------
    x : object
        The value.

    Returns
    -------
    str
        The text.
    """
    return repr(x) if isinstance(x, float | int) else str(x)


def _fmt_bound(x: Any) -> str:
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return fmt_num(x)


def fmt_value(x: Any) -> str:
    """An input value as an error message shows it: its ``repr``, cut to 60 characters.

    A tuple is shown as a list.

    Parameters
    ----------
    x : object
        The value.

    Returns
    -------
    str
        The text, at most 60 characters.
    """
    if isinstance(x, tuple):
        x = list(x)
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def _field_info(loc: tuple[Any, ...]) -> FieldInfo | None:
    """The FieldInfo of the innermost named field along ``loc``, starting at Mission."""
    from slungload.config.schema import Mission  # (the schema imports this module)

    model: Any = Mission
    info: FieldInfo | None = None
    for part in loc:
        if not isinstance(part, str):
            continue
        if model is None or part not in getattr(model, "model_fields", {}):
            return None
        info = model.model_fields[part]
        ann = info.annotation
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
    return info


def _unit_of(info: FieldInfo | None) -> str:
    extra = info.json_schema_extra if info is not None else None
    if isinstance(extra, dict):
        unit = extra.get("unit")
        if isinstance(unit, str) and unit not in ("no unit", "dimensionless", "count", "bool"):
            return unit
    return ""


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "mission"


def _describe(err: Mapping[str, Any]) -> tuple[str, str]:
    """(dotted path, message) for one pydantic error."""
    loc = tuple(err.get("loc", ()))
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    got = err.get("input")
    if kind == "mission_constraint":
        loc = loc + tuple(str(ctx["field"]).split("."))
        return _dotted(loc), str(ctx["message"])
    info = _field_info(loc)
    unit = _unit_of(info)
    u = f" {unit}" if unit else ""
    ubr = f" (in {unit})" if unit else ""
    path = _dotted(loc)
    bounds = {
        "greater_than": ("> ", "gt"),
        "greater_than_equal": (">= ", "ge"),
        "less_than": ("< ", "lt"),
        "less_than_equal": ("<= ", "le"),
    }
    if kind in bounds:
        op, key = bounds[kind]
        return path, f"must be {op}{_fmt_bound(ctx.get(key))}{u} (got {fmt_value(got)})"
    tname = type(got).__name__
    if kind == "extra_forbidden":
        return path, "unknown key"
    if kind in ("float_type", "float_parsing"):
        return path, f"must be a number{ubr}, not {tname} {fmt_value(got)}"
    if kind == "finite_number":
        return path, f"must be a finite number{ubr} (got {fmt_value(got)})"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return path, f"must be an integer, not {tname} {fmt_value(got)}"
    if kind in ("bool_type", "bool_parsing"):
        return path, f"must be true or false, not {tname} {fmt_value(got)}"
    if kind == "literal_error":
        return path, f"must be one of {ctx.get('expected')} (got {fmt_value(got)})"
    if kind == "vector_type":
        return path, f"must be a list of 3 numbers{ubr}, not {tname} {fmt_value(got)}"
    if kind == "vector_length":
        return path, (
            f"must be a list of 3 numbers{ubr}, got {ctx.get('length')} ({fmt_value(got)})"
        )
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return path, f"must be a table (section), not {tname} {fmt_value(got)}"
    if kind == "missing":
        return path, "missing"
    msg = str(err.get("msg", kind))
    return path, (msg[:1].lower() + msg[1:]) if msg else kind


#: the longest error line (characters): a 100,000-character input is not echoed whole
MAX_ERROR_CHARS = 400


def one_line(text: str) -> str:
    """``text`` on one line (whitespace runs as one space), cut to ``MAX_ERROR_CHARS``.

    Parameters
    ----------
    text : str
        The text.

    Returns
    -------
    str
        The line, at most :data:`MAX_ERROR_CHARS` characters.
    """
    line = " ".join(text.split())
    return line if len(line) <= MAX_ERROR_CHARS else line[: MAX_ERROR_CHARS - 3] + "..."


def format_validation_error(exc: ValidationError, source: str) -> str:
    """The one-line message of a mission's validation error.

    It names ``source``, the first error's field by its dotted path, with its unit and
    accepted range, and how many more errors there are.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The validation error.
    source : str
        What was validated (a file name), the message's first word.

    Returns
    -------
    str
        The message, one line of at most :data:`MAX_ERROR_CHARS` characters.
    """
    errors = exc.errors()
    if not errors:
        return one_line(f"{source}: invalid mission")
    path, message = _describe(errors[0])
    more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
    return one_line(f"{source}: {path}: {message}{more}")
