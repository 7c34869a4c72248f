"""The interactive 3D view of a flight: one self-contained HTML file (plotly).

:func:`write_flight_html` writes ``flight.html`` with plotly.js embedded
(``include_plotlyjs=True``), so it opens offline in any browser.  The scene, in world
coordinates (m, z up), shows:

- the surface (a translucent plane at its height);
- the flown paths of the load and of the quadrotor (solid);
- the references: the quadrotor reference of the pull phase and the load reference of
  the transport phase (dashed);
- animation frames (decimated to at most ``max_frames``) with a time slider and
  play/pause: the cable (solid when taut, dashed and sagging when slack), the quadrotor
  arms from its attitude, and the load.

The path data are also embedded as plain JSON in
``<script type="application/json" id="slungload-flight-data">`` (keys ``t`` in s and
``load``, ``quadrotor``, ``quadrotor_reference``, ``load_reference``, each with ``x``,
``y``, ``z`` in m, ``null`` where there is no value), the same decimated samples as the
plotted paths, always including the first and the last sample.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from slungload.analysis.animation import (
    COLORS,
    RunData,
    body_points,
    cable_curve,
    frame_rows,
    scene_limits,
)
from slungload.analysis.io import atomic_write_text, to_jsonable

if TYPE_CHECKING:
    import plotly.graph_objects as go

__all__ = ["DATA_ELEMENT_ID", "build_figure", "path_data", "write_flight_html"]

#: id of the ``<script type="application/json">`` element holding the path data.
DATA_ELEMENT_ID = "slungload-flight-data"
MAX_PATH_POINTS = 3000
MAX_FRAMES = 150

_PATHS = {
    "load": "L",
    "quadrotor": "Q",
    "quadrotor_reference": "Qd",
    "load_reference": "Ld",
}


def _path_indices(n: int, m: int = MAX_PATH_POINTS) -> np.ndarray:
    """At most ``m`` evenly spaced row indices, always with the first and the last."""
    return np.unique(np.linspace(0, n - 1, min(n, m)).round().astype(int))


def _xyz(p: np.ndarray) -> dict[str, list[float | None]]:
    return {a: to_jsonable(p[:, j]) for j, a in enumerate("xyz")}


def path_data(run: RunData, max_points: int = MAX_PATH_POINTS) -> dict[str, Any]:
    """The decimated paths (m) and their times (s) as plain JSON types (NaN -> None).

    Parameters
    ----------
    run : RunData
        The flight.
    max_points : int, optional
        At most this many samples, always with the first and the last.
        Default: ``MAX_PATH_POINTS`` (3000).

    Returns
    -------
    dict of str to Any
        ``t`` (s) and ``load``, ``quadrotor``, ``quadrotor_reference``,
        ``load_reference``, each with ``x``, ``y``, ``z`` (m; None where there is no
        value).
    """
    idx = _path_indices(run.t.size, max_points)
    data: dict[str, Any] = {"t": to_jsonable(run.t[idx])}
    for name, body in _PATHS.items():
        data[name] = _xyz(run.positions(body)[idx])
    return data


def _body_xyz(run: RunData, i: int) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    ts = run.ts
    r_q = np.array([ts["x_Q"][i], ts["y_Q"][i], ts["z_Q"][i]])
    r_l = np.array([ts["x_L"][i], ts["y_L"][i], ts["z_L"][i]])
    taut = bool(ts["mode"][i] == 1)
    body = body_points(r_q, run.attitude[i], run.arm_length, n=12)
    frame = np.vstack([body["arms"], np.full((1, 3), np.nan), body["rotors"]])
    cable = cable_curve(r_q, r_l, run.cable_length, taut, run.surface_height, n=15)
    cable_trace = {
        **_xyz(cable),
        "line": {
            "color": COLORS["taut" if taut else "slack"],
            "width": 5 if taut else 3,
            "dash": "solid" if taut else "dash",
        },
    }
    return cable_trace, _xyz(frame), _xyz(r_l[None, :])


def build_figure(run: RunData, max_frames: int = MAX_FRAMES) -> tuple[go.Figure, dict[str, Any]]:
    """The plotly figure of ``run`` (see the module docstring for what it shows).

    Parameters
    ----------
    run : RunData
        The flight.
    max_frames : int, optional
        At most this many animation frames. Default: ``MAX_FRAMES`` (150).

    Returns
    -------
    tuple of (plotly.graph_objects.Figure, dict)
        The figure (world coordinates, m) and its path data (:func:`path_data`).
    """
    import plotly.graph_objects as go

    paths = path_data(run)
    lim = scene_limits(run)
    spans = lim[:, 1] - lim[:, 0]  # true proportions
    h = run.surface_height
    gx, gy = np.linspace(*lim[0], 2), np.linspace(*lim[1], 2)
    traces: list[Any] = [
        go.Surface(
            x=gx.tolist(),
            y=gy.tolist(),
            z=[[h, h], [h, h]],
            showscale=False,
            opacity=0.25,
            colorscale=[[0, COLORS["surface"]], [1, COLORS["surface"]]],
            name="surface",
            hoverinfo="skip",
            showlegend=True,
        )
    ]
    styles = {
        "load": ("load path", COLORS["load"], "solid", 3),
        "quadrotor": ("quadrotor path", COLORS["body"], "solid", 3),
        "quadrotor_reference": ("quadrotor reference (pull)", COLORS["quad_ref"], "dash", 4),
        "load_reference": ("load reference (transport)", COLORS["load_ref"], "dash", 4),
    }
    for key, (label, color, dash, width) in styles.items():
        traces.append(
            go.Scatter3d(
                **paths[key],
                mode="lines",
                name=label,
                line={"color": color, "dash": dash, "width": width},
                customdata=paths["t"],
                hovertemplate="t = %{customdata:.3f} s<extra>" + label + "</extra>",
            )
        )

    n_frames = min(max_frames, run.t.size)
    times = np.linspace(float(run.t[0]), float(run.t[-1]), max(n_frames, 1))
    rows = frame_rows(run.t, times)
    moving = len(traces)  # index of the first moving trace
    cable0, body0, load0 = _body_xyz(run, int(rows[0]))
    traces += [
        go.Scatter3d(**cable0, mode="lines", name="cable"),
        go.Scatter3d(
            **body0, mode="lines", name="quadrotor", line={"color": COLORS["body"], "width": 6}
        ),
        go.Scatter3d(
            **load0, mode="markers", name="load", marker={"color": COLORS["load"], "size": 6}
        ),
    ]
    frames, steps = [], []
    for k, i in enumerate(rows.tolist()):
        cable, body, load = _body_xyz(run, i)
        name = f"{times[k]:.2f}"
        mode = "taut" if run.ts["mode"][i] == 1 else "slack"
        phase = "pull" if run.ts["phase"][i] == 0 else "transport"
        frames.append(
            go.Frame(
                name=name,
                data=[go.Scatter3d(**cable), go.Scatter3d(**body), go.Scatter3d(**load)],
                traces=[moving, moving + 1, moving + 2],
                layout={"title": {"text": f"t = {times[k]:.2f} s, {phase}, cable {mode}"}},
            )
        )
        steps.append(
            {
                "label": name,
                "method": "animate",
                "args": [
                    [name],
                    {
                        "mode": "immediate",
                        "frame": {"duration": 0, "redraw": True},
                        "transition": {"duration": 0},
                    },
                ],
            }
        )
    dt_ms = 1000.0 * float(times[1] - times[0]) if times.size > 1 else 100.0
    title = "slungload flight" + (f" ({run.model} model)" if run.model else "")
    layout = go.Layout(
        title={"text": title},
        scene={
            "xaxis": {"title": {"text": "x (m)"}, "range": lim[0].tolist()},
            "yaxis": {"title": {"text": "y (m)"}, "range": lim[1].tolist()},
            "zaxis": {"title": {"text": "z (m)"}, "range": lim[2].tolist()},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", (spans / spans.max()).tolist(), strict=True)),
        },
        legend={"x": 0.0, "y": 1.0},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        updatemenus=[
            {
                "type": "buttons",
                "showactive": False,
                "x": 0.05,
                "y": 0.05,
                "xanchor": "left",
                "buttons": [
                    {
                        "label": "play",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                "frame": {"duration": dt_ms, "redraw": True},
                                "fromcurrent": True,
                                "transition": {"duration": 0},
                            },
                        ],
                    },
                    {
                        "label": "pause",
                        "method": "animate",
                        "args": [
                            [None],
                            {"frame": {"duration": 0, "redraw": False}, "mode": "immediate"},
                        ],
                    },
                ],
            }
        ],
        sliders=[
            {
                "active": 0,
                "steps": steps,
                "x": 0.15,
                "len": 0.8,
                "y": 0.05,
                "currentvalue": {"prefix": "t (s) = "},
            }
        ],
    )
    return go.Figure(data=traces, layout=layout, frames=frames), paths


def write_flight_html(
    run: RunData, path: str | os.PathLike[str], max_frames: int = MAX_FRAMES
) -> Path:
    """Write the self-contained interactive view of ``run`` to ``path`` (atomically).

    Parameters
    ----------
    run : RunData
        The flight.
    path : str or os.PathLike
        The HTML file to write.
    max_frames : int, optional
        At most this many animation frames. Default: ``MAX_FRAMES`` (150).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    fig, paths = build_figure(run, max_frames)
    html = fig.to_html(include_plotlyjs=True, full_html=True, auto_play=False)
    blob = json.dumps(paths, allow_nan=False, separators=(",", ":"))
    script = f'<script type="application/json" id="{DATA_ELEMENT_ID}">{blob}</script>\n'
    head, sep, tail = html.rpartition("</body>")
    html = head + script + sep + tail if sep else html + script
    return atomic_write_text(path, html)
