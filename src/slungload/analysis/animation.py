"""``slungload animate``: a video of a flight, drawn from a run directory.

:func:`animate_run` reads the output of ``slungload run`` (``timeseries.csv``, and
``mission.toml`` / ``metrics.json`` when present) and writes an MP4 (H.264 through the
ffmpeg binary shipped by the ``imageio-ffmpeg`` package) or a GIF (Pillow).  Each frame
shows, in world coordinates (m, z up):

- the quadrotor body from its attitude (columns ``R00``..``R22``, body -> world): the two
  arms (rotors 1 on +y, 2 on -x, 3 on -y, 4 on +x, as in eq. 1), a rotor disc at each arm
  tip and a short stick along the body z axis (the thrust direction);
- the cable: a straight solid line when taut, a dashed sagging curve when slack;
- the load (a point mass) and, faint on the surface, the shadows of load and quadrotor;
- the surface as a grid at its height;
- the desired paths: the quadrotor reference of the pull phase and the load reference of
  the transport phase, the whole planned path faint and the part travelled so far solid;
- a time stamp (s, mission time) with the phase and the cable mode in the title.

Frames are rendered with matplotlib's 3D axes on the Agg canvas: the static scene
(surface, planned paths, axes) is drawn once, and each frame restores that background
and draws only the moving artists (blitting), which is several times faster than a full
redraw.  The interactive HTML view is in :mod:`slungload.analysis.view3d`.

Every file is written under a temporary name in its destination directory and moved into
place with :func:`os.replace`; bad input is rejected (:class:`AnimationInputError`)
before anything is written.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slungload._checks import install_hint

__all__ = [
    "ANIMATE_EXTRA_HINT",
    "AnimationInputError",
    "AnimationPlan",
    "RunData",
    "animate_run",
    "body_points",
    "cable_curve",
    "frame_rows",
    "frame_times",
    "load_run",
    "plan_animation",
    "render_animation",
]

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
DPI = 100

ATTITUDE_COLUMNS = tuple(f"R{i}{j}" for i in range(3) for j in range(3))
_REQUIRED = ("t", "phase", "mode", "x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L")
_PHASES = {0: "pull", 1: "transport"}
_MODES = {0: "slack", 1: "taut"}

# colours of the scene (also used by the HTML view)
COLORS = {
    "body": "#1d3557",
    "rotor": "#457b9d",
    "load": "#c1121f",
    "taut": "#222222",
    "slack": "#7a7a7a",
    "quad_ref": "#2a9d8f",
    "load_ref": "#e76f51",
    "surface": "#8d99ae",
    "shadow": "#6c757d",
}


class AnimationInputError(ValueError):
    """Bad input to ``slungload animate``: the message names the option and its range."""


def _console():
    from rich.console import Console

    return Console(stderr=True)


# ----------------------------------------------------------------------------------------
# the run
# ----------------------------------------------------------------------------------------


@dataclass
class RunData:
    """A run directory read for drawing.

    ``ts`` holds the CSV columns (SI units); lengths are in m.  ``attitude`` is an
    (n, 3, 3) array of body -> world rotation matrices (identity rows where the CSV has
    none).  ``notes`` are one-line remarks to show the user once (e.g. no attitude).
    """

    run_dir: Path
    ts: dict[str, np.ndarray]
    attitude: np.ndarray
    has_attitude: bool
    cable_length: float
    surface_height: float
    arm_length: float
    model: str | None = None
    status: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def t(self) -> np.ndarray:
        return self.ts["t"]

    def positions(self, body: str) -> np.ndarray:
        """(n, 3) positions (m) of ``body``: ``Q``, ``L``, ``Qd`` or ``Ld`` (NaN: none)."""
        return np.column_stack([self.ts[f"{a}_{body}"] for a in "xyz"])


def _check_run_dir(run_dir: Path) -> Path:
    if not run_dir.exists():
        raise AnimationInputError(f"RUN_DIR: {run_dir} does not exist (run `slungload run`)")
    if not run_dir.is_dir():
        raise AnimationInputError(f"RUN_DIR: {run_dir} is not a directory")
    csv = run_dir / "timeseries.csv"
    if not csv.is_file():
        raise AnimationInputError(
            f"RUN_DIR: {run_dir} has no timeseries.csv (the output of `slungload run`)"
        )
    return csv


def load_run(run_dir: str | os.PathLike[str]) -> RunData:
    """Read ``timeseries.csv`` (required), ``mission.toml`` and ``metrics.json`` of a run.

    Without ``mission.toml`` the default mission's cable length, surface height and arm
    length are used; without attitude columns the body is drawn level.  Both cases add a
    note.

    Parameters
    ----------
    run_dir : str or os.PathLike
        The run directory.

    Returns
    -------
    RunData
        The time series (SI units), attitude, sizes (m), model, status and notes.

    Raises
    ------
    AnimationInputError
        For a missing or unreadable CSV.
    """
    from slungload.analysis.io import read_timeseries_csv
    from slungload.config import MissionError, default_mission, load_mission

    run_dir = Path(run_dir)
    csv = _check_run_dir(run_dir)
    try:
        ts = read_timeseries_csv(csv)
    except (ValueError, OSError, UnicodeDecodeError) as e:
        raise AnimationInputError(f"RUN_DIR: {csv}: {e}") from None
    missing = [c for c in _REQUIRED if c not in ts]
    if missing:
        raise AnimationInputError(f"RUN_DIR: {csv} lacks the columns {', '.join(missing)}")
    n = ts["t"].size
    if n == 0:
        raise AnimationInputError(f"RUN_DIR: {csv} has no rows")
    for c in ("x_Qd", "y_Qd", "z_Qd", "x_Ld", "y_Ld", "z_Ld"):
        ts.setdefault(c, np.full(n, np.nan))
    ts.setdefault("load_on_ground", np.zeros(n, dtype=np.int64))

    notes: list[str] = []
    # The CSV is time-ordered, except that a diverging run may end on rows whose time or
    # positions are not finite: the animation stops at the last finite state.
    pos = np.stack([ts[c] for c in ("x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L")], axis=1)
    finite = np.isfinite(ts["t"]) & np.all(np.isfinite(pos), axis=1)
    if not np.all(finite):
        ts = {k: v[finite] for k, v in ts.items()}
        n = ts["t"].size
        if n == 0:
            raise AnimationInputError(f"RUN_DIR: {csv} has no row with a finite time and state")
        notes.append(f"rows with a non-finite time or state left out: {int(np.sum(~finite))}")
    if n > 1 and not np.all(np.diff(ts["t"]) >= 0.0):
        raise AnimationInputError(f"RUN_DIR: {csv}: its times go backwards (t must not decrease)")

    has_attitude = all(c in ts for c in ATTITUDE_COLUMNS)
    attitude = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    if has_attitude:
        r = np.stack([ts[c] for c in ATTITUDE_COLUMNS], axis=1).reshape(n, 3, 3)
        ok = np.all(np.isfinite(r), axis=(1, 2))
        attitude[ok] = r[ok]
        has_attitude = bool(np.any(ok))
    if not has_attitude:
        notes.append(
            "timeseries.csv has no attitude columns R00..R22 (written by an older "
            "slungload): the quadrotor body is drawn level"
        )

    mission = None
    mission_file = run_dir / "mission.toml"
    if mission_file.is_file():
        try:
            mission = load_mission(mission_file)
        except MissionError as e:
            notes.append(f"mission.toml not readable ({e}): using the default mission's sizes")
    else:
        notes.append("no mission.toml: using the default mission's cable length and surface")
    if mission is None:
        mission = default_mission()

    model = status = None
    metrics_file = run_dir / "metrics.json"
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text(encoding="utf-8"))
            model, status = metrics.get("model"), metrics.get("status")
        except (ValueError, OSError, AttributeError):
            pass
    return RunData(
        run_dir=run_dir,
        ts=ts,
        attitude=attitude,
        has_attitude=has_attitude,
        cable_length=float(mission.cable.length),
        surface_height=float(mission.surface.height),
        arm_length=float(mission.quadrotor.arm_length),
        model=model,
        status=status,
        notes=notes,
    )


# ----------------------------------------------------------------------------------------
# frames and geometry
# ----------------------------------------------------------------------------------------


def frame_count(duration: float, fps: int, speed: float) -> int:
    """Number of frames for ``duration`` s of flight at ``fps`` shown ``speed`` x faster.

    Parameters
    ----------
    duration : float
        The flight's duration (s).
    fps : int
        Frames per second of the video.
    speed : float
        Playback speed, times real time.

    Returns
    -------
    int
        ``round(duration * fps / speed)``, at least 2.
    """
    return max(2, int(round(duration * fps / speed)))


def frame_times(t: np.ndarray, fps: int, speed: float) -> np.ndarray:
    """Mission times (s) of the frames: evenly spaced from the first to the last sample.

    There are ``round(duration * fps / speed)`` frames (at least 2), so the video lasts
    ``duration / speed`` s and its first and last frames show the first and last states.

    Parameters
    ----------
    t : numpy.ndarray
        The samples' times (s), non-decreasing.
    fps : int
        Frames per second of the video.
    speed : float
        Playback speed, times real time.

    Returns
    -------
    numpy.ndarray
        The frames' times (s).
    """
    t0, t1 = float(t[0]), float(t[-1])
    return np.linspace(t0, t1, frame_count(t1 - t0, fps, speed))


def frame_rows(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the last sample at or before each time (the later row of an event pair).

    Parameters
    ----------
    t : numpy.ndarray
        The samples' times (s), non-decreasing.
    times : numpy.ndarray
        The times (s) to look up.

    Returns
    -------
    numpy.ndarray
        The row indices, clipped to ``[0, t.size - 1]``.
    """
    return np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)


