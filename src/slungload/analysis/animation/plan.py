"""The options of an animation, checked before anything is drawn (:func:`plan_animation`)."""

from __future__ import annotations

import importlib.util
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from slungload._checks import install_hint
from slungload.analysis.animation.data import (
    AnimationInputError,
    run_timeseries_path,
)

#: What to install for ``slungload animate`` (ffmpeg and plotly).
ANIMATE_EXTRA_HINT = install_hint("animate")


FORMATS = ("mp4", "gif")
DEFAULT_FPS = 25
DEFAULT_SPEED = 1.0
DEFAULT_SIZE = (960, 720)
FPS_RANGE = (1, 60)
# GIF frame delays are whole centiseconds and browsers slow anything under 2 cs down.
GIF_FPS_MAX = 50
SPEED_RANGE = (0.05, 100.0)
SIZE_RANGE = (64, 3840)


@dataclass
class AnimationPlan:
    """Validated options: what to write, where, and how."""

    run_dir: Path
    out: Path
    fmt: str
    fps: int
    speed: float
    size: tuple[int, int]
    html: bool
    html_out: Path
    notes: list[str] = field(default_factory=list)


def _ffmpeg_exe() -> str | None:
    """Path of the ffmpeg binary shipped by imageio-ffmpeg, or None if unavailable."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (RuntimeError, OSError):
        return None


def _have_plotly() -> bool:
    return importlib.util.find_spec("plotly") is not None


def parse_fps(text: str | int) -> int:
    """The ``--fps`` value: a whole number of frames per second in :data:`FPS_RANGE`.

    Parameters
    ----------
    text : str or int
        The value given.

    Returns
    -------
    int
        The frames per second.

    Raises
    ------
    AnimationInputError
        Naming ``--fps``, if it is not a whole number from 1 to 60.
    """
    lo, hi = FPS_RANGE
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v == int(v) and lo <= v <= hi):
        raise AnimationInputError(
            f"--fps: must be a whole number of frames per second from {lo} to {hi}"
            f" ({GIF_FPS_MAX} for GIF) (got {text!r})"
        )
    return int(v)


def parse_speed(text: str | float) -> float:
    """The ``--speed`` value: a playback speed (times real time) in :data:`SPEED_RANGE`.

    Parameters
    ----------
    text : str or float
        The value given.

    Returns
    -------
    float
        The speed, times real time.

    Raises
    ------
    AnimationInputError
        Naming ``--speed``, if it is not a number from 0.05 to 100.
    """
    lo, hi = SPEED_RANGE
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and lo <= v <= hi):
        raise AnimationInputError(
            f"--speed: must be a number from {lo:g} to {hi:g} (times real time; got {text!r})"
        )
    return v


def parse_size(text: str | tuple[int, int]) -> tuple[int, int]:
    """The ``--size`` value ``WxH``: even pixel counts in :data:`SIZE_RANGE`.

    Parameters
    ----------
    text : str or tuple of (int, int)
        ``"WxH"`` or ``(W, H)``, in pixels.

    Returns
    -------
    tuple of (int, int)
        ``(W, H)`` in pixels.

    Raises
    ------
    AnimationInputError
        Naming ``--size``, if W or H is not an even integer from 64 to 3840.
    """
    lo, hi = SIZE_RANGE
    if isinstance(text, tuple):
        text = f"{text[0]}x{text[1]}"
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    w, h = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    # H.264 in yuv420p needs even sides; keep GIFs to the same rule for one simple range
    if not all(lo <= v <= hi and v % 2 == 0 for v in (w, h)):
        raise AnimationInputError(
            f"--size: must be WxH in pixels, W and H even integers from {lo} to {hi} (got {text!r})"
        )
    return w, h


#: what `slungload animate` writes into a run directory by default: a run that does not
#: write them again removes an earlier run's (they would show another flight)
RUN_DIR_ANIMATIONS = ("flight.mp4", "flight.gif", "flight.html")


def plan_animation(
    run_dir: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    fmt: str | None = None,
    fps: str | int = DEFAULT_FPS,
    speed: str | float = DEFAULT_SPEED,
    size: str | tuple[int, int] = DEFAULT_SIZE,
    html: bool = True,
    check_run_dir: bool = True,
) -> AnimationPlan:
    """Validate every option before any work; raise :class:`AnimationInputError`.

    The format is ``fmt``, else the suffix of ``out`` (``.mp4``/``.gif``), else MP4.  When
    MP4 was not asked for explicitly and ffmpeg is unavailable, the plan falls back to a
    GIF and says so in ``notes``.

    Parameters
    ----------
    run_dir : str or os.PathLike
        The run directory.
    out : str or os.PathLike or None, optional
        The video file (``.mp4`` or ``.gif``). Default: None, ``run_dir/flight.<fmt>``.
    fmt : {"mp4", "gif"} or None, optional
        The format. Default: None, from ``out``'s suffix, else MP4.
    fps : str or int, optional
        Frames per second (:func:`parse_fps`). Default: ``DEFAULT_FPS`` (25).
    speed : str or float, optional
        Playback speed, times real time (:func:`parse_speed`). Default: ``DEFAULT_SPEED``
        (1.0).
    size : str or tuple of (int, int), optional
        Frame size ``WxH`` in pixels (:func:`parse_size`). Default: ``DEFAULT_SIZE``
        (960 x 720).
    html : bool, optional
        Also write the interactive HTML view (needs plotly). Default: True.
    check_run_dir : bool, optional
        False skips the checks of the run directory (``slungload run --animate`` plans
        before the run has written it). Default: True.

    Returns
    -------
    AnimationPlan
        The validated options, with ``notes`` (e.g. the GIF fallback).

    Raises
    ------
    AnimationInputError
        On any invalid option, before any work.
    """
    run_dir = Path(run_dir)
    if check_run_dir:
        run_timeseries_path(run_dir)
    if fmt is not None:
        fmt = fmt.lower().lstrip(".")
        if fmt not in FORMATS:
            raise AnimationInputError(
                f"--format: must be one of {', '.join(FORMATS)} (got {fmt!r})"
            )
    out_path = Path(out) if out is not None else None
    if out_path is not None:
        suffix = out_path.suffix.lower().lstrip(".")
        if suffix not in FORMATS:
            raise AnimationInputError(f"--out: must end in .mp4 or .gif (got {out_path})")
        if fmt is not None and suffix != fmt:
            raise AnimationInputError(f"--out: {out_path} does not match --format {fmt}")
        fmt = suffix
        if out_path.is_dir():
            raise AnimationInputError(f"--out: {out_path} is a directory")
        if not out_path.resolve().parent.is_dir():
            raise AnimationInputError(f"--out: directory {out_path.parent} does not exist")
    fps_v, speed_v, size_v = parse_fps(fps), parse_speed(speed), parse_size(size)

    notes: list[str] = []
    if html and not _have_plotly():
        raise AnimationInputError(
            f"the HTML view needs plotly, which is not installed: {ANIMATE_EXTRA_HINT}"
            " (or pass --no-html)"
        )
    explicit = fmt
    fmt = fmt or "mp4"
    if fmt == "mp4" and _ffmpeg_exe() is None:
        if explicit == "mp4":
            raise AnimationInputError(
                f"MP4 needs ffmpeg from imageio-ffmpeg, which is not available:"
                f" {ANIMATE_EXTRA_HINT} (or use --format gif)"
            )
        fmt = "gif"
        notes.append(
            f"ffmpeg (imageio-ffmpeg) is not available, writing a GIF instead;"
            f" for MP4: {ANIMATE_EXTRA_HINT}"
        )
    if fmt == "gif" and fps_v > GIF_FPS_MAX:
        raise AnimationInputError(
            f"--fps: must be from {FPS_RANGE[0]} to {GIF_FPS_MAX} for GIF (got {fps_v})"
        )
    if out_path is None:
        out_path = run_dir / f"flight.{fmt}"
    if check_run_dir or out is not None:
        # writable, checked before rendering (a read-only target failed after 19 s)
        from slungload.analysis.io import out_file_error

        targets = [(out_path, "--out")]
        if html and check_run_dir:
            targets.append((run_dir / "flight.html", "RUN_DIR"))
        for path, option in targets:
            if msg := out_file_error(path, option):
                raise AnimationInputError(msg)
    return AnimationPlan(
        run_dir=run_dir,
        out=out_path,
        fmt=fmt,
        fps=fps_v,
        speed=speed_v,
        size=size_v,
        html=html,
        html_out=run_dir / "flight.html",
        notes=notes,
    )
