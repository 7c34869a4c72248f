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

from slungload.analysis.report.checks import (
    CONDITIONS,
    condition_findings,
    fmt,
    mm_text,
    paper_checks,
    reproduction_block,
)
from slungload.analysis.report.fly import (
    ProgressFn,
    reproduce,
)
from slungload.analysis.report.markdown import (
    FIGURE_CAPTIONS,
    machine_line,
    report_markdown,
)
from slungload.analysis.report.runs import (
    MISSION_GAINS,
    PAPER,
    Check,
    ReproductionReport,
    RunRecord,
    RunSpec,
    default_runs,
    parse_run,
    resolve_runs,
)

__all__ = [
    "CONDITIONS",
    "Check",
    "FIGURE_CAPTIONS",
    "MISSION_GAINS",
    "PAPER",
    "ProgressFn",
    "ReproductionReport",
    "RunRecord",
    "RunSpec",
    "condition_findings",
    "default_runs",
    "fmt",
    "machine_line",
    "mm_text",
    "paper_checks",
    "parse_run",
    "report_markdown",
    "reproduce",
    "reproduction_block",
    "resolve_runs",
]
