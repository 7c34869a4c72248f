"""The gain file a tuning writes: its header (how it was made, the repeat command, the
measured errors) and the ``[gains]`` table."""

from __future__ import annotations

import os
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from slungload.analysis.metrics import short_status
from slungload.tuning.search import (
    TuneResult,
)

# ------------------------------------------------------------------------ gain file


def _version() -> str:
    try:
        from slungload import __version__

        return str(__version__)
    except ImportError:  # pragma: no cover
        return "unknown"


def millimetres(x: Any) -> str:  # (a metrics value in m, as mm text)
    """A metrics value in m as mm text.

    Parameters
    ----------
    x : float or None
        The value (m).

    Returns
    -------
    str
        ``"<value> mm"`` (4 significant digits), or ``"-"`` for None.
    """
    return "-" if x is None else f"{1e3 * float(x):.4g} mm"


def repeat_command(
    result: TuneResult, mission: str | os.PathLike[str] | None, start: str | None
) -> str:
    """The ``slungload tune`` command line that repeats ``result``.

    The wall time aside, the same command gives the same gains.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    mission : str or os.PathLike or None
        The mission file (None: the paper's).
    start : str or None
        The ``--start`` given (None: the default).

    Returns
    -------
    str
        The command line, shell-quoted.
    """
    import shlex

    cmd = ["slungload", "tune", "--model", result.model, "--phase", result.phase]
    if mission is not None:
        cmd += ["--mission", os.fspath(mission)]
    if start is not None:
        cmd += ["--start", start]
    cmd += ["--max-evals", str(result.max_evals), "--seed", str(result.seed)]
    if result.robust:
        cmd += ["--robust", str(result.robust), "--robust-seed", str(result.robust_seed)]
        if result.nominal_bounds:
            cmd.append("--nominal-bounds")
    c = result.margins
    if c is not None:
        for opt, v in (
            ("--min-phase-margin", c.min_phase_margin_deg),
            ("--min-delay-margin", c.min_delay_margin_s),
            ("--min-damping", c.min_damping),
        ):
            if v:
                cmd += [opt, f"{v:g}"]
    return shlex.join(cmd)


def gain_file_header(
    result: TuneResult, mission_source: str | None = None, command: str | None = None
) -> str:
    """The comment block of a tuned gain file.

    It says how the gains were obtained, and ``command`` (:func:`repeat_command`) to
    obtain them again.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    mission_source : str or None, optional
        The mission's source, shown if given. Default: None.
    command : str or None, optional
        The command that repeats the tuning (:func:`repeat_command`). Default: None.

    Returns
    -------
    str
        The lines of the block, joined by newlines (without comment marks).
    """
    date = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    lines = [
        f"slungload {_version()} tuned gain set ({date})",
        f"model: {result.model}; phase: {result.phase}; seed: {result.seed}; "
        f"evaluations: {result.evaluations}; wall time: {result.wall_time_s:.1f} s",
        f"method: {result.method}",
        f"objective ({result.phase}): {result.start_value:.6g} -> {result.value:.6g}"
        f" (start/best = {result.improvement:.3g})",
    ]
    for s in result.stages:
        lines.append(
            f"  {s.phase}: {s.start_value:.6g} -> {s.value:.6g} in {s.evaluations} evaluations"
        )
    for label, m in (("start", result.start_metrics), ("tuned", result.metrics)):
        lines.append(
            f"{label}: status {short_status(m)}, pull max quadrotor "
            f"error {millimetres(m['pull']['max_quad_error_m'])}, transport max load error "
            f"{millimetres(m['transport']['max_load_error_m'])}"
        )
    if result.robust and result.robust_start and result.robust_best:
        a, b = result.robust_start, result.robust_best
        lines.append(
            f"robust: each evaluation flew {b['runs']} sampled plants (runs 0..{result.robust - 1}"
            f" of the mission's [montecarlo] study, seed {result.robust_seed}; objective: their"
            f" mean); success {a['success']}/{a['runs']} -> {b['success']}/{b['runs']}"
        )
        if result.nominal_bounds:
            lines.append(
                "nominal bounds: each evaluation also flew the nominal mission and paid"
                " fail_penalty x its excess over the paper's bounds (40 mm pull, 250 mm"
                " transport)"
            )
    if mission_source:
        lines.append(f"mission: {mission_source}")
    if command:
        lines.append(f"repeat with: {command}")
    lines.append(
        "Use with: slungload run --gains FILE (or --mission FILE: the other sections default)"
    )
    return "\n".join(lines)


def write_gain_file(
    result: TuneResult,
    path: str | Path,
    mission_source: str | None = None,
    command: str | None = None,
) -> Path:
    """Write ``result.gains`` as a commented ``[gains]`` TOML file, atomically.

    :func:`gain_file_header` says how they were obtained.

    Parameters
    ----------
    result : TuneResult
        The tuning's outcome.
    path : str or pathlib.Path
        The TOML file to write.
    mission_source : str or None, optional
        The mission's source, shown in the header. Default: None.
    command : str or None, optional
        The command that repeats the tuning (:func:`repeat_command`). Default: None.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    from slungload.analysis.io import atomic_write_text
    from slungload.config import gains_to_toml

    return atomic_write_text(
        path,
        gains_to_toml(result.gains, header=gain_file_header(result, mission_source, command)),
    )