def body_points(
    r_q: np.ndarray, rot: np.ndarray, arm: float, rotor_radius: float | None = None, n: int = 16
) -> dict[str, np.ndarray]:
    """World points (m) of the quadrotor drawing at position ``r_q`` with attitude ``rot``.

    Parameters
    ----------
    r_q : numpy.ndarray
        The quadrotor's position (m), shape (3,).
    rot : numpy.ndarray
        Its attitude, the body -> world rotation matrix (3, 3).
    arm : float
        The arm length (m).
    rotor_radius : float or None, optional
        The rotor discs' radius (m). Default: None, 0.45 ``arm``.
    n : int, optional
        Segments per rotor disc. Default: 16.

    Returns
    -------
    dict of str to numpy.ndarray
        ``arms`` (5, 3): rotor 1 - rotor 3, a NaN break, rotor 2 - rotor 4; ``rotors``
        (4 (n + 2), 3): the four rotor discs (radius ``rotor_radius``) in the body x-y
        plane, separated by NaN rows; ``stick`` (2, 3): from the centre 0.6 ``arm`` along
        the body z axis (the thrust direction).
    """
    rr = 0.45 * arm if rotor_radius is None else rotor_radius
    # eq. 1 numbering: rotor 1 on +y, 2 on -x, 3 on -y, 4 on +x (body frame)
    tips = arm * np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    nan = np.full((1, 3), np.nan)
    arms_b = np.vstack([tips[0], tips[2], nan, tips[1], tips[3]])
    th = np.linspace(0.0, 2.0 * np.pi, n + 1)
    circle = np.column_stack([rr * np.cos(th), rr * np.sin(th), np.zeros_like(th)])
    rotors_b = np.vstack([np.vstack([tip + circle, nan]) for tip in tips])
    stick_b = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.6 * arm]])

    def world(p: np.ndarray) -> np.ndarray:
        return r_q + p @ rot.T

    return {"arms": world(arms_b), "rotors": world(rotors_b), "stick": world(stick_b)}


