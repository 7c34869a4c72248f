"""``slungload animate``: render a run directory's flight (:mod:`slungload.analysis.animation`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from slungload.analysis.animation import (
    DEFAULT_FPS,
    DEFAULT_SIZE,
    AnimationInputError,
    load_run,
    plan_animation,
    run_with_progress,
)
from slungload.cli.options import fail


def animate_command(
    run_dir: Annotated[
        Path,
        typer.Argument(
            metavar="RUN_DIR", help="a run directory written by `slungload run`", show_default=False
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="animation file (.mp4 or .gif; default RUN_DIR/flight.mp4)"),
    ] = None,
    fmt: Annotated[
        str | None,
        typer.Option("--format", help="mp4 or gif (default: from --out, else mp4)"),
    ] = None,
    fps: Annotated[
        str,
        typer.Option("--fps", metavar="N", help="frames per second: 1 to 60 (1 to 50 for a GIF)"),
    ] = str(DEFAULT_FPS),
    speed: Annotated[
        str,
        typer.Option("--speed", metavar="X", help="playback speed, times real time (0.05-100)"),
    ] = "1",
    size: Annotated[
        str, typer.Option("--size", metavar="WxH", help="frame size in pixels (even, 64-3840)")
    ] = f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}",
    html: Annotated[
        bool, typer.Option("--html/--no-html", help="also write RUN_DIR/flight.html")
    ] = True,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
) -> None:
    """Animate a flight: RUN_DIR/flight.mp4 (or .gif) and the 3D view RUN_DIR/flight.html."""
    try:
        plan = plan_animation(run_dir, out, fmt, fps, speed, size, html)
        run = load_run(run_dir)  # a broken CSV is bad input too: fail before writing
    except AnimationInputError as e:
        fail(str(e))
        raise
    run_with_progress(plan, quiet, run)
