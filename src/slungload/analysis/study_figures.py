"""Figures of a Monte Carlo study: error histograms and the worst runs' paths."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slungload.analysis.figures import save_figure


def _finite_mm(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    v = [r[key] for r in rows if r.get(key) is not None]
    a = 1e3 * np.array(v, float)
    return a[np.isfinite(a) & (a > 0)]


def histogram_bins(a: np.ndarray, n: int = 30) -> tuple[np.ndarray | int, str]:
    """Bins and axis scale for the positive values ``a``.

    ``n`` log-spaced bins on a log axis when they span more than a decade, else linear
    ones (a log axis over a narrow range labels its minor ticks on top of each other).

    Parameters
    ----------
    a : numpy.ndarray
        The values (in the histogram's unit), not empty.
    n : int, optional
        The number of bin edges. Default: 30.

    Returns
    -------
    tuple of (numpy.ndarray or int, str)
        The bin edges (or 10 bins when all values are equal) and the axis scale,
        ``"log"`` or ``"linear"``.
    """
    lo, hi = float(np.min(a)), float(np.max(a))
    if lo > 0.0 and hi > 10.0 * lo:
        return np.geomspace(lo, hi * 1.0001, n), "log"
    if hi > lo:
        return np.linspace(lo, hi, n), "linear"
    return 10, "linear"


def error_histograms(rows: Sequence[dict[str, Any]], path: Path, title: str) -> Path:
    """Histograms (mm; :func:`histogram_bins`) of the errors of all runs, and status counts.

    The errors are the pull and transport errors of all runs that produced them; the
    last panel is the count of each status.

    Parameters
    ----------
    rows : sequence of dict of str to Any
        The study's summary rows (errors in m, ``success`` and ``status``).
    path : pathlib.Path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    from slungload.study.montecarlo import ERROR_LABELS

    shown = ("pull_max_quad_error_m", "transport_max_load_error_m", "transport_final_load_error_m")
    panels = tuple((key, f"{ERROR_LABELS[key]} (mm)") for key in shown)
    for ax, (key, label) in zip(axes.ravel(), panels, strict=False):
        a = _finite_mm(rows, key)
        if a.size:
            bins, scale = histogram_bins(a)
            ax.hist(a, bins=bins, color="C0", alpha=0.8)
            ax.set_xscale(scale)
            for p, ls in ((50, "-"), (95, "--")):
                ax.axvline(np.percentile(a, p), color="k", ls=ls, lw=1, label=f"p{p}")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
    ax = axes[1, 1]
    counts: dict[str, int] = {}
    for r in rows:
        key = (
            "success"
            if r["success"]
            else str(r["status"]) + ("" if r["status"] != "ok" else " (miss)")
        )
        counts[key] = counts.get(key, 0) + 1
    names = sorted(counts)
    ax.bar(
        names, [counts[k] for k in names], color=["C2" if k == "success" else "C3" for k in names]
    )
    ax.set_ylabel("runs")
    ax.set_title("outcome")
    ax.tick_params(axis="x", labelrotation=20)
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def worst_paths(results: Sequence[tuple[int, Any]], path: Path, title: str) -> Path:
    """Load paths of the worst runs: top view and height, each with its transport reference.

    Parameters
    ----------
    results : sequence of tuple of (int, FlightResult)
        The worst runs, ``(index, FlightResult)``.
    path : pathlib.Path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.5))
    for k, (index, r) in enumerate(results):
        ts = r.timeseries()
        c = f"C{k % 10}"
        top.plot(ts["x_L"], ts["y_L"], color=c, lw=1, label=f"run {index}: {r.status}")
        side.plot(ts["t"], ts["z_L"], color=c, lw=1)
        ref = np.isfinite(ts["x_Ld"])
        top.plot(ts["x_Ld"][ref], ts["y_Ld"][ref], color=c, lw=0.8, ls="--")
        side.plot(ts["t"][ref], ts["z_Ld"][ref], color=c, lw=0.8, ls="--")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(fontsize=7)
    top.set_title("load, top view (dashed: reference)")
    side.set_xlabel("t (s)")
    side.set_ylabel("z_L (m)")
    side.set_title("load height")
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
