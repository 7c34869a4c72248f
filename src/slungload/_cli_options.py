"""Command-line options that several commands share: one declaration, one check."""

from __future__ import annotations

import os
import tempfile
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from slungload.simulation.packing import MODEL_IDS

if TYPE_CHECKING:
    from slungload.config import Mission

#: the plant models of ``--model``: those the compiled core knows
MODELS = tuple(MODEL_IDS)

ModelOption = Annotated[
    str | None,
    typer.Option(
        "--model",
        help="plant model: os4 (the evaluation model), design or slow (ideal attitude);"
        " default: the mission file's [flight] model, else os4",
        show_default=False,
    ),
]


AllowCodeOption = Annotated[
    bool,
    typer.Option(
        "--allow-code",
        help="let the mission's [controller] name import and run its module:Class"
        " (a mission file is shared data: only for files you trust; same as"
        " SLUNGLOAD_ALLOW_CODE=1)",
    ),
]


def grant_code(allow_code: bool) -> None:
    """``--allow-code``: allow this process's flights to import the mission's
    ``module:Class`` (the consent of :mod:`slungload.controllers.registry`, read from
    the environment by every flight of the command, its worker threads included)."""
    if allow_code:
        from slungload.controllers.registry import ALLOW_CODE_ENV

        os.environ[ALLOW_CODE_ENV] = "1"


def resolve_model(model: str | None, m: Mission) -> str:
    """The model a command flies: ``--model`` if given, else the mission's ``[flight]
    model``, else ``"os4"``."""
    if model is not None:
        return model
    return m.flight.model or "os4"


def read_mission(path: Path | None) -> Mission:
    """The mission of ``--mission`` (the paper's without one), with its own start fit to
    fly (:func:`slungload.config.load_start_error`: the commands fly that start).
    Raises :class:`MissionError` with a one-line message that names the option."""
    from slungload.config import MissionError, default_mission, load_mission, load_start_error

    try:
        m = load_mission(path) if path is not None else default_mission()
    except MissionError as e:
        raise MissionError(f"--mission: {e}") from None
    if msg := load_start_error(m):
        raise MissionError(f"--mission: {path}: {msg}")
    return m


def model_error(model: str | None) -> str | None:
    """The one-line message for a ``--model`` not in :data:`MODELS`, else None (also for
    none given: :func:`resolve_model` then decides)."""
    if model is None or model in MODELS:
        return None
    return f"--model: must be one of {', '.join(MODELS)} (got {model!r})"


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
    """The one-line message if ``path`` cannot be (or hold) the output directory, else
    None: it must be a directory or creatable, writable, and its ``subdirs`` (e.g. the
    figures) directories or absent. Checked before any work, so that a run is never
    flown to be lost at the end; nothing is left behind."""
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
    """The one-line message if the file ``path`` cannot be written, else None."""
    if path.is_dir():
        return f"{option}: {path} is a directory"
    parent = path.absolute().parent
    if not parent.is_dir():
        return f"{option}: directory {path.parent} does not exist"
    if why := _probe_writable(parent):
        return f"{option}: cannot write in {parent} ({why})"
    return None


def sets_gains(mission_file: Path | None) -> bool:
    """The ``--mission`` file (already loaded and validated) has a ``[gains]`` table of its
    own: `run`, `montecarlo` and `tune` then start from its gains, not a gain set's."""
    if mission_file is None:
        return False
    return "gains" in tomllib.loads(mission_file.read_text(encoding="utf-8"))


class Terminated(SystemExit):
    """SIGTERM arrived (``kill``, a job scheduler's stop): raised in the main thread, so
    that clean-ups run as after Ctrl-C. Exit code 143 (128 + SIGTERM)."""


#: the signals that arrived (SIGTERM, SIGINT), for code that finds its exception lost:
#: one raised while a finalizer runs (numba compiling) is printed and dropped by Python
_SIGNALLED: list[int] = []


def signalled() -> int | None:
    """The exit status a signal that arrived asks for (143, 130), or None."""
    return 128 + _SIGNALLED[0] if _SIGNALLED else None


def _stop_running_flights() -> None:
    """Ask the flights under way to stop (from a signal handler: no lock taken)."""
    import sys

    mission = sys.modules.get("slungload.simulation.mission")
    if mission is not None:
        mission.stop_flights(lock=False)


def _raise_terminated(signum: int, frame: object) -> None:
    _SIGNALLED.append(signum)
    _stop_running_flights()
    raise Terminated(128 + signum)


def _raise_interrupt(signum: int, frame: object) -> None:
    _SIGNALLED.append(signum)
    _stop_running_flights()
    raise KeyboardInterrupt


def exit_on_sigterm() -> None:
    """Make SIGTERM raise :class:`Terminated` instead of killing the process where it
    stands, which left the temporary file of an atomic write behind (and a Monte Carlo
    study without its resume hint). Installed at the start of every command; a handler
    that a host program set, or a call off the main thread, is left alone."""
    import signal
    import sys
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    _SIGNALLED.clear()  # (a command run in-process after another was signalled)
    mission = sys.modules.get("slungload.simulation.mission")
    if mission is not None:
        mission._STOP_REQUESTED[0] = False
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _raise_terminated)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _raise_interrupt)
