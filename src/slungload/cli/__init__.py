"""The command line, one module per command: ``run``, ``mission``, ``margins``,
``tune``, ``reproduce``, ``montecarlo``, ``animate`` (``slungload.cli.<command>``); what
they share (options, exit codes, the failure helper) is :mod:`slungload.cli.options`.

The shell only: every input is validated before any work starts (one line naming the
field on error, exit code 2, nothing written), missions fly through
:func:`slungload.fly`, and outputs are written atomically.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from slungload.cli.options import (  # noqa: F401  (the exit-code table, for callers)
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_RUN_FAILED,
    err,
    out,
    version,
)
from slungload.config import one_line

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    # plain help: rich's markup would take "[gains]" or "[seed, i]" in a help text for a
    # style tag and drop it
    rich_markup_mode=None,
    help="Plan and fly a quadrotor that picks up a cable-suspended load and carries it.",
    context_settings={"help_option_names": ["-h", "--help"]},
    # an unexpected exception is main()'s: one line and a log, not a page of traceback
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        from slungload import __version__

        out.print(f"slungload {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _housekeeping(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    # at the start of every command: the compile caches of earlier versions go
    # (slungload._numba_cache.prune_stale; never the one in use)
    from slungload._numba_cache import prune_stale
    from slungload.cli.options import exit_on_sigterm

    exit_on_sigterm()  # so that `kill` leaves no temporary file behind
    prune_stale()


def _register_commands() -> None:
    from slungload.cli.animate import animate_command
    from slungload.cli.margins import margins_cmd
    from slungload.cli.mission import mission_cmd
    from slungload.cli.montecarlo import montecarlo_command
    from slungload.cli.reproduce import reproduce_command
    from slungload.cli.run import run
    from slungload.cli.tune import tune_command

    app.command("run")(run)
    app.command("mission")(mission_cmd)
    app.command("margins")(margins_cmd)
    app.command("tune")(tune_command)
    app.command("reproduce")(reproduce_command)
    app.command("montecarlo")(montecarlo_command)
    app.command("animate")(animate_command)


_register_commands()


class _PipeSafeStdout:
    """``sys.stdout`` for the command: when its reader closes the pipe early
    (``slungload mission | head``), the rest of the output is dropped and the command
    finishes its work and exits as it would have (click's default exits 1, the code of
    a diverged run, and a command that still had files to write lost them)."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._broken = False

    def write(self, text: str) -> int:
        if not self._broken:
            try:
                self._stream.write(text)
            except BrokenPipeError:
                self._drop()
        return len(text)

    def flush(self) -> None:
        if not self._broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._drop()

    def _drop(self) -> None:
        self._broken = True
        # the interpreter flushes the real stdout at exit: make that flush succeed
        # (Python's documented recipe for SIGPIPE)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, self._stream.fileno())
        os.close(devnull)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def crash_log(exc: BaseException) -> Path | None:
    """Write the traceback of ``exc`` to a new file and return its path (None if no
    directory takes it): ``$SLUNGLOAD_LOG_DIR``, else the system's temporary directory."""
    import tempfile
    import traceback

    text = "".join(traceback.format_exception(exc))
    text = f"slungload {version()}, python {sys.version.split()[0]}\n{' '.join(sys.argv)}\n{text}"
    for d in (os.environ.get("SLUNGLOAD_LOG_DIR"), tempfile.gettempdir()):
        if not d:
            continue
        try:
            fd, name = tempfile.mkstemp(prefix="slungload-error-", suffix=".log", dir=d)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            return Path(name)
        except OSError:
            continue
    return None


def main() -> None:
    """The ``slungload`` command (the Typer app, its stdout safe for an early-closed pipe).

    Whatever escapes the commands' own checks ends in one line naming the exception and
    the log holding its traceback (:func:`crash_log`), exit status 3."""
    from typer import _click as click  # (typer carries its own click)

    sys.stdout = _PipeSafeStdout(sys.stdout)  # type: ignore[assignment]
    try:
        # not standalone: a usage error is ours to print, in one line (click's takes
        # three); the commands' exit codes come back as the return value
        rv = app(standalone_mode=False)
    except click.exceptions.ClickException as e:
        if type(e).__name__ == "NoArgsIsHelpError":  # `slungload` alone: the help
            e.show()
        else:
            hint = f" (see {e.ctx.command_path} -h)" if getattr(e, "ctx", None) else ""
            err.print(
                one_line(f"error: {e.format_message()}{hint}"),
                highlight=False,
                markup=False,
                soft_wrap=True,
            )
        raise SystemExit(e.exit_code) from None
    except typer.Abort:  # (click's: an aborted prompt)
        raise SystemExit(EXIT_RUN_FAILED) from None
    except Exception as exc:  # (SystemExit, KeyboardInterrupt: the commands' own exits)
        log = crash_log(exc)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        where = f"traceback in {log}" if log else "no directory took the traceback"
        err.print(
            one_line(
                f"error: unexpected {type(exc).__name__}"
                + (f": {first}" if first else "")
                + f" ({where}; please report it)"
            ),
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
        raise SystemExit(EXIT_INTERNAL) from None
    raise SystemExit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
