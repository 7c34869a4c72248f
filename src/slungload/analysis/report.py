"""``slungload reproduce``: fly the paper's Section 5 mission on several (model, gain set)
pairs and write a report that sets each measured figure against the paper's.

Output (``out_dir``)::

    report.md            the report (written last, atomically)
    summary.json         every run's metrics, the mission, version, date and machine
    mission.toml         the mission flown (each run replaces its [gains])
    <model>-<gainset>/   one directory per run:
        metrics.json     FlightResult.metrics() plus a "reproduction" block (below)
        mission.toml     the mission with that run's gains
        figures/         the paper's Figures 2-10 (those the run has data for)
        timeseries.csv   only with ``write_csv=True`` (``--csv``)

Every measured number in ``report.md`` is read from a run's ``metrics.json``: the
values of :meth:`FlightResult.metrics` and the few derived ones this module adds under
``metrics["reproduction"]`` (final load error per axis, how long before the end of the
pull path the cable went taut, hover speed with the load, rotor speed over hover speed).
The other numbers in the report are the mission's inputs, the paper's bounds and the
thresholds in :data:`PAPER` by which its qualitative remarks are judged; the report
lists them.

A run that stops (diverges, chatters) or raises is reported with its status; it does
not stop the other runs.  Input errors (unknown model, unknown gain set, invalid gain
file) are raised as :class:`~slungload.config.MissionError` before anything is written.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from slungload import gainsets
from slungload.config import Gains, Mission, MissionError

if TYPE_CHECKING:
    from slungload.simulation.mission import FlightResult

__all__ = [
    "PAPER",
    "Check",
    "ReproductionReport",
    "RunRecord",
    "default_runs",
    "parse_run",
    "reproduce",
    "resolve_runs",
]

#: What the paper states (Sec. 5) and how its qualitative remarks are judged.
PAPER: dict[str, float] = {
    # bounds (Sec. 5.3, 5.4)
    "pull_quad_error_m": 0.04,  # "tracking error is less than 4cm"
    "transport_load_error_m": 0.25,  # "tracking error is less than 25cm"
    # "the cable is taut about one second before t = 8 s" (Sec. 5.3): lead in [0.5, 1.5] s
    "taut_lead_s": 1.0,
    "taut_lead_tolerance_s": 0.5,
    "paper_pull_end_s": 8.0,
    # "final steady state error in z-direction is not zero" (Fig. 7): visible = >= 1 mm
    "visible_z_error_m": 1e-3,
    # "rotor speeds only a bit higher than hovering speeds" (Figs. 6, 10): <= 1.2 x hover
    "rotor_over_hover": 1.2,
    # "psi_L and psi_R are close to zero during the mission" (Figs. 8, 9): <= 0.1
    "psi_close_to_zero": 0.1,
}

#: Gain spec meaning "the gains in the mission file itself".
MISSION_GAINS = "mission"

#: Paper figure number -> caption used in the report.
FIGURE_CAPTIONS: dict[int, str] = {
    2: "desired quadrotor path (pull)",
    3: "desired load path (transport)",
    4: "quadrotor tracking error (pull)",
    5: "flown vs desired quadrotor path",
    6: "rotor speeds (pull)",
    7: "load tracking error (transport)",
    8: "cable direction error psi_L",
    9: "attitude error psi_R",
    10: "rotor speeds (transport)",
}

#: progress(run_index, n_runs, run_name, stage, t_s, t_end_s); stage is "flying",
#: "writing" or "done".
ProgressFn = Callable[[int, int, str, str, float, float], None]


# ------------------------------------------------------------------------------ runs


@dataclass(frozen=True)
class RunSpec:
    """One validated run: ``name`` is the directory (``<model>-<gain set>``)."""

    model: str
    gain_spec: str
    gain_set: str
    name: str
    gains: Gains


@dataclass(frozen=True)
class Check:
    """One comparison with the paper; ``meets`` is None when it is not judged (a remark
    about the end of a mission the run did not complete)."""

    key: str
    quantity: str
    paper: str
    measured: str
    meets: bool | None
    finding: str | None  # the sentence for "do not reproduce" when not met


@dataclass
class RunRecord:
    """What one run produced."""

    name: str
    model: str
    gain_set: str
    gain_spec: str
    directory: Path
    status: str  # short: ok, diverged, chattering, ..., error
    metrics: dict[str, Any]
    figures: list[Path]
    timeseries: Path | None
    wall_time_s: float
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@dataclass
class ReproductionReport:
    """The outcome of :func:`reproduce`."""

    out_dir: Path
    report_path: Path
    summary_path: Path
    mission: Mission
    runs: list[RunRecord]
    findings: list[str]  # the sentences of "Where the published results do not reproduce"

    @property
    def all_reproduced(self) -> bool:
        return not self.findings


def _models(reports_only: bool = False) -> list[str]:
    """The registered plants (only those the report flies by default, ``Plant.in_reports``)."""
    from slungload.models.plant import PLANTS

    return [p.name for p in PLANTS if p.in_reports or not reports_only]


def default_runs(mission: Mission | None = None) -> list[tuple[str, str]]:
    """Every model of the reports (not "slow"), each with "paper" and its tuned set(s).

    A tuned set of model ``M`` is ``gainsets.DEFAULT_FOR_MODEL[M]`` (if not "paper") and
    any built-in name ``M-...-tuned``.  If ``mission`` carries gains other than the
    paper's, each model also flies them (gain spec ``"mission"``).

    Parameters
    ----------
    mission : Mission or None, optional
        The mission whose gains are checked. Default: None (no ``"mission"`` runs).

    Returns
    -------
    list of tuple of (str, str)
        The runs ``(model, gain spec)``, model by model.
    """
    runs: list[tuple[str, str]] = []
    for model in _models(reports_only=True):
        specs = ["paper"]
        dflt = gainsets.DEFAULT_FOR_MODEL.get(model)
        if dflt and dflt in gainsets.BUILTIN and dflt not in specs:
            specs.append(dflt)
        for name in sorted(gainsets.BUILTIN):
            if name.startswith(f"{model}-") and name.endswith("-tuned") and name not in specs:
                specs.append(name)
        if mission is not None and mission.gains != Gains():
            specs.append(MISSION_GAINS)
        runs.extend((model, s) for s in specs)
    return runs


def parse_run(text: str) -> tuple[str, str]:
    """``"MODEL:GAINS"`` -> ``(model, gains)``; MissionError naming ``--run`` if malformed.

    Parameters
    ----------
    text : str
        The ``--run`` value, ``"MODEL:GAINS"``.

    Returns
    -------
    tuple of (str, str)
        The model and the gain spec, stripped.

    Raises
    ------
    MissionError
        Naming ``--run``, if ``text`` has no ``:`` or an empty part.
    """
    model, sep, spec = text.partition(":")
    if not sep or not model.strip() or not spec.strip():
        raise MissionError(f"--run: must be MODEL:GAINS, e.g. design:paper (got {text!r})")
    return model.strip(), spec.strip()


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._") or "gains"


def resolve_runs(mission: Mission, runs: Sequence[tuple[str, str]]) -> list[RunSpec]:
    """Validate every (model, gain spec) and load the gains.

    Nothing is flown or written.

    Parameters
    ----------
    mission : Mission
        The mission the gains are checked against.
    runs : sequence of tuple of (str, str)
        The runs ``(model, gain spec)``.

    Returns
    -------
    list of RunSpec
        The validated runs with their gains and unique directory names
        (``<model>-<gain set>``).

    Raises
    ------
    MissionError
        One line naming ``--run``, on the first bad one (or if ``runs`` is empty).
    """
    if not runs:
        raise MissionError("--run: no runs given")
    models = _models()
    out: list[RunSpec] = []
    used: set[str] = set()
    for model, spec in runs:
        tag = f"--run {model}:{spec}"
        if model not in models:
            raise MissionError(f"{tag}: unknown model {model!r} (models: {', '.join(models)})")
        if spec == MISSION_GAINS:
            gains, label = mission.gains, MISSION_GAINS
        elif spec in gainsets.BUILTIN or spec in gainsets.RENAMED:
            try:
                gains = gainsets.load_gain_set(spec)
            except MissionError as e:
                raise MissionError(f"{tag}: {e}") from None
            label = spec
        else:
            p = Path(spec)
            if not p.is_file():
                raise MissionError(
                    f"{tag}: unknown gain set {spec!r} (built-in: "
                    f"{', '.join(gainsets.gain_set_names())}, {MISSION_GAINS}; or a TOML file "
                    "with a [gains] table)"
                )
            try:
                gains = gainsets.load_gain_set(spec)
            except MissionError as e:
                raise MissionError(f"{tag}: {e}") from None
            label = p.stem
        try:
            gainsets.with_gains(mission, gains)
        except MissionError as e:
            raise MissionError(f"{tag}: {e}") from None
        name = base = f"{_safe(model)}-{_safe(label)}"
        k = 2
        while name in used:
            name = f"{base}-{k}"
            k += 1
        used.add(name)
        out.append(RunSpec(model, spec, label, name, gains))
    return out


# --------------------------------------------------------------------------- metrics


def _reproduction_block(result: FlightResult, metrics: dict[str, Any]) -> dict[str, Any]:
    """Derived figures the report compares with the paper (stored in metrics.json)."""
    import numpy as np

    m = result.mission
    ts = result.timeseries()
    tr = ts["phase"] == 1
    final_xyz = None
    if tr.any():
        i = int(np.flatnonzero(tr)[-1])
        e = [float(ts[f"{a}_L"][i] - ts[f"{a}_Ld"][i]) for a in "xyz"]
        final_xyz = e if all(math.isfinite(v) for v in e) else None
    pull, trm = metrics["pull"], metrics["transport"]
    hover = pull["hover_rotor_speed_rad_s"]
    hover_load = hover * math.sqrt((m.quadrotor.mass + m.load.mass) / m.quadrotor.mass)
    t_taut = pull["t_taut_s"]
    wp, wt = pull["max_rotor_speed_rad_s"], trm["max_rotor_speed_rad_s"]
    return {
        "pull_path_end_s": m.pull.duration,
        "taut_lead_s": None if t_taut is None else m.pull.duration - t_taut,
        "final_load_error_xyz_m": final_xyz,
        "hover_rotor_speed_with_load_rad_s": hover_load,
        "pull_rotor_speed_over_hover": None if wp is None else wp / hover,
        "transport_rotor_speed_over_hover": None if wt is None else wt / hover_load,
        "published_gains": m.gains == Gains(),
    }


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.{digits}g}"


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{_fmt(v * 1e3)} mm"


def _checks(run: str, metrics: dict[str, Any]) -> list[Check]:
    """The paper's bounds and remarks against this run's metrics."""
    if "pull" not in metrics:  # the run raised before producing metrics
        return [
            Check(
                "status",
                "status",
                "mission completed (Sec. 5)",
                metrics["status"],
                False,
                f"{run}: the run did not produce results: {metrics['status']}.",
            )
        ]
    P = PAPER
    pull, tr, rep = metrics["pull"], metrics["transport"], metrics["reproduction"]
    out: list[Check] = []

    def add(key, quantity, paper, measured, meets, finding):
        meets = None if meets is None else bool(meets)
        out.append(
            Check(key, quantity, paper, measured, meets, finding if meets is False else None)
        )

    v = pull["max_quad_error_m"]
    add(
        "pull_quad_error",
        "pull: max quadrotor tracking error",
        f"< {_mm(P['pull_quad_error_m'])} (Sec. 5.3)",
        _mm(v) if v is not None else "not measured",
        v is not None and v < P["pull_quad_error_m"],
        f"{run}: the pull-phase quadrotor tracking error reached {_mm(v)}, not below the "
        f"paper's {_mm(P['pull_quad_error_m'])} (Sec. 5.3)."
        if v is not None
        else f"{run}: no pull-phase tracking error was measured (the paper: below "
        f"{_mm(P['pull_quad_error_m'])}).",
    )
    v = tr["max_load_error_m"]
    add(
        "transport_load_error",
        "transport: max load tracking error",
        f"< {_mm(P['transport_load_error_m'])} (Sec. 5.4)",
        _mm(v) if v is not None else "not measured (no transport)",
        v is not None and v < P["transport_load_error_m"],
        f"{run}: the transport-phase load tracking error reached {_mm(v)}, not below the "
        f"paper's {_mm(P['transport_load_error_m'])} (Sec. 5.4)."
        if v is not None
        else f"{run}: the transport phase was never flown, so the paper's load error bound "
        f"of {_mm(P['transport_load_error_m'])} (Sec. 5.4) is not reproduced.",
    )
    xyz = rep["final_load_error_xyz_m"]
    fin = tr["final_load_error_m"]
    ez = None if xyz is None else xyz[2]
    # a *steady* error presumes the run tracked: judged only for a completed flight that
    # met the transport bound
    load_err = tr["max_load_error_m"]
    completed = metrics["status"] == "ok" and tr["arrived_on_time"]
    tracked = load_err is not None and load_err < P["transport_load_error_m"]
    add(
        "final_z_error",
        "transport: final load error (z component; norm)",
        f"non-zero steady z error, Fig. 7 (judged: |e_z| >= {_mm(P['visible_z_error_m'])})",
        ("-" if ez is None else f"{_mm(ez)}; {_mm(fin)}")
        + (
            ""
            if completed and tracked
            else " (transport not completed: not judged)"
            if not completed
            else " (transport bound not met: not judged)"
        ),
        None
        if not (completed and tracked)
        else ez is not None and abs(ez) >= P["visible_z_error_m"],
        f"{run}: the final z error of the load was {_mm(ez)} (norm {_mm(fin)}), where the "
        "paper's Fig. 7 shows a non-zero steady z error at the end of transport."
        if ez is not None
        else f"{run}: there is no final load error to compare with the paper's non-zero "
        "steady z error (Fig. 7): the transport phase did not finish with finite values.",
    )
    t_taut, lead, t_end = pull["t_taut_s"], rep["taut_lead_s"], rep["pull_path_end_s"]
    tol = P["taut_lead_tolerance_s"]
    add(
        "taut_time",
        "pull: cable taut at",
        f"about {_fmt(P['taut_lead_s'])} s before t = {_fmt(P['paper_pull_end_s'])} s, from "
        f"tracking error (Sec. 5.3; judged: {_fmt(P['taut_lead_s'] - tol)} to "
        f"{_fmt(P['taut_lead_s'] + tol)} s before the end of the pull path)",
        "never taut in the pull phase"
        if t_taut is None
        else f"t = {_fmt(t_taut)} s, {_fmt(lead)} s before the end of the pull path "
        f"(t = {_fmt(t_end)} s)",
        lead is not None and abs(lead - P["taut_lead_s"]) <= tol,
        f"{run}: the cable went taut at t = {_fmt(t_taut)} s, {_fmt(lead)} s before the end "
        f"of the pull path at t = {_fmt(t_end)} s, with a max quadrotor tracking error of "
        f"{_mm(pull['max_quad_error_m'])}; the paper has it taut about "
        f"{_fmt(P['taut_lead_s'])} s before t = {_fmt(P['paper_pull_end_s'])} s because of "
        "tracking error (Sec. 5.3)."
        if t_taut is not None
        else f"{run}: the cable never went taut in the pull phase; the paper has it taut "
        f"about {_fmt(P['taut_lead_s'])} s before t = {_fmt(P['paper_pull_end_s'])} s "
        "(Sec. 5.3).",
    )
    k = P["rotor_over_hover"]
    for key, phase, fig, w, hover, ratio in (
        (
            "pull_rotor",
            "pull",
            6,
            pull["max_rotor_speed_rad_s"],
            pull["hover_rotor_speed_rad_s"],
            rep["pull_rotor_speed_over_hover"],
        ),
        (
            "transport_rotor",
            "transport",
            10,
            tr["max_rotor_speed_rad_s"],
            rep["hover_rotor_speed_with_load_rad_s"],
            rep["transport_rotor_speed_over_hover"],
        ),
    ):
        what = "hover speed" if phase == "pull" else "hover speed with the load"
        add(
            key,
            f"{phase}: max rotor speed",
            f"only a bit above hover, Fig. {fig} (judged: <= {_fmt(k)} x hover)",
            "-" if w is None else f"{_fmt(w)} rad/s = {_fmt(ratio)} x {what} {_fmt(hover)} rad/s",
            ratio is not None and ratio <= k,
            f"{run}: in the {phase} phase the rotor speed reached {_fmt(w)} rad/s, "
            f"{_fmt(ratio)} times the {what} of {_fmt(hover)} rad/s; the paper's Fig. {fig} "
            "has them only a bit above hover."
            if w is not None
            else f"{run}: no rotor speeds in the {phase} phase to compare with the paper's "
            f"Fig. {fig}.",
        )
    pl, pr = tr["max_psi_L"], tr["max_psi_R"]
    add(
        "psi",
        "transport: max psi_L / psi_R",
        f"close to zero, Figs. 8-9 (judged: <= {_fmt(P['psi_close_to_zero'])})",
        f"{_fmt(pl)} / {_fmt(pr)}",
        pl is not None and pr is not None and max(pl, pr) <= P["psi_close_to_zero"],
        f"{run}: psi_L reached {_fmt(pl)} and psi_R {_fmt(pr)} in transport; the paper's "
        "Figs. 8-9 keep both close to zero.",
    )
    n = tr["slack_episodes"]
    add(
        "slack",
        "transport: slack episodes",
        "0 (the paper's transport model keeps the cable taut)",
        str(n),
        n == 0,
        f"{run}: the cable went slack {n} time{'' if n == 1 else 's'} during transport; "
        "the paper's transport "
        "phase keeps it taut.",
    )
    short, _, detail = metrics["status"].partition(": ")
    if detail.startswith(short):
        detail = detail[len(short) :].lstrip()
    done = short == "ok" and tr["arrived_on_time"]
    add(
        "status",
        "status",
        "flown to the end of the transport path (Sec. 5.4)",
        short + ("" if tr["arrived_on_time"] else ", did not reach the end of transport"),
        done,
        f"{run}: the flight stopped ({short}){': ' + detail if detail else ''}."
        if short != "ok"
        else f"{run}: the flight ended before the end of the transport path.",
    )
    return out


_CONDITIONS = (
    ("eq28", "eq. 28 (cable direction, transport)"),
    ("eq41_pull", "eq. 41 (attitude, pull)"),
    ("eq41_transport", "eq. 41 (attitude, transport)"),
    ("eq51", "eq. 51 (load position, transport)"),
)


def _condition_findings(rec: RunRecord) -> list[str]:
    c = rec.metrics.get("conditions") or {}
    published = (rec.metrics.get("reproduction") or {}).get("published_gains", False)
    out = []
    for key, label in _CONDITIONS:
        d = c.get(key)
        if d is None or d["held"]:
            continue
        who = "the paper's published gains" if published else f"gain set {rec.gain_set}"
        note = f" ({d['note']})" if d.get("note") else ""
        out.append(
            f"{rec.name}: with {who} the sufficient condition {label} does not hold: left "
            f"side {_fmt(d['lhs'])}, right side {_fmt(d['rhs'])}{note}"
            + ("; the paper presents its gains as meeting it." if published else ".")
        )
    return out


# ---------------------------------------------------------------------------- flying


def _fly_one(
    mission: Mission,
    spec: RunSpec,
    out_dir: Path,
    write_csv: bool,
    report: Callable[[str, float, float], None] | None,
) -> RunRecord:
    from slungload.analysis.figures import write_figures
    from slungload.analysis.io import (
        atomic_write_text,
        prepare_output_dir,
        write_json,
        write_timeseries_csv,
    )
    from slungload.analysis.metrics import figure_hover_speeds
    from slungload.config import mission_to_toml
    from slungload.simulation.mission import fly

    m = gainsets.with_gains(mission, spec.gains)
    d = prepare_output_dir(out_dir / spec.name)
    atomic_write_text(d / "mission.toml", mission_to_toml(m))
    t0 = time.perf_counter()
    figures: list[Path] = []
    csv_path: Path | None = None
    try:
        cb = None if report is None else (lambda t, te: report("flying", t, te))
        result = fly(m, model=spec.model, progress=cb)
        wall = time.perf_counter() - t0
        if report is not None:
            report("writing", 1.0, 1.0)
        metrics = result.metrics()
        metrics["gain_set"] = spec.gain_set  # as `slungload run` records it
        metrics["reproduction"] = _reproduction_block(result, metrics)
        short = result.status
        ts = result.timeseries()
        figures = write_figures(
            ts,
            d / "figures",
            label=f"{spec.model}, {spec.gain_set}",
            hover_speed=figure_hover_speeds(metrics),
        )
        if write_csv:
            csv_path = write_timeseries_csv(ts, d / "timeseries.csv")
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # a crash in one run is reported, not fatal
        wall = time.perf_counter() - t0
        short = "error"
        metrics = {"status": f"error: {type(exc).__name__}: {exc}", "model": spec.model}
    metrics["reproduction"] = {
        **metrics.get("reproduction", {}),
        "run": spec.name,
        "model": spec.model,
        "gain_set": spec.gain_set,
        "gain_spec": spec.gain_spec,
        "wall_time_s": wall,
        "figures": [p.name for p in figures],
    }
    if csv_path is None:
        (d / "timeseries.csv").unlink(missing_ok=True)
    write_json(metrics, d / "metrics.json")
    rec = RunRecord(
        name=spec.name,
        model=spec.model,
        gain_set=spec.gain_set,
        gain_spec=spec.gain_spec,
        directory=d,
        status=short,
        metrics=metrics,
        figures=figures,
        timeseries=csv_path,
        wall_time_s=wall,
    )
    rec.checks = _checks(spec.name, metrics)
    return rec


def _machine() -> str:
    return (
        f"{platform.platform()}, {platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}"
    )


def reproduce(
    mission: Mission,
    runs: Sequence[tuple[str, str]],
    out_dir: str | os.PathLike[str],
    progress: ProgressFn | None = None,
    *,
    write_csv: bool = False,
) -> ReproductionReport:
    """Fly ``mission`` for each ``(model, gain spec)`` in ``runs`` and write the report.

    A gain spec is a built-in set name (``gainsets.BUILTIN``), a TOML file with a
    ``[gains]`` table, or ``"mission"`` (the mission's own gains).  All runs are
    validated first (:class:`MissionError` naming ``--run``, nothing written); then
    each is flown and written to ``out_dir/<model>-<gain set>/``; finally
    ``summary.json`` and ``report.md`` are written atomically.

    Parameters
    ----------
    mission : Mission
        The mission to fly.
    runs : sequence of tuple of (str, str)
        The runs ``(model, gain spec)``.
    out_dir : str or os.PathLike
        The report's directory (created if needed).
    progress : callable or None, optional
        ``progress(i, n, name, stage, t, t_end)`` (:data:`ProgressFn`): run ``i`` of
        ``n`` named ``name`` at ``stage`` (``"flying"``, ``"writing"`` or ``"done"``),
        flight time ``t`` of ``t_end`` (s). Default: None.
    write_csv : bool, optional
        Also write each run's time series as CSV (keyword only). Default: False.

    Returns
    -------
    ReproductionReport
        The paths written, the mission, the runs and the findings.

    Raises
    ------
    MissionError
        If a run is invalid (naming ``--run``, nothing written) or ``out_dir`` exists and
        is not a directory.
    """
    import slungload
    from slungload.analysis.io import atomic_write_text, write_json
    from slungload.config import mission_to_toml

    specs = resolve_runs(mission, runs)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise MissionError(f"--out: {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "mission.toml", mission_to_toml(mission))
    date = _dt.datetime.now(_dt.UTC).astimezone().isoformat(timespec="seconds")
    records: list[RunRecord] = []
    n = len(specs)
    for i, spec in enumerate(specs):
        report = None
        if progress is not None:

            def report(stage: str, t: float, te: float, i: int = i, name: str = spec.name):
                progress(i, n, name, stage, t, te)

        records.append(_fly_one(mission, spec, out, write_csv, report))
        if report is not None:
            report("done", 1.0, 1.0)

    findings: list[str] = []
    for rec in records:
        findings.extend(c.finding for c in rec.checks if c.finding)
        findings.extend(_condition_findings(rec))

    version = getattr(slungload, "__version__", "unknown")
    summary = {
        "slungload_version": version,
        "date": date,
        "machine": _machine(),
        "mission": mission.model_dump(mode="json"),
        "runs": [
            {
                "run": r.name,
                "model": r.model,
                "gain_set": r.gain_set,
                "gain_spec": r.gain_spec,
                "directory": r.name,
                "status": r.status,
                "checks": [
                    {"key": c.key, "quantity": c.quantity, "meets": c.meets} for c in r.checks
                ],
                "metrics": r.metrics,
            }
            for r in records
        ],
        "findings": findings,
    }
    summary_path = write_json(summary, out / "summary.json")
    text = _markdown(mission, records, findings, date, version)
    report_path = atomic_write_text(out / "report.md", text)
    return ReproductionReport(out, report_path, summary_path, mission, records, findings)


# -------------------------------------------------------------------------- markdown


def _row(*cells: Any) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    return [_row(*header), _row(*["---"] * len(header)), *(_row(*r) for r in rows)]


def _mission_lines(m: Mission) -> list[str]:
    v = lambda xs: "[" + ", ".join(_fmt(x) for x in xs) + "]"  # noqa: E731
    q = m.quadrotor
    rows = [
        ("quadrotor start", f"{v(q.position)} m, yaw {_fmt(q.yaw)} rad"),
        ("quadrotor mass", f"{_fmt(q.mass)} kg"),
        ("rotor speed range", f"{_fmt(q.rotor_speed_min)} .. {_fmt(q.rotor_speed_max)} rad/s"),
        ("load", f"{_fmt(m.load.mass)} kg at {v(m.load.position)} m"),
        ("cable length", f"{_fmt(m.cable.length)} m"),
        ("surface height", f"{_fmt(m.surface.height)} m"),
        (
            "pull path",
            f"minimum snap to {_fmt(m.cable.length)} m above the load in {_fmt(m.pull.duration)} s",
        ),
        (
            "transport path",
            f"load to {v(m.transport.target)} m in {_fmt(m.transport.duration)} s"
            f" (+ {_fmt(m.transport.hold)} s hold)",
        ),
        ("gain tables read as", m.gains.table_values),
        ("controller period", f"{_fmt(m.integration.control_period)} s"),
        ("gravity", f"{_fmt(m.environment.gravity)} m/s^2"),
        ("gains of the mission file", "the paper's" if m.gains == Gains() else "not the paper's"),
    ]
    return _table(("quantity", "value"), rows)


def _scaled(v: float | None, k: float) -> float | None:
    return None if v is None else v * k


def _comparison(records: list[RunRecord]) -> list[str]:
    rows = []
    for r in records:
        mt = r.metrics
        p, t = mt.get("pull", {}), mt.get("transport", {})
        c = mt.get("conditions", {})
        held = [c[k]["held"] for k, _ in _CONDITIONS if k in c]
        met = sum(ch.meets is True for ch in r.checks)
        judged = sum(ch.meets is not None for ch in r.checks)
        rows.append(
            (
                f"[{r.name}](#run-{r.name.lower()})",
                r.status,
                _fmt(_scaled(p.get("max_quad_error_m"), 1e3)),
                _fmt(_scaled(t.get("max_load_error_m"), 1e3)),
                _fmt(_scaled(t.get("final_load_error_m"), 1e3)),
                _fmt(p.get("t_taut_s")),
                f"{_fmt(p.get('max_rotor_speed_rad_s'))} / {_fmt(t.get('max_rotor_speed_rad_s'))}",
                _fmt(t.get("slack_episodes")),
                f"{sum(held)} of {len(held)}",
                f"{met} of {judged}",
                _fmt(r.wall_time_s, 3),
            )
        )
    return _table(
        (
            "run",
            "status",
            "pull max quad error (mm)",
            "transport max load error (mm)",
            "final load error (mm)",
            "cable taut at (s)",
            "max rotor speed pull / transport (rad/s)",
            "slack episodes",
            "conditions held",
            "paper checks met",
            "flight wall time (s)",
        ),
        rows,
    )


def _verdict(meets: bool | None) -> str:
    return "not judged" if meets is None else "yes" if meets else "**no**"


def _run_section(r: RunRecord) -> list[str]:
    from slungload.analysis.figures import FIGURE_FILES

    mt = r.metrics
    lines = [
        f'<a id="run-{r.name.lower()}"></a>',
        "",
        f"## Run {r.name}",
        "",
        f"Model `{r.model}`, gain set `{r.gain_set}` (`{r.gain_spec}`). "
        f"Status: {mt['status']}. Metrics: [{r.name}/metrics.json]({r.name}/metrics.json)"
        + (
            f", time series: [{r.name}/timeseries.csv]({r.name}/timeseries.csv)"
            if r.timeseries
            else ""
        )
        + ".",
        "",
        "### Paper vs measured",
        "",
        *_table(
            ("quantity", "paper", "measured", "meets the paper"),
            [(c.quantity, c.paper, c.measured, _verdict(c.meets)) for c in r.checks],
        ),
        "",
    ]
    c = mt.get("conditions")
    if c is not None:
        rows = []
        for key, label in _CONDITIONS:
            d = c.get(key)
            if d is None:
                rows.append((label, "not evaluated (no samples of that phase)", "-", "-", ""))
            else:
                rows.append(
                    (
                        label,
                        "held" if d["held"] else "**not held**",
                        _fmt(d["lhs"]),
                        _fmt(d["rhs"]),
                        d.get("note", ""),
                    )
                )
        lines += [
            "### Sufficient conditions (left side > right side)",
            "",
            *_table(("condition", "held", "left side", "right side", "note"), rows),
            "",
        ]
        g = mt.get("gains", {})
        if g:
            gl = lambda d: ", ".join(f"{k} = {_fmt(v)}" for k, v in d.items())  # noqa: E731
            lines += [
                f"Gains the controller used (tables read as {g['table_values']}): "
                f"pull {gl(g['pull'])}; transport {gl(g['transport'])}.",
                "",
            ]
    lines += ["### Figures", ""]
    drawn = {p.name for p in r.figures}
    for num, fname in FIGURE_FILES.items():
        cap = f"Fig. {num}: {FIGURE_CAPTIONS.get(num, fname)}"
        if fname in drawn:
            lines += [f"![{cap}]({r.name}/figures/{fname})", ""]
        else:
            lines += [f"{cap}: not drawn (the run has no data for it).", ""]
    return lines


def _markdown(
    mission: Mission, records: list[RunRecord], findings: list[str], date: str, version: str
) -> str:
    P = PAPER
    lines = [
        "# Reproduction of the paper's Section 5 mission",
        "",
        f"- date: {date}",
        f"- slungload version: {version}",
        f"- machine: {_machine()}",
        f"- runs: {', '.join(r.name for r in records)}",
        "",
        "Every measured number below is read from the runs' `metrics.json` (all of them in "
        "`summary.json`); the other numbers are the mission's inputs, the paper's bounds and "
        "the thresholds listed under *How the paper is judged*. Wall times include the JIT "
        "compilation when a process flies its first mission with a changed kernel.",
        "",
        "## Mission",
        "",
        *_mission_lines(mission),
        "",
        "## Comparison across runs",
        "",
        *_comparison(records),
        "",
        "## Where the published results do not reproduce",
        "",
    ]
    if findings:
        lines += [f"- {s}" for s in findings]
    else:
        lines.append("Every bound, remark and sufficient condition checked was met by every run.")
    lines += [
        "",
        "## How the paper is judged",
        "",
        f"- Bounds (Sec. 5.3, 5.4): pull-phase quadrotor tracking error < "
        f"{_mm(P['pull_quad_error_m'])}; transport-phase load tracking error < "
        f"{_mm(P['transport_load_error_m'])}.",
        f'- "Cable taut about one second before t = {_fmt(P["paper_pull_end_s"])} s": the '
        f"cable goes taut between {_fmt(P['taut_lead_s'] - P['taut_lead_tolerance_s'])} and "
        f"{_fmt(P['taut_lead_s'] + P['taut_lead_tolerance_s'])} s before the end of the pull "
        "path.",
        f'- "Non-zero steady z error" (Fig. 7): |final z error of the load| >= '
        f"{_mm(P['visible_z_error_m'])}.",
        f'- "Rotor speeds only a bit above hover" (Figs. 6, 10): max rotor speed <= '
        f"{_fmt(P['rotor_over_hover'])} x the hover speed (with the load's weight in "
        "transport).",
        f'- "psi_L, psi_R close to zero" (Figs. 8, 9): both <= {_fmt(P["psi_close_to_zero"])}.',
        "- Sufficient conditions: as computed in `metrics.json` (eq. 28 and 41 at the start "
        "of their phase, eq. 51 with the best C_rL of its admissible interval).",
        "",
    ]
    for r in records:
        lines += _run_section(r)
    return "\n".join(lines).rstrip("\n") + "\n"