def cable_curve(
    r_q: np.ndarray,
    r_l: np.ndarray,
    length: float,
    taut: bool,
    surface_height: float = -np.inf,
    n: int = 25,
) -> np.ndarray:
    """Points (m) of the cable from the load ``r_l`` to the quadrotor ``r_q``.

    Taut: the straight segment (2 points).  Slack: the model carries no cable shape, so a
    parabola through both ends whose sag is that of a V of the cable's ``length``
    (``0.5 sqrt(length^2 - chord^2)``), hanging down (perpendicular to the chord), and
    lying on the surface where it would pass through it.  Illustrative only.

    Parameters
    ----------
    r_q : numpy.ndarray
        The quadrotor's position (m), shape (3,).
    r_l : numpy.ndarray
        The load's position (m), shape (3,).
    length : float
        The cable's length (m).
    taut : bool
        Whether the cable is taut.
    surface_height : float, optional
        The surface's height (m). Default: ``-inf`` (no surface).
    n : int, optional
        Points of the slack curve. Default: 25.

    Returns
    -------
    numpy.ndarray
        The points (m), shape (2, 3) when taut, else (n, 3).
    """
    r_q, r_l = np.asarray(r_q, float), np.asarray(r_l, float)
    if taut:
        return np.vstack([r_l, r_q])
    chord = r_q - r_l
    c = float(np.linalg.norm(chord))
    sag = 0.5 * math.sqrt(max(length * length - c * c, 0.0))
    down = np.array([0.0, 0.0, -1.0])
    u = chord / c if c > 1e-9 else np.zeros(3)
    perp = down - (down @ u) * u
    if np.linalg.norm(perp) < 1e-6:  # vertical chord: let it bow sideways
        perp = np.array([1.0, 0.0, 0.0]) - u[0] * u
    perp /= np.linalg.norm(perp)
    s = np.linspace(0.0, 1.0, n)[:, None]
    pts = r_l + s * chord + (4.0 * s * (1.0 - s)) * sag * perp
    pts[:, 2] = np.maximum(pts[:, 2], surface_height)
    return pts


