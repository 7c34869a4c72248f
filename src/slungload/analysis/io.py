"""Crash-safe file output and the time-series CSV format.

Every writer in this module goes through :func:`atomic_write_bytes`: the data is written
to a temporary file in the destination directory, flushed and fsync'ed, and only then
moved over the destination with :func:`os.replace`.  A crash (or an exception) at any
point therefore leaves either the complete old file or the complete new file, never a
half-written one, and no temporary file is left behind when the writer fails.

Time-series CSV format
----------------------
One header row with :data:`TIMESERIES_COLUMNS`, then one row per sample.  ``phase`` is
written as ``pull``/``transport``, ``mode`` as ``slack``/``taut``, ``load_on_ground`` and
``quadrotor_on_ground`` as ``0``/``1``; floats are written with ``repr`` (shortest string
that round-trips exactly), NaN as an empty field.  Rows are written in the given order, so
the two rows that share the same ``t`` around an event (just before / just after) are kept
as they are.  The last columns ``R00``..``R22`` are the quadrotor attitude (rotation
matrix body -> world, row-major, dimensionless), then ``quadrotor_on_ground``; files
written before they were added lack them, and :func:`read_timeseries_csv` returns the
columns a file has.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import re
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "TIMESERIES_COLUMNS",
    "PHASE_LABELS",
    "MODE_LABELS",
    "atomic_output",
    "atomic_write_bytes",
    "atomic_write_text",
    "write_timeseries_csv",
    "read_timeseries_csv",
    "to_jsonable",
    "write_json",
    "prepare_output_dir",
]

#: Columns of a simulation time series, in CSV order.
TIMESERIES_COLUMNS: tuple[str, ...] = (
    "t",
    "phase",
    "mode",
    "load_on_ground",
    "x_Q",
    "y_Q",
    "z_Q",
    "vx_Q",
    "vy_Q",
    "vz_Q",
    "x_L",
    "y_L",
    "z_L",
    "vx_L",
    "vy_L",
    "vz_L",
    "x_Qd",
    "y_Qd",
    "z_Qd",
    "x_Ld",
    "y_Ld",
    "z_Ld",
    "w1",
    "w2",
    "w3",
    "w4",
    "U",
    "tension",
    "psi_L",
    "psi_R",
    # Attitude, appended last so that readers indexing the older columns by position
    # keep working: R (body -> world), row-major, R00 R01 R02 R10 ... R22.
    *(f"R{i}{j}" for i in range(3) for j in range(3)),
    # 1 while the quadrotor rests on the surface (its landing gear; issue 17), last too
    "quadrotor_on_ground",
)

#: Integer code -> CSV label of the ``phase`` column (0 = pull, 1 = transport).
PHASE_LABELS: dict[int, str] = {0: "pull", 1: "transport"}
#: Integer code -> CSV label of the ``mode`` column (0 = slack cable, 1 = taut).
MODE_LABELS: dict[int, str] = {0: "slack", 1: "taut"}

_LABEL_COLUMNS: dict[str, dict[int, str]] = {"phase": PHASE_LABELS, "mode": MODE_LABELS}
_INT_COLUMNS: frozenset[str] = frozenset({"phase", "mode", "load_on_ground", "quadrotor_on_ground"})


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# Read once at import time: os.umask() can only be queried by setting it, which is not
# thread-safe, so do not do it on every write.
_UMASK = _current_umask()


# ----------------------------------------------------------------------------------------
# atomic writes
# ----------------------------------------------------------------------------------------


def _fsync_dir(directory: Path) -> None:
    """fsync a directory so that a rename in it is durable (best effort, POSIX only)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``, moved over ``path`` on success.

    The temporary path has the same suffix, so a writer that picks its format by the name
    still works; on success it is fsync'ed and moved over ``path`` with :func:`os.replace`,
    on any error (or SIGTERM, see :mod:`slungload.cli`) removed.

    Until that rename an existing ``path`` is untouched. The new file gets the permissions of
    the file it replaces, or ``0o666 & ~umask`` for a new file. A symbolic link stays a link:
    the file it points to is the one replaced.

    Parameters
    ----------
    path : str or os.PathLike
        The destination file.

    Returns
    -------
    contextlib.AbstractContextManager of pathlib.Path
        A context manager whose ``with`` block gets the temporary path to write.
    """
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o666 & ~_UMASK
    fd, name = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_dir(target.parent)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_output`) and return the path.

    Parameters
    ----------
    path : str or os.PathLike
        The destination file.
    data : bytes
        The content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    data = bytes(data)
    with atomic_output(path) as tmp:
        tmp.write_bytes(data)
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Newlines are written as given (no platform translation).

    Parameters
    ----------
    path : str or os.PathLike
        The destination file.
    text : str
        The content.
    encoding : str, optional
        The text's encoding. Default: ``"utf-8"``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return atomic_write_bytes(path, text.encode(encoding))


# ----------------------------------------------------------------------------------------
# time-series CSV
# ----------------------------------------------------------------------------------------


try:  # Rust float formatting (ryu: shortest round-trip repr), ~10x faster than repr()
    from pydantic_core import from_json as _from_json
    from pydantic_core import to_json as _to_json
except ImportError:  # pragma: no cover - pydantic is a dependency; keep a pure fallback
    _from_json = None
    _to_json = None


def _float_strings_repr(col: np.ndarray) -> list[str]:
    strings = list(map(repr, col.tolist()))
    for i in np.flatnonzero(np.isnan(col)).tolist():
        strings[i] = ""
    return strings


def _float_strings(values: np.ndarray) -> list[str]:
    """Shortest round-trip (repr-exact) strings of a float column; NaN as '', +-inf as
    'inf'/'-inf'."""
    col = np.asarray(values, dtype=np.float64)
    if col.size == 0:
        return []
    if _to_json is None:
        return _float_strings_repr(col)
    try:
        text = _to_json(col.tolist(), inf_nan_mode="constants").decode("ascii")
    except Exception:  # pragma: no cover - e.g. an old pydantic_core
        return _float_strings_repr(col)
    # "[1.5,NaN,-Infinity,...]": no other token contains these words
    text = text[1:-1].replace("NaN", "").replace("Infinity", "inf")
    return text.split(",")


def _int_codes(name: str, values: np.ndarray) -> np.ndarray:
    arr = np.asarray(values)
    if arr.dtype.kind == "b":
        return arr.astype(np.int64)
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise ValueError(f"column {name!r} must hold integer codes")
        return arr.astype(np.int64)
    raise ValueError(f"column {name!r} must hold integer codes, got dtype {arr.dtype}")


def _code_error(name: str, codes: np.ndarray) -> str | None:
    """Why the integer ``codes`` of column ``name`` are not ones the log can hold (the
    writer and the reader both check), or None."""
    labels = _LABEL_COLUMNS.get(name)
    if labels is None:  # load_on_ground, quadrotor_on_ground
        if codes.size and not np.all((codes == 0) | (codes == 1)):
            return f"column {name!r} must be 0 or 1"
        return None
    bad = ~np.isin(codes, list(labels))
    if np.any(bad):
        return (
            f"column {name!r} has unknown codes {sorted(set(codes[bad].tolist()))}; "
            f"expected {sorted(labels)}"
        )
    return None


def _coded_strings(name: str, values: np.ndarray) -> list[str]:
    codes = _int_codes(name, values)
    if msg := _code_error(name, codes):
        raise ValueError(msg)
    labels = _LABEL_COLUMNS.get(name)
    if labels is None:
        return list(map(str, codes.tolist()))
    return [labels[c] for c in codes.tolist()]


#: rows of the time-series CSV formatted at a time (a few MB of text)
CSV_CHUNK_ROWS = 20_000


def write_timeseries_csv(
    ts: Mapping[str, Any], path: str | os.PathLike[str], columns: Sequence[str] | None = None
) -> Path:
    """Write a simulation time series as CSV (atomically) and return the path.

    ``ts`` maps at least every name in ``columns`` (default: :data:`TIMESERIES_COLUMNS`,
    one vehicle's) to a 1-D array; all arrays must have the same length.  Extra keys are
    ignored.

    Parameters
    ----------
    ts : Mapping of str to array_like
        The time series (SI units, as :meth:`FlightResult.timeseries` gives them).
    path : str or os.PathLike
        The destination file.
    columns : sequence of str or None, optional
        The columns to write, in order (a team's, ``team_mission.team_timeseries``).
        Default: None (:data:`TIMESERIES_COLUMNS`).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    KeyError
        If ``ts`` lacks one of the columns.
    ValueError
        If a column is not 1-D, the columns differ in length, or a coded column holds
        codes the format does not have.
    """
    cols = list(TIMESERIES_COLUMNS if columns is None else columns)
    missing = [c for c in cols if c not in ts]
    if missing:
        raise KeyError(f"time series lacks columns: {', '.join(missing)}")
    arrays = {c: np.asarray(ts[c]) for c in cols}
    for c, a in arrays.items():
        if a.ndim != 1:
            raise ValueError(f"column {c!r} must be 1-D, got shape {a.shape}")
    lengths = {a.shape[0] for a in arrays.values()}
    if len(lengths) != 1:
        sizes = {c: a.shape[0] for c, a in arrays.items()}
        raise ValueError(f"time-series columns differ in length: {sizes}")

    for c in _INT_COLUMNS:  # checked whole before anything is written
        if c in arrays and (msg := _code_error(c, _int_codes(c, arrays[c]))):
            raise ValueError(msg)
    n = lengths.pop()
    # streamed a chunk of rows at a time: writing needs no more memory than the flight
    # (the whole text at once took about 8x the file's size)
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(cols) + "\n")
        for lo in range(0, n, CSV_CHUNK_ROWS):
            hi = min(n, lo + CSV_CHUNK_ROWS)
            columns = [
                _coded_strings(c, arrays[c][lo:hi])
                if c in _INT_COLUMNS
                else _float_strings(arrays[c][lo:hi])
                for c in cols
            ]
            fh.write("\n".join(map(",".join, zip(*columns, strict=True))) + "\n")
    return Path(path)


def _parse_coded(name: str, fields: list[str]) -> np.ndarray:
    labels = _LABEL_COLUMNS.get(name, {})
    inverse = {v: k for k, v in labels.items()}
    out = np.empty(len(fields), dtype=np.int64)
    for i, f in enumerate(fields):
        f = f.strip()
        if f in inverse:
            out[i] = inverse[f]
        else:
            try:
                out[i] = int(f)
            except ValueError:
                raise ValueError(f"bad value {f!r} in column {name!r}, row {i + 1}") from None
    return out


def _parse_float(name: str, fields: list[str]) -> np.ndarray:
    nan = math.nan
    try:
        values = [float(f) if f.strip() else nan for f in fields]
    except ValueError:
        raise ValueError(f"non-numeric value in column {name!r}") from None
    return np.array(values, dtype=np.float64)


_LETTER = re.compile(r"[A-DF-Za-df-z]")

#: column -> {label: stand-in number} for the fast parser: a number of its own per column
#: and code, beyond any logged value, so that a label in the wrong column is seen as such
_STAND_INS: dict[str, dict[str, str]] = {
    name: {label: f"-{ci + 1}.{code + 1}e307" for code, label in labels.items()}
    for ci, (name, labels) in enumerate(_LABEL_COLUMNS.items())
}
_LABEL_TOKENS: tuple[tuple[str, str], ...] = tuple(
    item for tokens in _STAND_INS.values() for item in tokens.items()
)
#: column -> {stand-in value: code}
_LABEL_VALUES: dict[str, dict[float, int]] = {
    name: {float(_STAND_INS[name][label]): code for code, label in labels.items()}
    for name, labels in _LABEL_COLUMNS.items()
}
_ALL_LABEL_VALUES = np.array([v for d in _LABEL_VALUES.values() for v in d])


def _read_body_fast(body: str, header: list[str]) -> dict[str, np.ndarray] | None:
    """Parse the data rows in one go with pydantic_core's (exact, Rust) JSON parser.

    The CSV body is rewritten as a JSON array of rows: labels become their codes, empty
    fields NaN, ``inf`` Infinity.  Returns None when the text does not fit that scheme
    (ragged rows, odd tokens, non-integer codes); the caller then uses the slow parser,
    which also produces the precise error message.
    """
    if _from_json is None:
        return None
    body = body.replace("\r", "").strip("\n")
    if not body or "\n\n" in body:
        return None
    text = "[[" + body.replace("\n", "],[") + "]]"
    for label, code in _LABEL_TOKENS:
        text = text.replace(label, code)
    # the writer's numbers use no letter but the exponent's and inf: JSON's own words
    # (true, null, NaN, ...) would parse here but not as the writer's numbers
    if _LETTER.search(text.replace("inf", "")):
        return None
    # empty fields -> NaN (the second ",," pass catches runs like ",,,")
    text = text.replace("[,", "[NaN,").replace(",]", ",NaN]")
    text = text.replace(",,", ",NaN,").replace(",,", ",NaN,").replace("inf", "Infinity")
    if len(header) == 1:
        text = text.replace("[]", "[NaN]")
    try:
        arr = np.array(_from_json(text, allow_inf_nan=True), dtype=np.float64)
    except Exception:
        return None
    if arr.ndim != 2 or arr.shape[1] != len(header):
        return None
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = arr[:, j].copy()
        own = _LABEL_VALUES.get(name, {})
        for value, code in own.items():
            col[col == value] = code
        if np.isin(col, _ALL_LABEL_VALUES).any():
            return None  # another column's label: the slow parser names it
        if name in _INT_COLUMNS:
            if not np.all(np.isfinite(col)) or np.any(col != np.round(col)):
                return None
            out[name] = col.astype(np.int64)
        else:
            out[name] = col
    return out


def read_timeseries_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_timeseries_csv`.

    Values are bit-exact with what was written.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.

    Returns
    -------
    dict of str to numpy.ndarray
        One array per header column, in header order: ``phase``, ``mode``,
        ``load_on_ground`` and ``quadrotor_on_ground`` as int64 codes, everything else as
        float64 (empty fields -> NaN).

    Raises
    ------
    ValueError
        If the file is empty, its header repeats a name, or a row does not parse.
    """
    text = Path(path).read_text(encoding="utf-8")
    head, _, body = text.partition("\n")
    header = [h.strip() for h in head.split(",")]
    if not head.strip():
        raise ValueError(f"{path}: empty file, no header")
    if len(set(header)) != len(header):
        raise ValueError(f"{path}: duplicate column names in header")
    if not body.strip():
        return {
            name: np.empty(0, dtype=np.int64 if name in _INT_COLUMNS else np.float64)
            for name in header
        }
    fast = _read_body_fast(body, header)
    out = fast if fast is not None else _read_body_slow(path, body, header)
    for name in _INT_COLUMNS:
        if name in out and (msg := _code_error(name, out[name])):
            raise ValueError(f"{path}: {msg}")
    return out


def _read_body_slow(path: object, body: str, header: list[str]) -> dict[str, np.ndarray]:
    """The rows parsed field by field, with a precise error for what does not parse."""
    rows = [line.split(",") for line in body.splitlines() if line.strip()]
    ncol = len(header)
    for i, row in enumerate(rows):
        if len(row) != ncol:
            raise ValueError(f"{path}: row {i + 2} has {len(row)} fields, expected {ncol}")
    columns = list(zip(*rows, strict=True))
    out: dict[str, np.ndarray] = {}
    for name, fields in zip(header, columns, strict=True):
        if name in _INT_COLUMNS:
            out[name] = _parse_coded(name, list(fields))
        else:
            out[name] = _parse_float(name, list(fields))
    return out


# ----------------------------------------------------------------------------------------
# JSON
# ----------------------------------------------------------------------------------------


def _float_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def to_jsonable(obj: Any) -> Any:
    """Convert ``obj`` recursively into plain JSON types.

    numpy scalars and arrays become Python numbers and lists, NaN and +-inf become
    ``None`` (JSON ``null``), tuples/sets become lists, paths become strings, mapping keys
    become strings, dataclasses and pydantic models become dicts.

    Parameters
    ----------
    obj : object
        The object to convert.

    Returns
    -------
    object
        ``obj`` in plain JSON types.

    Raises
    ------
    TypeError
        For anything else.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _float_or_none(float(obj))
    if isinstance(obj, (complex, np.complexfloating)):
        raise TypeError(f"complex value {obj!r} is not JSON serialisable")
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, Mapping):
        out: dict[str, Any] = {}
        for k, v in obj.items():
            if isinstance(k, np.generic):
                k = k.item()
            if not isinstance(k, (str, int, float, bool)) and k is not None:
                raise TypeError(f"mapping key {k!r} is not JSON serialisable")
            key = k if isinstance(k, str) else json.dumps(k)
            out[key] = to_jsonable(v)
        return out
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        items = [to_jsonable(v) for v in obj]
        try:
            return sorted(items)
        except TypeError:
            return items
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable({f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)})
    model_dump = getattr(obj, "model_dump", None)
    if callable(model_dump):
        return to_jsonable(model_dump())
    raise TypeError(f"object of type {type(obj).__name__} is not JSON serialisable")


def write_json(obj: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``obj`` as JSON (indent 2, NaN/inf as ``null``) atomically; return the path.

    The whole document is serialised before anything is written, so a serialisation
    error leaves an existing file untouched.

    Parameters
    ----------
    obj : object
        What to write, converted by :func:`to_jsonable`.
    path : str or os.PathLike
        The destination file.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TypeError
        If ``obj`` holds something :func:`to_jsonable` cannot convert.
    """
    buf = io.StringIO()
    json.dump(to_jsonable(obj), buf, indent=2, allow_nan=False)
    buf.write("\n")
    return atomic_write_text(path, buf.getvalue())


# ----------------------------------------------------------------------------------------
# output directory
# ----------------------------------------------------------------------------------------


def prepare_output_dir(path: str | os.PathLike[str], figures: bool = True) -> Path:
    """Create the output directory ``path`` and, if ``figures``, its ``figures/`` subdirectory.

    Each is created if needed. Existing contents are left alone.

    Parameters
    ----------
    path : str or os.PathLike
        The output directory.
    figures : bool, optional
        Whether to create the ``figures/`` subdirectory too. Default: True.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    NotADirectoryError
        If ``path`` exists and is not a directory.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out} exists and is not a directory")
    (out / "figures" if figures else out).mkdir(parents=True, exist_ok=True)
    return out


# --- can an output go there? (checked before any work) ---------------------------


def _probe_writable(directory: Path) -> str | None:
    """Why no entry can be made in the existing ``directory``, else None (it creates and
    removes an empty directory there: permission bits alone do not tell, e.g. for root
    or on a read-only file system)."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".slungload-probe-", dir=directory))
    except OSError as e:
        return e.strerror or str(e)
    return None


def out_dir_error(path: Path, option: str = "--out", subdirs: Sequence[str] = ()) -> str | None:
    """The one-line message if ``path`` cannot be (or hold) the output directory, else None.

    It must be a directory or creatable, writable, and its ``subdirs`` (e.g. the figures)
    directories or absent. Checked before any work, so that a run is never flown to be lost
    at the end; nothing is left behind.

    Parameters
    ----------
    path : pathlib.Path
        The output directory.
    option : str, optional
        The option named in the message. Default: ``"--out"``.
    subdirs : sequence of str, optional
        Subdirectories of ``path`` that must be directories or absent. Default: ``()``.

    Returns
    -------
    str or None
        The message, or None if the directory can be used.
    """
    for part in path.parts:
        n = len(os.fsencode(part))
        if n > 255:
            return f"{option}: a name in the path is {n} bytes, over the 255 a file system takes"
    try:
        path.resolve(strict=False)
    except (RuntimeError, OSError) as e:  # a symlink loop
        return f"{option}: {path} cannot be resolved ({e.__class__.__name__}: a link loop?)"
    if path.is_symlink() and not path.exists():
        return f"{option}: {path} is a link to nothing ({os.readlink(path)})"
    if path.exists() and not path.is_dir():
        return f"{option}: {path} exists and is not a directory"
    for sub in subdirs:
        if (path / sub).exists() and not (path / sub).is_dir():
            return f"{option}: {path / sub} exists and is not a directory"
    existing = path.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        return f"{option}: cannot create {path} ({existing} is not a directory)"
    if why := _probe_writable(existing):
        if existing != path.absolute():
            return f"{option}: cannot create {path}: {existing} takes no new entries ({why})"
        return f"{option}: cannot write in {existing} ({why})"
    return None


def out_file_error(path: Path, option: str = "--out") -> str | None:
    """The one-line message if the file ``path`` cannot be written, else None.

    Parameters
    ----------
    path : pathlib.Path
        The output file.
    option : str, optional
        The option named in the message. Default: ``"--out"``.

    Returns
    -------
    str or None
        The message, or None if the file can be written.
    """
    if path.is_dir():
        return f"{option}: {path} is a directory"
    parent = path.absolute().parent
    if not parent.is_dir():
        return f"{option}: directory {path.parent} does not exist"
    if why := _probe_writable(parent):
        return f"{option}: cannot write in {parent} ({why})"
    return None
