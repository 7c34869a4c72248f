"""The figure of a team's flight (issue 20, docs/team.md): the paths seen from above and
from the side, the load's error, and the cables' tensions."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from slungload.analysis.figures import plt, save_figure


def _vehicles(ts: Mapping[str, Any]) -> int:
    n = 0
    while f"x_Q{n}" in ts:
        n += 1
    return n


def write_team_figure(ts: Mapping[str, Any], metrics: Mapping[str, Any], path: Path) -> Path:
    """Write the team's figure as a PNG (atomically).

    Four panels: the vehicles' and the load's paths from above (x, y) and from the side
    (x, z), the load's distance to its path (mm), and each cable's tension (N).

    Parameters
    ----------
    ts : Mapping
        :func:`slungload.simulation.team_mission.team_timeseries`.
    metrics : Mapping
        :func:`slungload.simulation.team_mission.team_metrics` (for the title and the
        event times).
    path : pathlib.Path
        The PNG file.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    n = _vehicles(ts)
    t = np.asarray(ts["t"])
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(n):
        c = colors[i % len(colors)]
        ax[0, 0].plot(ts[f"x_Q{i}"], ts[f"y_Q{i}"], color=c, lw=1, label=f"vehicle {i}")
        ax[0, 1].plot(ts[f"x_Q{i}"], ts[f"z_Q{i}"], color=c, lw=1)
        ax[1, 1].plot(t, ts[f"T_{i}"], color=c, lw=1, label=f"cable {i}")
    for a, (u, v) in ((ax[0, 0], ("x", "y")), (ax[0, 1], ("x", "z"))):
        a.plot(ts[f"{u}_L"], ts[f"{v}_L"], "k", lw=1.5, label="load")
        a.plot(ts[f"{u}_L_ref"], ts[f"{v}_L_ref"], "k:", lw=1, label="load's path")
        a.set_xlabel(f"{u} (m)")
        a.set_ylabel(f"{v} (m)")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(True, alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("from above")
    ax[0, 1].set_title("from the side")
    ref = np.stack([np.asarray(ts[f"{a}_L_ref"]) for a in "xyz"], 1)
    load = np.stack([np.asarray(ts[f"{a}_L"]) for a in "xyz"], 1)
    on = np.isfinite(ref[:, 0])
    ax[1, 0].plot(t[on], 1e3 * np.linalg.norm(load[on] - ref[on], axis=1), "k", lw=1)
    ax[1, 0].set_xlabel("t (s)")
    ax[1, 0].set_ylabel("load error (mm)")
    ax[1, 0].set_title("the load's distance to its path (transport)")
    ax[1, 0].grid(True, alpha=0.3)
    ax[1, 1].set_xlabel("t (s)")
    ax[1, 1].set_ylabel("tension (N)")
    ax[1, 1].set_title("cable tensions")
    for key, style in (("t_liftoff_s", "--"), ("t_switch_s", ":")):
        if metrics.get(key) is not None:
            ax[1, 1].axvline(metrics[key], color="grey", ls=style, lw=0.8)
    ax[1, 1].legend(fontsize=8)
    ax[1, 1].grid(True, alpha=0.3)
    fig.suptitle(f"a team of {n} ({metrics.get('model', '?')} model): {metrics.get('status', '?')}")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