def scene_limits(run: RunData, margin: float = 0.3) -> np.ndarray:
    """(3, 2) axis limits (m) holding every finite position, the body and the surface.

    Parameters
    ----------
    run : RunData
        The flight.
    margin : float, optional
        Padding (m) added to the arm length around the positions. Default: 0.3.

    Returns
    -------
    numpy.ndarray
        The limits (m), shape (3, 2): ``[low, high]`` for x, y and z.
    """
    pts = np.vstack([run.positions(b) for b in ("Q", "L", "Qd", "Ld")])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    # A diverging run can fly off by kilometres; limits follow the first 99.9 % of it.
    if pts.shape[0] > 1000:
        lo, hi = np.percentile(pts, 0.05, axis=0), np.percentile(pts, 99.95, axis=0)
    else:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo[2] = min(lo[2], run.surface_height)
    pad = margin + run.arm_length
    lim = np.column_stack([lo - pad, hi + pad])
    lim[2, 0] = min(run.surface_height, lo[2]) - 0.05
    return lim


# ----------------------------------------------------------------------------------------
# options
# ----------------------------------------------------------------------------------------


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
        _check_run_dir(run_dir)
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


# ----------------------------------------------------------------------------------------
# rendering
# ----------------------------------------------------------------------------------------


class _Scene:
    """The matplotlib figure of a run: static scene drawn once, moving artists updated."""

    def __init__(
        self,
        run: RunData,
        size: tuple[int, int],
        rows: np.ndarray,
        speed: float,
        frame_dt: float,
    ):
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D

        self.run, self.rows = run, rows
        w, h = size
        self.fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        fs = 9.0 * min(w / 960.0, h / 720.0) ** 0.5  # fonts follow the frame size
        ax = self.fig.add_axes((0.0, 0.04, 1.0, 0.86), projection="3d")
        self.ax = ax
        lim = scene_limits(run)
        ax.set_xlim(*lim[0])
        ax.set_ylim(*lim[1])
        ax.set_zlim(*lim[2])
        ax.set_box_aspect(tuple(lim[:, 1] - lim[:, 0]), zoom=1.0)  # true proportions
        ax.view_init(elev=22.0, azim=-58.0)
        for a, setter in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), strict=True):
            setter(f"{a} (m)", fontsize=fs, labelpad=-2)
        ax.tick_params(labelsize=0.85 * fs, pad=0)

        # surface: a grid at its height under the whole scene
        hgt = run.surface_height
        gx = np.linspace(*lim[0], 9)
        gy = np.linspace(*lim[1], 9)
        xx, yy = np.meshgrid(gx, gy)
        ax.plot_surface(
            xx,
            yy,
            np.full_like(xx, hgt),
            color=COLORS["surface"],
            alpha=0.12,
            linewidth=0,
            shade=False,
        )
        ax.plot_wireframe(
            xx, yy, np.full_like(xx, hgt), color=COLORS["surface"], alpha=0.45, linewidth=0.5
        )

        # planned paths, faint and whole; decimated, a line of 28k points is slow to project
        self.refs: dict[str, np.ndarray] = {}
        for key in ("Qd", "Ld"):
            p = run.positions(key)
            keep = np.all(np.isfinite(p), axis=1)
            if not np.any(keep):
                continue
            idx = np.flatnonzero(keep)
            idx = idx[np.unique(np.linspace(0, idx.size - 1, min(idx.size, 1500)).astype(int))]
            col = COLORS["quad_ref" if key == "Qd" else "load_ref"]
            ax.plot(*p[idx].T, color=col, alpha=0.35, linewidth=1.0, linestyle=(0, (4, 3)))
            self.refs[key] = p[rows]  # the travelled part, sampled at the frames

        def line(**kw: Any):
            (a,) = ax.plot([], [], [], animated=True, **kw)
            return a

        lw = 1.6 * fs / 9.0
        self.trav = {
            k: line(color=COLORS["quad_ref" if k == "Qd" else "load_ref"], linewidth=lw)
            for k in self.refs
        }
        self.shadow = line(
            color=COLORS["shadow"],
            alpha=0.4,
            linestyle="none",
            marker="o",
            markersize=4.0 * fs / 9.0,
        )
        self.taut = line(color=COLORS["taut"], linewidth=1.3 * lw)
        self.slack = line(color=COLORS["slack"], linewidth=1.1 * lw, linestyle=(0, (3, 2)))
        self.rotors = line(color=COLORS["rotor"], linewidth=0.9 * lw)
        self.arms = line(color=COLORS["body"], linewidth=2.0 * lw, solid_capstyle="round")
        self.stick = line(color=COLORS["body"], linewidth=0.9 * lw)
        self.load = line(
            color=COLORS["load"], linestyle="none", marker="o", markersize=7.0 * fs / 9.0
        )
        self.moving = [
            *self.trav.values(),
            self.shadow,
            self.taut,
            self.slack,
            self.rotors,
            self.arms,
            self.stick,
            self.load,
        ]

        handles = [
            Line2D([], [], color=COLORS["body"], linewidth=2.5, label="quadrotor"),
            Line2D([], [], color=COLORS["load"], marker="o", linestyle="none", label="load"),
            Line2D([], [], color=COLORS["taut"], label="cable taut"),
            Line2D([], [], color=COLORS["slack"], linestyle=(0, (3, 2)), label="cable slack"),
        ]
        if "Qd" in self.refs:
            handles.append(
                Line2D([], [], color=COLORS["quad_ref"], label="quadrotor reference (pull)")
            )
        if "Ld" in self.refs:
            handles.append(
                Line2D([], [], color=COLORS["load_ref"], label="load reference (transport)")
            )
        self.fig.legend(
            handles=handles,
            loc="upper right",
            fontsize=0.85 * fs,
            frameon=False,
            bbox_to_anchor=(0.99, 0.99),
        )
        sub = [f"{run.model} model" if run.model else "", f"{speed:g}x real time"]
        if not run.has_attitude:
            sub.append("attitude not in CSV: body drawn level")
        self.fig.text(
            0.015,
            0.935,
            ",  ".join(s for s in sub if s),
            fontsize=0.9 * fs,
            color="#555555",
            va="top",
        )
        # enough decimals that consecutive time stamps differ
        self._digits = max(2, int(math.ceil(-math.log10(max(frame_dt, 1e-9)))) + 1)
        text = {"fontsize": 1.35 * fs, "va": "top", "family": "monospace", "animated": True}
        self.clock = self.fig.text(0.015, 0.985, self._clock(888.0), **text)
        self.status = self.fig.text(0.3, 0.985, "", **text)

        self.canvas.draw()  # the static scene; animated artists are left out
        right = self.clock.get_window_extent(self.canvas.get_renderer()).x1
        self.status.set_x(right / w + 0.02)
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        # Text is the slowest artist to draw: the status part of the title changes only at
        # events, so it is drawn into a second cached background, only the clock each frame.
        self._status_text: str | None = None
        self._status_background = self.background

    def _clock(self, t: float) -> str:
        return f"t = {t:6.{self._digits}f} s"

    def frame(self, k: int, t_frame: float) -> np.ndarray:
        """Draw frame ``k`` (mission time ``t_frame``, s); return the RGBA pixels."""
        run, i = self.run, int(self.rows[k])
        ts = run.ts
        r_q = np.array([ts["x_Q"][i], ts["y_Q"][i], ts["z_Q"][i]])
        r_l = np.array([ts["x_L"][i], ts["y_L"][i], ts["z_L"][i]])
        taut = bool(ts["mode"][i] == 1)
        for key, artist in self.trav.items():
            p = self.refs[key][: k + 1]
            artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        body = body_points(r_q, run.attitude[i], run.arm_length)
        for artist, name in ((self.arms, "arms"), (self.rotors, "rotors"), (self.stick, "stick")):
            p = body[name]
            artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        cable = cable_curve(r_q, r_l, run.cable_length, taut, run.surface_height)
        on, off = (self.taut, self.slack) if taut else (self.slack, self.taut)
        on.set_data_3d(cable[:, 0], cable[:, 1], cable[:, 2])
        off.set_data_3d([], [], [])
        self.load.set_data_3d([r_l[0]], [r_l[1]], [r_l[2]])
        h = run.surface_height
        self.shadow.set_data_3d([r_q[0], r_l[0]], [r_q[1], r_l[1]], [h, h])
        phase = _PHASES.get(int(ts["phase"][i]), "?")
        mode = _MODES.get(int(ts["mode"][i]), "?")
        ground = "  load on surface" if ts["load_on_ground"][i] == 1 else ""
        status = f"phase: {phase:<9}  cable: {mode}{ground}"
        if status != self._status_text:
            self.canvas.restore_region(self.background)
            self.status.set_text(status)
            self.fig.draw_artist(self.status)
            self._status_background = self.canvas.copy_from_bbox(self.fig.bbox)
            self._status_text = status
        self.clock.set_text(self._clock(t_frame))

        self.canvas.restore_region(self._status_background)
        for artist in self.moving:
            self.ax.draw_artist(artist)
        self.fig.draw_artist(self.clock)
        return np.asarray(self.canvas.buffer_rgba())

    def close(self) -> None:
        self.fig.clear()


