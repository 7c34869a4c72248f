"""``report.md``: the mission, the comparison table, each run's checks and figures."""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from typing import Any

from slungload.analysis.report.checks import (
    CONDITIONS,
    fmt,
    mm_text,
)
from slungload.analysis.report.runs import (
    PAPER,
    RunRecord,
)
from slungload.config import Gains, Mission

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


def machine_line() -> str:
    """The machine, for the report and ``summary.json``.

    Returns
    -------
    str
        Platform, architecture, CPU count and Python version.
    """
    return (
        f"{platform.platform()}, {platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}"
    )


def _row(*cells: Any) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    return [_row(*header), _row(*["---"] * len(header)), *(_row(*r) for r in rows)]


def _mission_lines(m: Mission) -> list[str]:
    v = lambda xs: "[" + ", ".join(fmt(x) for x in xs) + "]"  # noqa: E731
    q = m.quadrotor
    rows = [
        ("quadrotor start", f"{v(q.position)} m, yaw {fmt(q.yaw)} rad"),
        ("quadrotor mass", f"{fmt(q.mass)} kg"),
        (
            "rotor speed range",
            f"{fmt(q.rotor_speed_min)} .. {fmt(q.rotor_speed_max)} rad/s",
        ),
        ("load", f"{fmt(m.load.mass)} kg at {v(m.load.position)} m"),
        ("cable length", f"{fmt(m.cable.length)} m"),
        ("surface height", f"{fmt(m.surface.height)} m"),
        (
            "pull path",
            f"minimum snap to {fmt(m.cable.length)} m above the load in {fmt(m.pull.duration)} s",
        ),
        (
            "transport path",
            f"load to {v(m.transport.target)} m in {fmt(m.transport.duration)} s"
            f" (+ {fmt(m.transport.hold)} s hold)",
        ),
        ("gain tables read as", m.gains.table_values),
        ("controller period", f"{fmt(m.integration.control_period)} s"),
        ("gravity", f"{fmt(m.environment.gravity)} m/s^2"),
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
        held = [c[k]["held"] for k, _ in CONDITIONS if k in c]
        met = sum(ch.meets is True for ch in r.checks)
        judged = sum(ch.meets is not None for ch in r.checks)
        rows.append(
            (
                f"[{r.name}](#run-{r.name.lower()})",
                r.status,
                fmt(_scaled(p.get("max_quad_error_m"), 1e3)),
                fmt(_scaled(t.get("max_load_error_m"), 1e3)),
                fmt(_scaled(t.get("final_load_error_m"), 1e3)),
                fmt(p.get("t_taut_s")),
                f"{fmt(p.get('max_rotor_speed_rad_s'))} / {fmt(t.get('max_rotor_speed_rad_s'))}",
                fmt(t.get("slack_episodes")),
                f"{sum(held)} of {len(held)}",
                f"{met} of {judged}",
                fmt(r.wall_time_s, 3),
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
        for key, label in CONDITIONS:
            d = c.get(key)
            if d is None:
                rows.append((label, "not evaluated (no samples of that phase)", "-", "-", ""))
            else:
                rows.append(
                    (
                        label,
                        "held" if d["held"] else "**not held**",
                        fmt(d["lhs"]),
                        fmt(d["rhs"]),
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
            gl = lambda d: ", ".join(f"{k} = {fmt(v)}" for k, v in d.items())  # noqa: E731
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


def report_markdown(
    mission: Mission, records: list[RunRecord], findings: list[str], date: str, version: str
) -> str:
    """The text of ``report.md``.

    Parameters
    ----------
    mission : Mission
        The mission flown.
    records : list of RunRecord
        The runs, in order.
    findings : list of str
        Where the published results do not reproduce.
    date : str
        When the report was made.
    version : str
        The slungload version that made it.

    Returns
    -------
    str
        The Markdown text.
    """
    P = PAPER
    lines = [
        "# Reproduction of the paper's Section 5 mission",
        "",
        f"- date: {date}",
        f"- slungload version: {version}",
        f"- machine: {machine_line()}",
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
        f"{mm_text(P['pull_quad_error_m'])}; transport-phase load tracking error < "
        f"{mm_text(P['transport_load_error_m'])}.",
        f'- "Cable taut about one second before t = {fmt(P["paper_pull_end_s"])} s": the '
        f"cable goes taut between {fmt(P['taut_lead_s'] - P['taut_lead_tolerance_s'])} and "
        f"{fmt(P['taut_lead_s'] + P['taut_lead_tolerance_s'])} s before the end of the pull "
        "path.",
        f'- "Non-zero steady z error" (Fig. 7): |final z error of the load| >= '
        f"{mm_text(P['visible_z_error_m'])}.",
        f'- "Rotor speeds only a bit above hover" (Figs. 6, 10): max rotor speed <= '
        f"{fmt(P['rotor_over_hover'])} x the hover speed (with the load's weight in "
        "transport).",
        f'- "psi_L, psi_R close to zero" (Figs. 8, 9): both <= {fmt(P["psi_close_to_zero"])}.',
        "- Sufficient conditions: as computed in `metrics.json` (eq. 28 and 41 at the start "
        "of their phase, eq. 51 with the best C_rL of its admissible interval).",
        "",
    ]
    for r in records:
        lines += _run_section(r)
    return "\n".join(lines).rstrip("\n") + "\n"
