"""The frames and the geometry of each: the frame times and rows, the quadrotor's body
and rotor discs, the cable (straight when taut, sagging when slack), the scene's limits."""

from __future__ import annotations

import math

import numpy as np

from slungload.analysis.animation.data import (
    RunData,
)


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
