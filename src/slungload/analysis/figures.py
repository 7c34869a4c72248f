"""The paper's Figures 2-10 drawn from a simulation time series.

:func:`write_figures` takes the time series (see :mod:`slungload.analysis.io` for the
columns) and writes one PNG per figure.  Figures whose data are missing (e.g. no
transport rows because the run diverged while pulling the cable) are skipped; only the
files actually written are returned.  Every PNG is rendered into memory and then written
with :func:`~slungload.analysis.io.atomic_write_bytes` (temporary file + ``os.replace``).
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d import Axes3D  # noqa: E402, F401  (registers the 3d projection)

from slungload.analysis.io import atomic_write_bytes  # noqa: E402

__all__ = ["FIGURE_FILES", "remove_figures", "write_figures"]

#: Figure number -> file name written by :func:`write_figures`.
FIGURE_FILES: dict[int, str] = {
    2: "fig02_desired_quadrotor_path.png",
    3: "fig03_desired_load_path.png",
    4: "fig04_quadrotor_error_pull.png",
    5: "fig05_quadrotor_path_3d.png",
    6: "fig06_rotor_speeds_pull.png",
    7: "fig07_load_error_transport.png",
    8: "fig08_psi_L.png",
    9: "fig09_psi_R.png",
    10: "fig10_rotor_speeds_transport.png",
}

DPI = 120
_AXIS_COLORS = ("tab:blue", "tab:orange", "tab:green")
_ROTOR_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
_PULL, _TRANSPORT = 0, 1
_SLACK = 0


class _Skip(Exception):
    """Raised by a figure builder when the time series lacks the data it needs."""


# ----------------------------------------------------------------------------------------
# data helpers
# ----------------------------------------------------------------------------------------


class _Series:
    """Read-only view of a time series with masked, NaN-aware column access."""

    def __init__(self, ts: Mapping[str, Any]) -> None:
        if "t" not in ts:
            raise KeyError("time series has no 't' column")
        self.t = np.asarray(ts["t"], dtype=np.float64)
        self.n = self.t.shape[0]
        self._ts = ts
        self.phase = self._int("phase")
        self.mode = self._int("mode")
        self.pull = self.phase == _PULL
        self.transport = self.phase == _TRANSPORT
        tr_idx = np.flatnonzero(self.transport)
        self.t_transport_start = float(self.t[tr_idx[0]]) if tr_idx.size else None

    def _int(self, key: str) -> np.ndarray:
        if key not in self._ts:
            return np.full(self.n, -1, dtype=np.int64)
        a = np.asarray(self._ts[key], dtype=np.float64)
        return np.where(np.isfinite(a), a, -1).astype(np.int64)

    def col(self, key: str, mask: np.ndarray | None = None) -> np.ndarray:
        """Column ``key`` as float64 (restricted to ``mask``); all-NaN if absent."""
        if key in self._ts:
            a = np.asarray(self._ts[key], dtype=np.float64)
            if a.shape != self.t.shape:
                raise ValueError(f"column {key!r} has shape {a.shape}, t has {self.t.shape}")
        else:
            a = np.full(self.n, np.nan)
        return a if mask is None else a[mask]

    def cols(self, keys: tuple[str, ...], mask: np.ndarray | None = None) -> np.ndarray:
        return np.stack([self.col(k, mask) for k in keys], axis=1)


def _require(mask: np.ndarray, *arrays: np.ndarray) -> None:
    """Skip the figure unless ``mask`` selects rows and some plotted value is finite."""
    if not np.any(mask):
        raise _Skip
    if arrays and not any(np.any(np.isfinite(a)) for a in arrays):
        raise _Skip


def _intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals [t_start, t_end] of the runs of consecutive True in ``flag``."""
    if t.size == 0:
        return []
    f = np.concatenate(([False], flag.astype(bool), [False]))
    d = np.diff(f.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return [(float(t[s]), float(t[e])) for s, e in zip(starts, ends, strict=True)]


def _title(base: str, label: str) -> str:
    return f"{base} ({label})" if label else base


def _shade_slack(ax: Any, s: _Series, t0: float) -> None:
    """Shade slack-cable intervals of the transport phase on an axis of transport time."""
    flag = s.transport & (s.mode == _SLACK)
    first = True
    for a, b in _intervals(s.t, flag):
        if b <= a:  # a single instantaneous sample: mark it with a line
            ax.axvline(a - t0, color="0.5", lw=0.8, ls=":", label="slack cable" if first else None)
        else:
            ax.axvspan(
                a - t0,
                b - t0,
                color="0.85",
                alpha=0.6,
                zorder=0,
                label="slack cable" if first else None,
            )
        first = False


# ----------------------------------------------------------------------------------------
# figure builders: each returns a Figure or raises _Skip
# ----------------------------------------------------------------------------------------

_XYZ = ("x", "y", "z")
#: the two time bases, stated on every time axis: the pull's figures and Fig. 9 (the
#: whole mission) in mission time, the transport's in time since the transport began
_MISSION_T = "mission time t (s)"
_TRANSPORT_T = "transport time t − t$_0$ (s)"


def _few_ticks(ax3: Any) -> None:
    """Few ticks per axis of a 3D plot (more run into each other and the labels)."""
    from matplotlib.ticker import MaxNLocator

    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(3))
        axis.labelpad = 8


