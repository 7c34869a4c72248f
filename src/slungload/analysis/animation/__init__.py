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

A team's run (issue 20: ``x_Q{i}``.., ``taut_{i}``, ``R{jk}_Q{i}`` columns) is drawn
the same way, every vehicle with its attitude and every cable taut or slack
(:meth:`RunData.vehicles` gives a row's vehicles to the video and the HTML view alike).

Frames are rendered with matplotlib's 3D axes on the Agg canvas: the static scene
(surface, planned paths, axes) is drawn once, and each frame restores that background
and draws only the moving artists (blitting), which is several times faster than a full
redraw.  The interactive HTML view is in :mod:`slungload.analysis.view3d`.

Every file is written under a temporary name in its destination directory and moved into
place with :func:`os.replace`; bad input is rejected (:class:`AnimationInputError`)
before anything is written.
"""

from __future__ import annotations

from slungload.analysis.animation.data import (
    ATTITUDE_COLUMNS,
    AnimationInputError,
    RunData,
    load_run,
    run_timeseries_path,
)
from slungload.analysis.animation.frames import (
    body_points,
    cable_curve,
    frame_count,
    frame_rows,
    frame_times,
    scene_limits,
)
from slungload.analysis.animation.plan import (
    ANIMATE_EXTRA_HINT,
    DEFAULT_FPS,
    DEFAULT_SIZE,
    DEFAULT_SPEED,
    FORMATS,
    FPS_RANGE,
    GIF_FPS_MAX,
    RUN_DIR_ANIMATIONS,
    SIZE_RANGE,
    SPEED_RANGE,
    AnimationPlan,
    parse_fps,
    parse_size,
    parse_speed,
    plan_animation,
)
from slungload.analysis.animation.render import (
    COLORS,
    DPI,
    animate_run,
    render_animation,
    run_with_progress,
)

__all__ = [
    "ANIMATE_EXTRA_HINT",
    "ATTITUDE_COLUMNS",
    "AnimationInputError",
    "AnimationPlan",
    "COLORS",
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "DEFAULT_SPEED",
    "DPI",
    "FORMATS",
    "FPS_RANGE",
    "GIF_FPS_MAX",
    "RUN_DIR_ANIMATIONS",
    "RunData",
    "SIZE_RANGE",
    "SPEED_RANGE",
    "animate_run",
    "body_points",
    "cable_curve",
    "run_timeseries_path",
    "frame_count",
    "frame_rows",
    "frame_times",
    "load_run",
    "parse_fps",
    "parse_size",
    "parse_speed",
    "plan_animation",
    "render_animation",
    "run_with_progress",
    "scene_limits",
]
