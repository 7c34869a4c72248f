"""What the commands share: their options (one declaration, one check), the exit-code
table, the consoles, the one failure helper (:func:`fail`) and the checks every command
that flies a mission makes before it starts (:func:`load_checked`, :func:`select_gains`,
:func:`check_out_dir`)."""

from __future__ import annotations

import os
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from slungload.analysis.io import out_dir_error, out_file_error
from slungload.models.plant import MODEL_IDS, PLANTS

if TYPE_CHECKING:
    from slungload.config import Mission

# --- exit codes: every command's, in one table ------------------------------------
EXIT_OK = 0
EXIT_RUN_FAILED = 1  # the flight (or a study, a tuning, an animation) did not succeed
EXIT_BAD_INPUT = 2  # an input refused before any work: nothing has been written
EXIT_INTERNAL = 3  # an unexpected exception (a bug): one line and a log (cli.main)

err = Console(stderr=True)
out = Console()


def version() -> str:
    """The package's version (for run records and crash logs)."""
    from slungload import __version__

    return __version__


def fmt(v: object, unit: str = "", scale: float = 1.0, digits: int = 4) -> str:
    """A value for a summary table: ``-`` for None, yes/no, else ``digits`` significant
    digits of ``v * scale`` followed by ``unit``."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v * scale:.{digits}g}{unit}"  # type: ignore[operator]


def fail(message: str) -> None:
    """Print one line ``error: message`` and exit with :data:`EXIT_BAD_INPUT` (bad
    input: nothing has been written)."""
    err.print(f"error: {message}", highlight=False, markup=False, soft_wrap=True)
    raise typer.Exit(EXIT_BAD_INPUT)


#: the plant models of ``--model``: those the compiled core knows
MODELS = tuple(MODEL_IDS)
#: why `run` and `mission` refuse --gains for a team
TEAM_GAINS = (
    "--gains: a team mission takes its gains from its file: [team], and on rotor vehicles"
    " [gains.transport]'s attitude gains (on OS4 also [gains.motor])"
)

ModelOption = Annotated[
    str | None,
    typer.Option(
        "--model",
        help="plant model, one of: "
        + "; ".join(f"{p.name} ({p.summary})" for p in PLANTS)
        + ". Default: the mission file's [flight] model, else os4",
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
    model``, else ``"os4"`` (``"design"`` for a team, ``[[quadrotors]]``, whose file
    does not name its model: the design model flies the team's defaults, OS4 needs the
    motor-aware layer that ``slungload mission --team N --model os4`` writes)."""
    if model is not None:
        return model
    return m.flight.model or ("design" if m.quadrotors else "os4")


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


def load_checked(
    mission_file: Path | None, model: str | None = None, team: bool = False
) -> tuple[Mission, str]:
    """The mission to fly, its controller resolved (a ``[controller] name`` that cannot be
    imported or built is refused here, before anything is flown or written), and the
    model to fly it on (:func:`resolve_model`). A team's mission is refused unless
    ``team`` (the command flies teams and checks them itself: `run`)."""
    from slungload.config import MissionError
    from slungload.controllers.registry import make_controller

    try:
        m = read_mission(mission_file)
    except MissionError as e:
        fail(str(e))
        raise  # unreachable, for type checkers
    try:
        make_controller(m)
    except MissionError as e:
        fail(f"--mission: {e}")
    from slungload.simulation.mission import flight_error

    model = resolve_model(model, m)
    if not (team and m.quadrotors) and (msg := flight_error(m, model, start=False)):
        fail(f"--mission: {mission_file}: {msg}")  # (the start: read_mission)
    from slungload.config import plausibility_warnings

    for w in plausibility_warnings(m):
        err.print(f"warning: {w}", highlight=False, markup=False, soft_wrap=True)
    return m, model


def select_gains(m: Mission, mission_file: Path | None, spec: str | None, model: str):
    """The mission with the gains to fly, and the gain set's name for the record."""
    from slungload.config import MissionError
    from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains

    if spec is None and sets_gains(mission_file):
        # a run's own mission.toml names the set its gains came from
        return m, m.flight.gain_set or f"mission file {mission_file}"
    name = spec if spec is not None else DEFAULT_FOR_MODEL.get(model, "paper")
    try:
        return with_gains(m, load_gain_set(name)), name
    except MissionError as e:  # named by the option, as its other errors are
        fail(f"--gains: {e}")
        raise


def check_out_dir(path: Path, subdirs: Sequence[str] = ("figures",)) -> None:
    """Refuse an output directory that cannot hold the results (and its ``subdirs``,
    the figures by default) before any work starts
    (:func:`slungload.analysis.io.out_dir_error`)."""
    if bad := out_dir_error(path, subdirs=subdirs):
        fail(bad)


def check_out_file(path: Path, option: str = "--out") -> None:
    """Refuse an output file ``option`` names that cannot be written, before any work
    starts (:func:`slungload.analysis.io.out_file_error`)."""
    if bad := out_file_error(path, option):
        fail(bad)
