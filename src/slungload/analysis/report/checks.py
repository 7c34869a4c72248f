"""Each run's figures set against the paper's bounds and remarks, and the sufficient
conditions that do not hold."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from slungload.analysis.report.runs import (
    PAPER,
    Check,
    RunRecord,
)
from slungload.config import Gains

if TYPE_CHECKING:
    from slungload.simulation.mission import FlightResult


def reproduction_block(result: FlightResult, metrics: dict[str, Any]) -> dict[str, Any]:
    """Derived figures the report compares with the paper (stored in metrics.json).

    Parameters
    ----------
    result : FlightResult
        The run's flight.
    metrics : dict
        Its :meth:`FlightResult.metrics`.

    Returns
    -------
    dict
        The final load error per axis (m), how long before the end of the pull path the
        cable went taut (s), the hover speed with the load (rad/s), the rotor speeds over
        the hover speeds, and whether the gains are the published ones.
    """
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


def fmt(v: Any, digits: int = 4) -> str:
    """A metrics value as the report's text.

    Parameters
    ----------
    v : float, int, bool or None
        The value.
    digits : int, optional
        Significant digits of a float. Default: 4.

    Returns
    -------
    str
        "-" for None, "yes"/"no" for a bool, the number otherwise.
    """
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.{digits}g}"


def mm_text(v: float | None) -> str:
    """A length in m as mm text.

    Parameters
    ----------
    v : float or None
        The length (m).

    Returns
    -------
    str
        For example "12.34 mm"; "-" for None.
    """
    return "-" if v is None else f"{fmt(v * 1e3)} mm"


def paper_checks(run: str, metrics: dict[str, Any]) -> list[Check]:
    """The paper's bounds and remarks (:data:`PAPER`) against this run's metrics.

    Parameters
    ----------
    run : str
        The run's name, for the findings.
    metrics : dict
        Its ``metrics.json`` (with the ``reproduction`` block).

    Returns
    -------
    list of Check
        One per bound or remark: the paper's statement, the measured value, whether it
        reproduces and, if not, the finding.
    """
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
        f"< {mm_text(P['pull_quad_error_m'])} (Sec. 5.3)",
        mm_text(v) if v is not None else "not measured",
        v is not None and v < P["pull_quad_error_m"],
        f"{run}: the pull-phase quadrotor tracking error reached {mm_text(v)}, not below the "
        f"paper's {mm_text(P['pull_quad_error_m'])} (Sec. 5.3)."
        if v is not None
        else f"{run}: no pull-phase tracking error was measured (the paper: below "
        f"{mm_text(P['pull_quad_error_m'])}).",
    )
    v = tr["max_load_error_m"]
    add(
        "transport_load_error",
        "transport: max load tracking error",
        f"< {mm_text(P['transport_load_error_m'])} (Sec. 5.4)",
        mm_text(v) if v is not None else "not measured (no transport)",
        v is not None and v < P["transport_load_error_m"],
        f"{run}: the transport-phase load tracking error reached {mm_text(v)}, not below the "
        f"paper's {mm_text(P['transport_load_error_m'])} (Sec. 5.4)."
        if v is not None
        else f"{run}: the transport phase was never flown, so the paper's load error bound "
        f"of {mm_text(P['transport_load_error_m'])} (Sec. 5.4) is not reproduced.",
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
        f"non-zero steady z error, Fig. 7 (judged: |e_z| >= {mm_text(P['visible_z_error_m'])})",
        ("-" if ez is None else f"{mm_text(ez)}; {mm_text(fin)}")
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
        f"{run}: the final z error of the load was {mm_text(ez)} (norm {mm_text(fin)}), where the "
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
        f"about {fmt(P['taut_lead_s'])} s before t = {fmt(P['paper_pull_end_s'])} s, from "
        f"tracking error (Sec. 5.3; judged: {fmt(P['taut_lead_s'] - tol)} to "
        f"{fmt(P['taut_lead_s'] + tol)} s before the end of the pull path)",
        "never taut in the pull phase"
        if t_taut is None
        else f"t = {fmt(t_taut)} s, {fmt(lead)} s before the end of the pull path "
        f"(t = {fmt(t_end)} s)",
        lead is not None and abs(lead - P["taut_lead_s"]) <= tol,
        f"{run}: the cable went taut at t = {fmt(t_taut)} s, {fmt(lead)} s before the end "
        f"of the pull path at t = {fmt(t_end)} s, with a max quadrotor tracking error of "
        f"{mm_text(pull['max_quad_error_m'])}; the paper has it taut about "
        f"{fmt(P['taut_lead_s'])} s before t = {fmt(P['paper_pull_end_s'])} s because of "
        "tracking error (Sec. 5.3)."
        if t_taut is not None
        else f"{run}: the cable never went taut in the pull phase; the paper has it taut "
        f"about {fmt(P['taut_lead_s'])} s before t = {fmt(P['paper_pull_end_s'])} s "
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
            f"only a bit above hover, Fig. {fig} (judged: <= {fmt(k)} x hover)",
            "-" if w is None else f"{fmt(w)} rad/s = {fmt(ratio)} x {what} {fmt(hover)} rad/s",
            ratio is not None and ratio <= k,
            f"{run}: in the {phase} phase the rotor speed reached {fmt(w)} rad/s, "
            f"{fmt(ratio)} times the {what} of {fmt(hover)} rad/s; the paper's Fig. {fig} "
            "has them only a bit above hover."
            if w is not None
            else f"{run}: no rotor speeds in the {phase} phase to compare with the paper's "
            f"Fig. {fig}.",
        )
    pl, pr = tr["max_psi_L"], tr["max_psi_R"]
    add(
        "psi",
        "transport: max psi_L / psi_R",
        f"close to zero, Figs. 8-9 (judged: <= {fmt(P['psi_close_to_zero'])})",
        f"{fmt(pl)} / {fmt(pr)}",
        pl is not None and pr is not None and max(pl, pr) <= P["psi_close_to_zero"],
        f"{run}: psi_L reached {fmt(pl)} and psi_R {fmt(pr)} in transport; the paper's "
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


CONDITIONS = (
    ("eq28", "eq. 28 (cable direction, transport)"),
    ("eq41_pull", "eq. 41 (attitude, pull)"),
    ("eq41_transport", "eq. 41 (attitude, transport)"),
    ("eq51", "eq. 51 (load position, transport)"),
)


def condition_findings(rec: RunRecord) -> list[str]:
    """The paper's sufficient conditions (eqs. 28, 41, 51) that do not hold in a run.

    Parameters
    ----------
    rec : RunRecord
        The run.

    Returns
    -------
    list of str
        One finding per condition that does not hold, with its two sides.
    """
    c = rec.metrics.get("conditions") or {}
    published = (rec.metrics.get("reproduction") or {}).get("published_gains", False)
    out = []
    for key, label in CONDITIONS:
        d = c.get(key)
        if d is None or d["held"]:
            continue
        who = "the paper's published gains" if published else f"gain set {rec.gain_set}"
        note = f" ({d['note']})" if d.get("note") else ""
        out.append(
            f"{rec.name}: with {who} the sufficient condition {label} does not hold: left "
            f"side {fmt(d['lhs'])}, right side {fmt(d['rhs'])}{note}"
            + ("; the paper presents its gains as meeting it." if published else ".")
        )
    return out
