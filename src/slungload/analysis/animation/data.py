"""The run an animation is drawn from: its time series, attitude, mission and metrics
(:func:`load_run`)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ATTITUDE_COLUMNS = tuple(f"R{i}{j}" for i in range(3) for j in range(3))
_REQUIRED = ("t", "phase", "mode", "x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L")


class AnimationInputError(ValueError):
    """Bad input to ``slungload animate``: the message names the option and its range."""


@dataclass
class TeamRun:
    """A team's run (issue 20) read for drawing: ``n`` vehicles, each with its own
    position (m, shape (rows, n, 3)), attitude (body -> world, (rows, n, 3, 3); level
    where the CSV has none), cable length (m, (n,)) and cable mode (taut, (rows, n)),
    and when the transport began (s, None if it did not)."""

    n: int
    positions: np.ndarray
    attitude: np.ndarray
    cable_lengths: np.ndarray
    taut: np.ndarray
    t_switch: float | None = None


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
    team: TeamRun | None = None

    @property
    def t(self) -> np.ndarray:
        return self.ts["t"]

    def positions(self, body: str) -> np.ndarray:
        """(n, 3) positions (m) of ``body``: ``Q``, ``L``, ``Qd`` or ``Ld`` (NaN: none);
        for a team ``Q`` is every vehicle's, stacked."""
        if self.team is not None and body == "Q":
            return self.team.positions.reshape(-1, 3)
        return np.column_stack([self.ts[f"{a}_{body}"] for a in "xyz"])

    @property
    def n_vehicles(self) -> int:
        """How many vehicles are drawn: 1, or a team's ``n``."""
        return 1 if self.team is None else self.team.n

    def vehicles(self, i: int) -> list[tuple[np.ndarray, np.ndarray, float, bool]]:
        """Each vehicle at row ``i``, as the video and the HTML view draw it.

        Parameters
        ----------
        i : int
            The row of the time series.

        Returns
        -------
        list of tuple of (numpy.ndarray, numpy.ndarray, float, bool)
            One entry per vehicle (one, or a team's ``n`` in order): its position (m,
            (3,)), attitude (body -> world, (3, 3)), cable length (m) and whether its
            cable is taut.
        """
        if self.team is None:
            ts = self.ts
            r_q = np.array([ts["x_Q"][i], ts["y_Q"][i], ts["z_Q"][i]])
            return [(r_q, self.attitude[i], self.cable_length, bool(ts["mode"][i] == 1))]
        tm = self.team
        return [
            (tm.positions[i, j], tm.attitude[i, j], float(tm.cable_lengths[j]), bool(tm.taut[i, j]))
            for j in range(tm.n)
        ]

    def phase(self, i: int) -> str:
        """The mission phase at row ``i``.

        Parameters
        ----------
        i : int
            The row of the time series.

        Returns
        -------
        str
            One vehicle: ``pull`` or ``transport`` (``?`` for an unknown code); a team:
            ``pick-up`` until the transport began (``t_switch``), then ``transport``.
        """
        if self.team is None:
            return {0: "pull", 1: "transport"}.get(int(self.ts["phase"][i]), "?")
        t_switch = self.team.t_switch
        return "transport" if t_switch is not None and self.ts["t"][i] >= t_switch else "pick-up"


def run_timeseries_path(run_dir: Path) -> Path:
    """The time series of a run directory, or an error naming what is missing.

    Parameters
    ----------
    run_dir : pathlib.Path
        The output directory of ``slungload run``.

    Returns
    -------
    pathlib.Path
        Its ``timeseries.csv``.

    Raises
    ------
    AnimationInputError
        If the directory or its ``timeseries.csv`` does not exist.
    """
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
    csv = run_timeseries_path(run_dir)
    try:
        ts = read_timeseries_csv(csv)
    except (ValueError, OSError, UnicodeDecodeError) as e:
        raise AnimationInputError(f"RUN_DIR: {csv}: {e}") from None
    if "x_Q0" in ts and "x_Q" not in ts:
        return _load_team_run(run_dir, csv, ts)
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
    ts = _finite_rows(ts, ("x_Q", "y_Q", "z_Q", "x_L", "y_L", "z_L"), csv, notes)
    n = ts["t"].size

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

    metrics = _read_metrics(run_dir)
    return RunData(
        run_dir=run_dir,
        ts=ts,
        attitude=attitude,
        has_attitude=has_attitude,
        cable_length=float(mission.cable.length),
        surface_height=float(mission.surface.height),
        arm_length=float(mission.quadrotor.arm_length),
        model=metrics.get("model"),
        status=metrics.get("status"),
        notes=notes,
    )


