"""The interactive 3D view of a flight: one self-contained HTML file (plotly).

:func:`write_flight_html` writes ``flight.html`` with plotly.js embedded
(``include_plotlyjs=True``), so it opens offline in any browser.  The scene, in world
coordinates (m, z up), shows:

- the surface (a translucent plane at its height);
- the flown paths of the load and of the quadrotor, or of each of a team's quadrotors
  (solid);
- the references: the quadrotor reference of the pull phase (one vehicle) and the load
  reference of the transport phase (dashed);
- animation frames (decimated to at most ``max_frames``) with a time slider and
  play/pause: each cable (solid when taut, dashed and sagging when slack), each
  quadrotor's arms from its attitude, and the load.

One vehicle and a team are drawn by the same code (:meth:`RunData.vehicles` gives the
``n`` vehicles of a row, ``n = 1`` for one).  A team's traces are named
``quadrotor {j} path``, ``quadrotor {j}`` and ``cable {j}`` (``j`` from 0, the CSV's
vehicle index) and grouped per vehicle in the legend; one vehicle's are ``quadrotor
path``, ``quadrotor`` and ``cable``.

The path data are also embedded as plain JSON in
``<script type="application/json" id="slungload-flight-data">`` (keys ``t`` in s and
``load``, ``quadrotor``, ``quadrotor_reference``, ``load_reference``, each with ``x``,
``y``, ``z`` in m, ``null`` where there is no value), the same decimated samples as the
plotted paths, always including the first and the last sample.  For a team,
``quadrotor`` and ``quadrotor_reference`` are replaced by ``quadrotors`` (one such path
per vehicle) and ``frame_t`` gives the animation frames' times (s): each frame shows the
last sample at or before its time.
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
        value); for a team ``quadrotors`` (a list of such paths, one per vehicle) in place
        of ``quadrotor`` and ``quadrotor_reference``.
    """
    idx = _path_indices(run.t.size, max_points)
    data: dict[str, Any] = {"t": to_jsonable(run.t[idx])}
    if run.team is None:
        for name, body in _PATHS.items():
            data[name] = _xyz(run.positions(body)[idx])
        return data
    data["load"] = _xyz(run.positions("L")[idx])
    data["quadrotors"] = [_xyz(run.team.positions[idx, j]) for j in range(run.team.n)]
    data["load_reference"] = _xyz(run.positions("Ld")[idx])
    return data


def _moving_xyz(
    run: RunData, i: int
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, Any]]:
    """Row ``i`` drawn: each vehicle's cable trace (styled taut or slack) and body frame
    (arms and rotor discs), and the load."""
    ts = run.ts
    r_l = np.array([ts["x_L"][i], ts["y_L"][i], ts["z_L"][i]])
    cables, bodies = [], []
    for r_q, rot, length, taut in run.vehicles(i):
        body = body_points(r_q, rot, run.arm_length, n=12)
        bodies.append(_xyz(np.vstack([body["arms"], np.full((1, 3), np.nan), body["rotors"]])))
        cable = cable_curve(r_q, r_l, length, taut, run.surface_height, n=15)
        cables.append(
            {
                **_xyz(cable),
                "line": {
                    "color": COLORS["taut" if taut else "slack"],
                    "width": 5 if taut else 3,
                    "dash": "solid" if taut else "dash",
                },
            }
        )
    return cables, bodies, _xyz(r_l[None, :])


def _frame_title(run: RunData, i: int, t: float) -> str:
    phase = run.phase(i)
    if run.team is None:
        return f"t = {t:.2f} s, {phase}, cable {'taut' if run.ts['mode'][i] == 1 else 'slack'}"
    taut = run.team.taut[i]
    slack = ", ".join(str(j) for j in np.flatnonzero(~taut))
    return f"t = {t:.2f} s, {phase}, cables taut {int(taut.sum())}/{run.team.n}" + (
        f" (slack: {slack})" if slack else ""
    )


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
        The figure (world coordinates, m) and its path data (:func:`path_data`; for a
        team with ``frame_t``, the animation frames' times in s).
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
    team = run.team
    n_v = run.n_vehicles
    # one vehicle's names as they were; a team's carry the vehicle index, grouped per vehicle
    names = [("quadrotor", "cable")] if team is None else [
        (f"quadrotor {j}", f"cable {j}") for j in range(n_v)
    ]  # fmt: skip
    groups: list[dict[str, str]] = (
        [{}] if team is None else [{"legendgroup": f"quadrotor {j}"} for j in range(n_v)]
    )

    def path(xyz: dict[str, Any], label: str, color: str, dash: str, width: int, **kw: Any):
        return go.Scatter3d(
            **xyz,
            mode="lines",
            name=label,
            line={"color": color, "dash": dash, "width": width},
            customdata=paths["t"],
            hovertemplate="t = %{customdata:.3f} s<extra>" + label + "</extra>",
            **kw,
        )

    traces.append(path(paths["load"], "load path", COLORS["load"], "solid", 3))
    if team is None:
        traces.append(path(paths["quadrotor"], "quadrotor path", COLORS["body"], "solid", 3))
        traces.append(
            path(
                paths["quadrotor_reference"],
                "quadrotor reference (pull)",
                COLORS["quad_ref"],
                "dash",
                4,
            )
        )
    else:
        for j in range(n_v):
            traces.append(
                path(
                    paths["quadrotors"][j],
                    f"{names[j][0]} path",
                    COLORS["body"],
                    "solid",
                    3,
                    **groups[j],
                )
            )
    traces.append(
        path(paths["load_reference"], "load reference (transport)", COLORS["load_ref"], "dash", 4)
    )

    n_frames = min(max_frames, run.t.size)
    times = np.linspace(float(run.t[0]), float(run.t[-1]), max(n_frames, 1))
    rows = frame_rows(run.t, times)
    if team is not None:
        paths["frame_t"] = to_jsonable(times)
    moving = len(traces)  # index of the first moving trace: the cables, the bodies, the load
    cables0, bodies0, load0 = _moving_xyz(run, int(rows[0]))
    traces += [
        go.Scatter3d(**c, mode="lines", name=names[j][1], **groups[j])
        for j, c in enumerate(cables0)
    ]
    traces += [
        go.Scatter3d(
            **b, mode="lines", name=names[j][0], line={"color": COLORS["body"], "width": 6},
            **groups[j],
        )
        for j, b in enumerate(bodies0)
    ]  # fmt: skip
    traces.append(
        go.Scatter3d(
            **load0, mode="markers", name="load", marker={"color": COLORS["load"], "size": 6}
        )
    )
    moved = list(range(moving, moving + 2 * n_v + 1))
    frames, steps = [], []
    for k, i in enumerate(rows.tolist()):
        cables, bodies, load = _moving_xyz(run, i)
        name = f"{times[k]:.2f}"
        frames.append(
            go.Frame(
                name=name,
                data=[go.Scatter3d(**d) for d in (*cables, *bodies, load)],
                traces=moved,
                layout={"title": {"text": _frame_title(run, i, float(times[k]))}},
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
    title = "slungload flight" + ("" if team is None else f": a team of {n_v}")
    title += f" ({run.model} model)" if run.model else ""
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