def _mp4_writer(path: Path, size: tuple[int, int], fps: int):
    import imageio_ffmpeg

    gen = imageio_ffmpeg.write_frames(
        str(path),
        size,
        pix_fmt_in="rgba",
        pix_fmt_out="yuv420p",
        fps=fps,
        codec="libx264",
        quality=7,
        macro_block_size=1,  # the size is validated even; never let ffmpeg rescale
        ffmpeg_log_level="error",
        output_params=["-movflags", "+faststart"],
    )
    gen.send(None)
    return gen


def render_animation(
    run: RunData,
    plan: AnimationPlan,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Render the frames of ``run`` into ``plan.out`` (atomically); return a summary.

    Parameters
    ----------
    run : RunData
        The flight.
    plan : AnimationPlan
        The validated options (:func:`plan_animation`).
    progress : callable or None, optional
        Called as ``progress(done, total)`` after each frame. Default: None.

    Returns
    -------
    dict of str to Any
        The summary: ``path``, ``frames``, ``size`` (W, H px), ``fps``, ``seconds`` (wall
        time spent, s) and ``bytes``.
    """
    from PIL import Image

    from slungload.analysis.io import atomic_output

    start = time.perf_counter()
    times = frame_times(run.t, plan.fps, plan.speed)
    rows = frame_rows(run.t, times)
    frame_dt = float(times[1] - times[0]) if times.size > 1 else 1.0
    scene = _Scene(run, plan.size, rows, plan.speed, frame_dt)
    n = times.size
    try:
        with atomic_output(plan.out) as tmp:
            if plan.fmt == "mp4":
                writer = _mp4_writer(tmp, plan.size, plan.fps)
                try:
                    for k in range(n):
                        writer.send(scene.frame(k, float(times[k])))
                        if progress is not None:
                            progress(k + 1, n)
                finally:
                    writer.close()
            else:
                frames: list[Image.Image] = []
                palette = None
                for k in range(n):
                    img = Image.fromarray(scene.frame(k, float(times[k]))[:, :, :3].copy())
                    # One palette for all frames (from the first): no colour flicker, and
                    # the GIF encoder can store only what changed between frames.
                    if palette is None:
                        palette = img.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
                    frames.append(img.quantize(palette=palette, dither=Image.Dither.NONE))
                    if progress is not None:
                        progress(k + 1, n)
                frames[0].save(
                    tmp,
                    format="GIF",
                    save_all=True,
                    append_images=frames[1:],
                    duration=int(round(1000.0 / plan.fps)),
                    loop=0,
                )
    finally:
        scene.close()
    return {
        "path": plan.out,
        "frames": n,
        "size": plan.size,
        "fps": plan.fps,
        "seconds": time.perf_counter() - start,
        "bytes": plan.out.stat().st_size,
    }


def animate_run(
    plan: AnimationPlan,
    echo: Callable[[str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    run: RunData | None = None,
) -> dict[str, Any]:
    """Write the animation and (``plan.html``) the HTML view of the run of ``plan``.

    Parameters
    ----------
    plan : AnimationPlan
        The validated options (:func:`plan_animation`).
    echo : callable or None, optional
        Receives one-line messages (notes, files written). Default: None (silent).
    progress : callable or None, optional
        Called as ``progress(done, total)`` after each frame. Default: None.
    run : RunData or None, optional
        The run already read with :func:`load_run`. Default: None (read here).

    Returns
    -------
    dict of str to Any
        The summary of :func:`render_animation` with ``html`` (the HTML path or None)
        added.
    """
    say = echo or (lambda s: None)
    if run is None:
        run = load_run(plan.run_dir)
    for note in [*plan.notes, *run.notes]:
        say(f"note: {note}")
    info = render_animation(run, plan, progress)
    say(
        f"wrote {info['path']} ({info['frames']} frames, {plan.size[0]}x{plan.size[1]},"
        f" {plan.fps} fps, {info['bytes'] / 1e6:.1f} MB, in {info['seconds']:.1f} s)"
    )
    info["html"] = None
    if plan.html:
        from slungload.analysis.view3d import write_flight_html

        info["html"] = write_flight_html(run, plan.html_out)
        say(f"wrote {info['html']} (interactive 3D view, works offline)")
    return info


def run_with_progress(
    plan: AnimationPlan, quiet: bool = False, run: RunData | None = None
) -> dict[str, Any]:
    """:func:`animate_run` with a progress bar on a terminal and messages on stdout.

    Parameters
    ----------
    plan : AnimationPlan
        The validated options (:func:`plan_animation`).
    quiet : bool, optional
        No progress bar. Default: False.
    run : RunData or None, optional
        The run already read with :func:`load_run`. Default: None (read here).

    Returns
    -------
    dict of str to Any
        The summary of :func:`animate_run`.
    """
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    err, out = _console(), Console()

    def echo(s: str) -> None:
        out.print(s, highlight=False, markup=False, soft_wrap=True)

    if quiet or not err.is_terminal:
        return animate_run(plan, echo, run=run)
    with Progress(
        TextColumn("[bold]rendering[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        console=err,
        transient=True,
    ) as bar:
        task = bar.add_task("frames", total=None)

        def report(k: int, n: int) -> None:
            bar.update(task, completed=k, total=n)

        return animate_run(plan, echo, report, run)