def _fig02(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.pull
    t = s.t[m]
    rd = s.cols(("x_Qd", "y_Qd", "z_Qd"), m)
    _require(m, rd)
    fig = plt.figure(figsize=(10, 6))
    gs = fig.add_gridspec(3, 2, width_ratios=(1.6, 1.0))
    axes = [fig.add_subplot(gs[i, 0]) for i in range(3)]
    for i, ax in enumerate(axes):
        ax.plot(t, rd[:, i], color=_AXIS_COLORS[i], label=f"${_XYZ[i]}_Q^d$")
        ax.set_ylabel(f"{_XYZ[i]} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(_MISSION_T)
    ax3 = fig.add_subplot(gs[:, 1], projection="3d")
    _few_ticks(ax3)
    ok = np.all(np.isfinite(rd), axis=1)
    ax3.plot(rd[ok, 0], rd[ok, 1], rd[ok, 2], color="k", label="desired path")
    if np.any(ok):
        first, last = rd[ok][0], rd[ok][-1]
        ax3.scatter(*first, color="tab:green", marker="o", label="start")
        ax3.scatter(*last, color="tab:red", marker="x", label="end")
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(loc="upper left", fontsize=8)
    fig.suptitle(_title("Fig. 2 — desired quadrotor trajectory, pull phase", label))
    return fig


def _fig03(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.transport
    rd = s.cols(("x_Ld", "y_Ld", "z_Ld"), m)
    _require(m, rd)
    t0 = s.t_transport_start
    tt = s.t[m] - t0
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for i, ax in enumerate(axes):
        _shade_slack(ax, s, t0)
        ax.plot(tt, rd[:, i], color=_AXIS_COLORS[i], label=f"${_XYZ[i]}_L^d$")
        ax.set_ylabel(f"{_XYZ[i]} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(_TRANSPORT_T)
    fig.suptitle(_title("Fig. 3 — desired load trajectory, transport phase", label))
    return fig


def error_unit(err_m: np.ndarray) -> tuple[str, float]:
    """The unit an error axis reads best in, and its factor from metres.

    mm when the largest error is a millimetre or more, else µm (the design model's errors
    are micrometres).

    Parameters
    ----------
    err_m : numpy.ndarray
        The errors (m); NaN entries are ignored.

    Returns
    -------
    tuple of (str, float)
        ``("mm", 1e3)`` or ``("µm", 1e6)``: the unit's name and the factor from metres.
    """
    a = np.abs(np.asarray(err_m, dtype=float))
    big = float(np.nanmax(a)) if np.any(np.isfinite(a)) else 0.0
    return ("mm", 1e3) if big >= 1e-3 else ("µm", 1e6)


def _error_figure(
    t: np.ndarray,
    err_m: np.ndarray,
    sym: str,
    xlabel: str,
    title: str,
    shade: Callable[[Any], None] | None = None,
) -> Any:
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    unit, k = error_unit(err_m)
    err = k * err_m
    norm = np.sqrt(np.sum(err**2, axis=1))  # NaN where any component is NaN
    for ax in axes:
        if shade is not None:
            shade(ax)
    for i in range(3):
        axes[0].plot(t, err[:, i], color=_AXIS_COLORS[i], label=f"$e_{{{_XYZ[i]}}}$")
    axes[0].set_ylabel(f"{sym} error ({unit})")
    axes[1].plot(t, norm, color="k", label=r"$\|e\|$")
    axes[1].set_ylabel(f"error norm ({unit})")
    axes[1].set_xlabel(xlabel)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    return fig


def _fig04(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.pull
    err = s.cols(("x_Q", "y_Q", "z_Q"), m) - s.cols(("x_Qd", "y_Qd", "z_Qd"), m)
    _require(m, err)
    return _error_figure(
        s.t[m],
        err,
        "quadrotor position",
        _MISSION_T,
        _title("Fig. 4 — quadrotor tracking error $r_Q - r_Q^d$, pull phase", label),
    )


def _fig05(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.pull
    r = s.cols(("x_Q", "y_Q", "z_Q"), m)
    rd = s.cols(("x_Qd", "y_Qd", "z_Qd"), m)
    _require(m, r)
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    _few_ticks(ax)
    ok = np.all(np.isfinite(r), axis=1)
    okd = np.all(np.isfinite(rd), axis=1)
    if np.any(okd):
        ax.plot(rd[okd, 0], rd[okd, 1], rd[okd, 2], "k--", lw=1.2, label="desired path")
    ax.plot(r[ok, 0], r[ok, 1], r[ok, 2], color="tab:blue", lw=1.6, label="flown path")
    if np.any(ok):
        ax.scatter(*r[ok][0], color="tab:blue", marker="o", label="quadrotor start")
    load = s.cols(("x_L", "y_L", "z_L"))
    okl = np.all(np.isfinite(load), axis=1)
    if np.any(okl):
        ax.scatter(*load[okl][0], color="tab:red", marker="s", s=40, label="load start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(_title("Fig. 5 — flown vs desired quadrotor path, pull phase", label))
    return fig


def _rotor_figure(
    t: np.ndarray,
    w: np.ndarray,
    xlabel: str,
    title: str,
    hover_speed: float | None,
    shade: Callable[[Any], None] | None = None,
) -> Any:
    fig, ax = plt.subplots(figsize=(8, 4.8))
    if shade is not None:
        shade(ax)
    for i in range(4):
        ax.plot(t, w[:, i], color=_ROTOR_COLORS[i], lw=1.2, label=f"$\\omega_{i + 1}$")
    if hover_speed is not None and np.isfinite(hover_speed):
        ax.axhline(
            float(hover_speed), color="k", ls="--", lw=1.0, label=f"hover ({hover_speed:.1f})"
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("rotor speed (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    return fig


_ROTORS = ("w1", "w2", "w3", "w4")


def _fig06(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.pull
    w = s.cols(_ROTORS, m)
    _require(m, w)
    return _rotor_figure(
        s.t[m],
        w,
        _MISSION_T,
        _title("Fig. 6 — rotor speeds, pull phase", label),
        hover_speed,
    )


def _fig07(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.transport
    err = s.cols(("x_L", "y_L", "z_L"), m) - s.cols(("x_Ld", "y_Ld", "z_Ld"), m)
    _require(m, err)
    t0 = s.t_transport_start
    return _error_figure(
        s.t[m] - t0,
        err,
        "load position",
        _TRANSPORT_T,
        _title("Fig. 7 — load tracking error $r_L - r_L^d$, transport phase", label),
        shade=lambda ax: _shade_slack(ax, s, t0),
    )


def _fig08(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.transport
    psi = s.col("psi_L", m)
    _require(m, psi)
    t0 = s.t_transport_start
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _shade_slack(ax, s, t0)
    ax.plot(s.t[m] - t0, psi, color="tab:purple", label=r"$\Psi_L$")
    ax.set_xlabel(_TRANSPORT_T)
    ax.set_ylabel(r"$\Psi_L$ (–)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title("Fig. 8 — cable direction error $\\Psi_L$, transport phase", label))
    return fig


def _fig09(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = np.ones(s.n, dtype=bool)
    psi = s.col("psi_R")
    _require(m, psi)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(s.t, psi, color="tab:brown", label=r"$\Psi_R$")
    if s.t_transport_start is not None and np.any(s.pull):
        ax.axvline(s.t_transport_start, color="k", ls="--", lw=1.0, label="pull → transport switch")
    ax.set_xlabel(_MISSION_T)
    ax.set_ylabel(r"$\Psi_R$ (–)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title("Fig. 9 — attitude error $\\Psi_R$, whole mission", label))
    return fig


def _fig10(s: _Series, label: str, hover_speed: float | None) -> Any:
    m = s.transport
    w = s.cols(_ROTORS, m)
    _require(m, w)
    t0 = s.t_transport_start
    return _rotor_figure(
        s.t[m] - t0,
        w,
        _TRANSPORT_T,
        _title("Fig. 10 — rotor speeds, transport phase", label),
        hover_speed,
        shade=lambda ax: _shade_slack(ax, s, t0),
    )


_BUILDERS: dict[int, Callable[[_Series, str, float | None], Any]] = {
    2: _fig02,
    3: _fig03,
    4: _fig04,
    5: _fig05,
    6: _fig06,
    7: _fig07,
    8: _fig08,
    9: _fig09,
    10: _fig10,
}


def save_figure(fig: Any, path: Path) -> None:
    """Write ``fig`` as a PNG at ``path`` atomically, the same data giving the same bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : pathlib.Path
        The PNG file to write.
    """
    buf = io.BytesIO()
    # No "Software" metadata: the bytes then depend only on the plotted data.
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())


def write_figures(
    ts: Mapping[str, Any],
    outdir: str | os.PathLike[str],
    label: str = "",
    hover_speed: float | Mapping[int, float] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Write the paper's Figures 2-10 as PNG files into ``outdir``.

    Parameters
    ----------
    ts : mapping of str to array_like
        Simulation time series (columns as in
        :data:`slungload.analysis.io.TIMESERIES_COLUMNS`, SI units; absent columns count
        as NaN).
    outdir : str or os.PathLike
        Directory for the PNGs (created if needed), normally ``<run>/figures``.
    label : str, optional
        Text appended to every figure title, e.g. a run name. Default: ``""``.
    hover_speed : float or mapping of int to float or None, optional
        Rotor hover speed in rad/s, drawn as a dashed line in Figures 6 and 10: one
        value for both, or ``{6: ..., 10: ...}`` (the quadrotor alone in the pull, with
        the load hanging in the transport). Default: None (no line).
    progress : callable or None, optional
        Called as ``progress(done, total)`` after each figure (skipped ones too).
        Default: None.

    Returns
    -------
    list of pathlib.Path
        The paths written, in figure order.  Figures without data (e.g. the transport
        figures 3, 7, 8, 10 when the run never left the pull phase) are skipped, and a
        file of theirs left in ``outdir`` by an earlier run is removed.
    """
    s = _Series(ts)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for k, (num, builder) in enumerate(_BUILDERS.items(), start=1):
        if progress is not None and k > 1:
            progress(k - 1, len(_BUILDERS))
        before = set(plt.get_fignums())
        try:
            hs = hover_speed.get(num) if isinstance(hover_speed, Mapping) else hover_speed
            fig = builder(s, label, hs)
        except BaseException as exc:
            for num_open in set(plt.get_fignums()) - before:  # don't leak half-built figures
                plt.close(num_open)
            if isinstance(exc, _Skip):
                continue
            raise
        try:
            path = out / FIGURE_FILES[num]
            save_figure(fig, path)
        finally:
            plt.close(fig)
        written.append(path)
    if progress is not None:
        progress(len(_BUILDERS), len(_BUILDERS))
    # an earlier run's figure that this run has no data for would contradict it
    remove_figures(out, keep=written)
    return written


def remove_figures(outdir: str | os.PathLike[str], keep: Iterable[Path] = ()) -> None:
    """Remove the figure files of :data:`FIGURE_FILES` from ``outdir`` but those in ``keep``.

    These are an earlier run's figures, which would contradict a new run's data. Other
    files are left alone.

    Parameters
    ----------
    outdir : str or os.PathLike
        The figure directory.
    keep : iterable of pathlib.Path, optional
        Figure files to keep (paths in ``outdir``). Default: none.
    """
    out = Path(outdir)
    kept = set(keep)
    for name in FIGURE_FILES.values():
        if out / name not in kept:
            (out / name).unlink(missing_ok=True)
