"""Drawing the frames (matplotlib 3D, blitted) and writing the MP4 or GIF
(:func:`render_animation`, :func:`animate_run`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from slungload.analysis.animation.data import (
    RunData,
    load_run,
)
from slungload.analysis.animation.frames import (
    body_points,
    cable_curve,
    frame_rows,
    frame_times,
    scene_limits,
)
from slungload.analysis.animation.plan import (
    AnimationPlan,
)

DPI = 100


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


def _console():
    from rich.console import Console

    return Console(stderr=True)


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

        who = "quadrotor" if run.team is None else f"quadrotors ({run.team.n})"
        handles = [
            Line2D([], [], color=COLORS["body"], linewidth=2.5, label=who),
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

    def _status(self, i: int) -> str:
        run, ts = self.run, self.run.ts
        ground = "  load on surface" if ts["load_on_ground"][i] == 1 else ""
        phase = run.phase(i)
        if run.team is None:
            mode = _MODES.get(int(ts["mode"][i]), "?")
            return f"phase: {phase:<9}  cable: {mode}{ground}"
        return f"phase: {phase:<9}  cables taut: {int(run.team.taut[i].sum())}/{run.team.n}{ground}"

    def frame(self, k: int, t_frame: float) -> np.ndarray:
        """Draw frame ``k`` (mission time ``t_frame``, s); return the RGBA pixels."""
        run, i = self.run, int(self.rows[k])
        ts = run.ts
        r_l = np.array([ts["x_L"][i], ts["y_L"][i], ts["z_L"][i]])
        for key, artist in self.trav.items():
            p = self.refs[key][: k + 1]
            artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        nan = np.full((1, 3), np.nan)
        parts: dict[str, list[np.ndarray]] = {"arms": [], "rotors": [], "stick": []}
        cables: dict[bool, list[np.ndarray]] = {True: [], False: []}
        vs = run.vehicles(i)
        for r_q, rot, length, taut in vs:  # NaN rows break the lines
            body = body_points(r_q, rot, run.arm_length)
            for name in parts:
                parts[name] += [body[name], nan]
            cables[taut] += [cable_curve(r_q, r_l, length, taut, run.surface_height), nan]
        for artist, name in ((self.arms, "arms"), (self.rotors, "rotors"), (self.stick, "stick")):
            p = np.vstack(parts[name])
            artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        for artist, taut in ((self.taut, True), (self.slack, False)):
            if cables[taut]:
                p = np.vstack(cables[taut])
                artist.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
            else:
                artist.set_data_3d([], [], [])
        self.load.set_data_3d([r_l[0]], [r_l[1]], [r_l[2]])
        h = run.surface_height
        below = np.array([v[0] for v in vs] + [r_l])
        self.shadow.set_data_3d(below[:, 0], below[:, 1], np.full(len(below), h))
        status = self._status(i)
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