def _finite_rows(
    ts: dict[str, np.ndarray], columns: tuple[str, ...], csv: Path, notes: list[str]
) -> dict[str, np.ndarray]:
    """The rows of ``ts`` whose time and ``columns`` are finite (a diverging run may end
    on rows that are not: the animation stops at the last finite state, with a note),
    time-ordered, or an error naming ``csv``."""
    finite = np.isfinite(ts["t"]) & np.all(np.isfinite(np.stack([ts[c] for c in columns], 1)), 1)
    if not np.all(finite):
        ts = {k: v[finite] for k, v in ts.items()}
        if ts["t"].size == 0:
            raise AnimationInputError(f"RUN_DIR: {csv} has no row with a finite time and state")
        notes.append(f"rows with a non-finite time or state left out: {int(np.sum(~finite))}")
    if ts["t"].size > 1 and not np.all(np.diff(ts["t"]) >= 0.0):
        raise AnimationInputError(f"RUN_DIR: {csv}: its times go backwards (t must not decrease)")
    return ts


def _read_metrics(run_dir: Path) -> dict:
    """The run's ``metrics.json``, or an empty dict if it is missing or unreadable."""
    metrics_file = run_dir / "metrics.json"
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text(encoding="utf-8"))
            if isinstance(metrics, dict):
                return metrics
        except (ValueError, OSError):
            pass
    return {}


def _load_team_run(run_dir: Path, csv: Path, ts: dict[str, np.ndarray]) -> RunData:
    """:func:`load_run` for a team's run (``x_Q0``.. columns, ``taut_{i}``, ``R{ij}_Q{i}``;
    simulation.team_mission.team_timeseries); its ``mission.toml`` gives each cable's
    length."""
    from slungload.config import MissionError, load_mission

    n_v = 0
    while f"x_Q{n_v}" in ts:
        n_v += 1
    bodies = ("x_L", "y_L", "z_L", *(f"{a}_Q{i}" for i in range(n_v) for a in "xyz"))
    need = ["t", "on_surface", *bodies, *(f"taut_{i}" for i in range(n_v))]
    missing = [c for c in need if c not in ts]
    if missing:
        raise AnimationInputError(f"RUN_DIR: {csv} lacks the columns {', '.join(missing)}")
    if ts["t"].size == 0:
        raise AnimationInputError(f"RUN_DIR: {csv} has no rows")
    notes: list[str] = []
    ts = _finite_rows(ts, bodies, csv, notes)
    rows = ts["t"].size
    pos = np.stack([np.stack([ts[f"{a}_Q{i}"] for a in "xyz"], 1) for i in range(n_v)], 1)
    att = np.broadcast_to(np.eye(3), (rows, n_v, 3, 3)).copy()
    names = [[f"R{j}{k}_Q{i}" for j in range(3) for k in range(3)] for i in range(n_v)]
    has_attitude = all(c in ts for cols in names for c in cols)
    if has_attitude:
        r = np.stack([np.stack([ts[c] for c in cols], 1) for cols in names], 1)
        r = r.reshape(rows, n_v, 3, 3)
        ok = np.isfinite(r).all(axis=(2, 3))
        att[ok] = r[ok]
    else:
        notes.append("timeseries.csv has no attitude columns R00_Q0..: the bodies are drawn level")
    mission_file = run_dir / "mission.toml"
    mission = None
    if mission_file.is_file():
        try:
            mission = load_mission(mission_file)
        except MissionError as e:
            notes.append(f"mission.toml not readable ({e})")
    if mission is None or len(mission.quadrotors) != n_v:
        raise AnimationInputError(
            f"RUN_DIR: {run_dir} is a team's run whose mission.toml (with its {n_v}"
            " [[quadrotors]] tables) is missing or does not match its timeseries.csv"
        )
    metrics = _read_metrics(run_dir)
    t_switch = metrics.get("t_switch_s")
    ts.setdefault("load_on_ground", ts["on_surface"])
    for a in "xyz":  # the load's path (NaN before the transport); no vehicle's is drawn
        ts[f"{a}_Ld"] = ts.get(f"{a}_L_ref", np.full(rows, np.nan))
        ts[f"{a}_Qd"] = np.full(rows, np.nan)
    team = TeamRun(
        n=n_v,
        positions=pos,
        attitude=att,
        cable_lengths=np.array([v.cable_length for v in mission.quadrotors], float),
        taut=np.stack([ts[f"taut_{i}"] for i in range(n_v)], 1) == 1.0,
        t_switch=None if t_switch is None else float(t_switch),
    )
    return RunData(
        run_dir=run_dir,
        ts=ts,
        attitude=att[:, 0],
        has_attitude=has_attitude,
        cable_length=float(team.cable_lengths.max()),
        surface_height=float(mission.surface.height),
        arm_length=float(mission.quadrotor.arm_length),
        model=metrics.get("model"),
        status=metrics.get("status"),
        notes=notes,
        team=team,
    )
