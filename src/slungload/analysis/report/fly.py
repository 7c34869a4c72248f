"""Flying the runs of a reproduction and writing its directory (:func:`reproduce`)."""

from __future__ import annotations

import datetime as _dt
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from slungload import gainsets
from slungload.analysis.report.checks import (
    condition_findings,
    paper_checks,
    reproduction_block,
)
from slungload.analysis.report.markdown import (
    machine_line,
    report_markdown,
)
from slungload.analysis.report.runs import (
    ReproductionReport,
    RunRecord,
    RunSpec,
    resolve_runs,
)
from slungload.config import Mission, MissionError

#: "writing" or "done".
ProgressFn = Callable[[int, int, str, str, float, float], None]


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
        metrics["reproduction"] = reproduction_block(result, metrics)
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
    rec.checks = paper_checks(spec.name, metrics)
    return rec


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
        findings.extend(condition_findings(rec))

    version = getattr(slungload, "__version__", "unknown")
    summary = {
        "slungload_version": version,
        "date": date,
        "machine": machine_line(),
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
    text = report_markdown(mission, records, findings, date, version)
    report_path = atomic_write_text(out / "report.md", text)
    return ReproductionReport(out, report_path, summary_path, mission, records, findings)
