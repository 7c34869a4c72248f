"""``slungload tune``: tune the gains (:func:`slungload.tuning.tune`) and write them as a
gain file."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from slungload.analysis.metrics import short_status
from slungload.cli.options import ModelOption, check_out_file, err, fail, model_error, sets_gains
from slungload.config import Gains, MissionError
from slungload.models.plant import PLANTS, plant_spec
from slungload.tuning import (
    PHASES,
    PULL_KEYS,
    STATE_FEEDBACK_TRANSPORT,
    TRANSPORT_KEYS,
    MarginConstraints,
    TuneResult,
    millimetres,
    repeat_command,
    tune,
    write_gain_file,
)


def _load_start(spec: str) -> Gains:
    from slungload.gainsets import load_gain_set

    try:
        return load_gain_set(spec)
    except MissionError as e:
        fail(f"--start: {e}")
        raise  # unreachable


def _why(metrics: dict[str, Any]) -> str:
    """Where and how a flight stopped, without its state vectors."""
    text = str(metrics.get("status", "?"))
    return text.partition(": ")[2].split(":")[0] or text


def _summary(result: TuneResult, out: Path):
    from rich.table import Table

    t = Table(title=f"slungload tune: {result.phase} on the {result.model} model")
    t.add_column("quantity")
    t.add_column("start", justify="right")
    t.add_column("tuned", justify="right")
    t.add_row("objective", f"{result.start_value:.5g}", f"{result.value:.5g}")
    sm, bm = result.start_metrics, result.metrics
    t.add_row("status", short_status(sm), short_status(bm))
    t.add_row(
        "pull: max quadrotor error",
        millimetres(sm["pull"]["max_quad_error_m"]),
        millimetres(bm["pull"]["max_quad_error_m"]),
    )
    t.add_row(
        "transport: max load error",
        millimetres(sm["transport"]["max_load_error_m"]),
        millimetres(bm["transport"]["max_load_error_m"]),
    )
    if result.robust and result.robust_start and result.robust_best:
        a, b = result.robust_start, result.robust_best
        t.add_row(
            f"robust: success on {b['runs']} sampled plants",
            f"{a['success']}/{a['runs']}",
            f"{b['success']}/{b['runs']}",
        )
    for stage in ("pull", "transport"):
        if result.phase not in (stage, "both"):
            continue
        a, b = getattr(result.start_gains, stage), getattr(result.gains, stage)
        for k in PULL_KEYS if stage == "pull" else TRANSPORT_KEYS:
            t.add_row(f"{stage}.{k}", f"{getattr(a, k):.6g}", f"{getattr(b, k):.6g}")
    return t


def tune_command(
    mission: Annotated[
        Path | None,
        typer.Option("--mission", help="mission TOML file (default: the paper's)"),
    ] = None,
    model: ModelOption = None,
    phase: Annotated[
        str,
        typer.Option(
            "--phase",
            help="gains to tune: pull, transport or both (pull, then transport); for a set"
            " with [gains.motor] state_feedback, transport refines its gain K on the"
            " mission's OS4 loops, the margins as constraints",
        ),
    ] = "both",
    start: Annotated[
        str | None,
        typer.Option(
            "--start",
            help="start gains: a gain set name or a gain TOML file (default, as for run: the"
            " mission file's [gains] if it has one, else the best set known for the model)",
        ),
    ] = None,
    max_evals: Annotated[
        int,
        typer.Option(
            "--max-evals",
            help="evaluations per tuned phase (each a flight, or --robust flights); for a"
            " state feedback's --phase transport, SLSQP iterations",
        ),
    ] = 200,
    seed: Annotated[int, typer.Option("--seed", help="seed of the search")] = 0,
    robust: Annotated[
        int,
        typer.Option(
            "--robust",
            help="sampled plants per evaluation (>= 0): minimise the mean objective over"
            " runs 0..K-1 of the mission's Monte Carlo study; 0 = the nominal mission",
        ),
    ] = 0,
    robust_seed: Annotated[
        int, typer.Option("--robust-seed", help="study seed of the sampled plants (>= 0)")
    ] = 0,
    jobs: Annotated[
        int | None, typer.Option("--jobs", help="threads for --robust (>= 1; default: cores)")
    ] = None,
    nominal_bounds: Annotated[
        bool,
        typer.Option(
            "--nominal-bounds",
            help="with --robust: also fly the nominal mission and penalise its errors over"
            " the paper's bounds (40 mm pull, 250 mm transport)",
        ),
    ] = False,
    min_phase_margin: Annotated[
        float,
        typer.Option(
            "--min-phase-margin", help="deg: each loop's phase margin at the stage's trim (0: off)"
        ),
    ] = 0.0,
    min_delay_margin: Annotated[
        float, typer.Option("--min-delay-margin", help="s: each loop's delay margin (0: off)")
    ] = 0.0,
    min_damping: Annotated[
        float,
        typer.Option(
            "--min-damping", help="damping ratio of every closed-loop pole under 5 Hz (0: off)"
        ),
    ] = 0.0,
    out: Annotated[Path, typer.Option("--out", help="gain file written")] = Path(
        "tuned-gains.toml"
    ),
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
) -> None:
    """Tune the controller gains on a mission and write them as a gain file."""
    from rich.console import Console

    if bad := model_error(model):
        fail(bad)
    if phase not in PHASES:
        fail(f"--phase: must be one of {', '.join(PHASES)} (got {phase!r})")
    from slungload.config import MAX_SEED

    if not 1 <= max_evals <= 100_000:
        fail(f"--max-evals: must be 1 .. 100,000 (got {max_evals})")
    if not 0 <= seed <= MAX_SEED:
        fail(f"--seed: must be 0 .. {MAX_SEED} (got {seed})")
    if not 0 <= robust <= 10_000:
        fail(f"--robust: must be 0 .. 10,000 sampled plants (got {robust})")
    if not 0 <= robust_seed <= MAX_SEED:
        fail(f"--robust-seed: must be 0 .. {MAX_SEED} (got {robust_seed})")
    if jobs is not None and jobs < 1:
        fail(f"--jobs: must be >= 1 (got {jobs})")
    if nominal_bounds and robust == 0:
        fail("--nominal-bounds: needs --robust K with K >= 1")
    for opt, v in (
        ("--min-phase-margin", min_phase_margin),
        ("--min-delay-margin", min_delay_margin),
        ("--min-damping", min_damping),
    ):
        if not 0.0 <= v < math.inf:
            fail(f"{opt}: must be >= 0 (got {v})")
    margins = MarginConstraints(min_phase_margin, min_delay_margin, min_damping)
    from slungload.cli.options import read_mission, resolve_model

    try:
        m = read_mission(mission)
    except MissionError as e:
        fail(str(e))
    model = resolve_model(model, m)

    if m.quadrotors:  # a team: its transport gains, by its own flights (tuning.team)
        if start is not None or min_phase_margin or min_delay_margin or min_damping:
            fail(
                "--start, --min-*-margin, --min-damping: a team tunes its [team] gains from"
                " the mission file's, by flights (no margins yet)"
            )
        _tune_team(m, model, max_evals, robust, robust_seed, out, mission, quiet)
        return
    if (min_phase_margin or min_delay_margin or min_damping) and not plant_spec(model).attitude:
        ok = ", ".join(p.name for p in PLANTS if p.attitude)
        fail(f"--model: margin constraints need a model with an attitude: {ok} (got {model!r})")
    from slungload.gainsets import DEFAULT_FOR_MODEL

    if start is None and sets_gains(mission):
        g = m.gains  # as `slungload run` flies a mission file's own gains
    else:  # else, as run too, the best set known for the model
        g = _load_start(start or DEFAULT_FOR_MODEL.get(model, "paper"))
    check_out_file(out)
    if phase != "pull" and g.motor.state_feedback is not None:
        if phase == "transport":  # MA7: refine K itself, margins as constraints
            _refine_state_feedback(m, model, g, max_evals, robust, margins, out, mission, quiet)
            return
        fail(
            STATE_FEEDBACK_TRANSPORT.format(
                phase="--phase", pull="--phase pull", start="--start os4-motor-aware",
                refine="--phase transport",
            )
        )  # fmt: skip

    n_stages = 2 if phase == "both" else 1
    total = n_stages * max_evals
    from slungload._progress import progress_bar

    with progress_bar(
        err, "tuning", total, quiet=quiet, count=True, detail="best {task.fields[best]}", best="-"
    ) as update:
        report = None
        if update is not None:

            def report(i: int, best: float, current: float) -> None:
                update(i, best=f"{best:.4g}")

        try:
            result = tune(
                m, model, phase, g, max_evals, seed, report, robust, robust_seed, jobs,
                nominal_bounds, margins,
            )  # fmt: skip
        except ValueError as e:  # no valid sampled plant (the inputs are checked above)
            msg = str(e)
            fail(f"--robust: {msg.removeprefix('robust: ')}" if msg.startswith("robust") else msg)
            raise  # unreachable
    source = str(mission) if mission is not None else "the paper's (default)"
    write_gain_file(result, out, source, repeat_command(result, mission, start))
    o = Console()
    o.print(_summary(result, out))
    o.print(
        f"wrote {out} ({result.evaluations} evaluations, {result.wall_time_s:.1f} s)",
        highlight=False,
        markup=False,
    )
    if short_status(result.metrics) != "ok":  # a lower objective is not yet a flight that works
        err.print(
            f"warning: the tuned gains do not fly the mission ({_why(result.metrics)})."
            " Give more --max-evals, or --start from a set that flies (slungload run"
            " --gains NAME tells)",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )


def _tune_team(
    m: Any, model: str, max_evals: int, robust: int, robust_seed: int, out: Path,
    mission: Path | None, quiet: bool,
) -> None:  # fmt: skip
    """``slungload tune`` on a team's mission file (:func:`slungload.tuning.team.tune_team`):
    writes the mission with the tuned ``[team]`` gains to ``out``."""
    from rich.console import Console

    from slungload._progress import progress_bar
    from slungload.analysis.io import atomic_write_text
    from slungload.config.toml import mission_to_toml
    from slungload.simulation.team_mission import team_error
    from slungload.tuning.team import tune_team

    if msg := team_error(m, model):
        fail(f"--mission: {mission}: {msg}")
    if robust > 100:
        fail(f"--robust: a team tunes over at most 100 sampled plants (got {robust})")
    check_out_file(out)
    with progress_bar(
        err, "tuning the team", max_evals, quiet=quiet, count=True,
        detail="best {task.fields[best]}", best="-",
    ) as update:  # fmt: skip
        report = None
        if update is not None:

            def report(i: int, best: float) -> None:
                update(i, best=f"{best:.4g}")

        r = tune_team(m, model, max_evals, robust, robust_seed, report)
    atomic_write_text(out, mission_to_toml(r.mission))
    o = Console()
    o.print(
        f"team gains ({model}, the nominal plant and {robust} drawn, seed {robust_seed}):"
        f" score {1e3 * r.start_score:.4g} -> {1e3 * r.best_score:.4g} mm"
        " (the worst flight's transport error, plus 1 m per failed requirement)",
        highlight=False, markup=False,
    )  # fmt: skip
    for k, v in r.best.items():
        o.print(f"  {k}: {r.start[k]:.4g} -> {v:.4g}", highlight=False, markup=False)
    o.print(
        f"wrote {out} ({r.evaluations} evaluations, {r.flights} flights, {r.wall_time_s:.1f} s);"
        f" fly it with: slungload run --mission {out}",
        highlight=False, markup=False,
    )  # fmt: skip


#: most SLSQP iterations of a state feedback's refinement (--max-evals)
MAX_REFINE_ITER = 500


def _refine_state_feedback(
    m: Any, model: str, g: Gains, max_iter: int, robust: int, margins: Any, out: Path,
    mission: Path | None, quiet: bool,
) -> None:  # fmt: skip
    """``tune --phase transport`` for a set flying MA7: refine its ``K`` on the mission's
    loops (tuning.state_feedback) and write the set."""
    from rich.console import Console
    from rich.table import Table

    from slungload.analysis.io import atomic_write_text
    from slungload.analysis.robust_feedback import TARGETS
    from slungload.config.toml import gains_to_toml
    from slungload.tuning.state_feedback import refine_state_feedback

    if model != "os4":
        fail(f"--model: the state feedback is refined on OS4's loops: os4 (got {model!r})")
    if robust:
        fail("--robust: the state feedback's refinement works on linearised loops; drop it")
    if not 1 <= max_iter <= MAX_REFINE_ITER:
        fail(f"--max-evals: the refinement's SLSQP iterations, 1 .. {MAX_REFINE_ITER}"
             f" (got {max_iter})")  # fmt: skip
    if m.sensors.delay != 0.0:
        fail(
            "--mission: sensors.delay: the refinement needs a loop without sensor delay"
            f" (got {m.sensors.delay} s)"
        )
    targets = dict(TARGETS)
    for key, v in (("pm_deg", margins.min_phase_margin_deg), ("dm_s", margins.min_delay_margin_s),
                   ("zeta", margins.min_damping)):  # fmt: skip
        if v > 0.0:
            targets[key] = v

    def show(i: int, t: float, least: str) -> None:
        if not quiet:
            err.print(f"  iteration {i}: t = {t:.4f} ({least})", highlight=False, markup=False)

    r = refine_state_feedback(m, g, max_iter=max_iter, targets=targets, callback=show)
    source = str(mission) if mission is not None else "the paper's (default)"
    header = (
        f"tuned by: slungload tune --phase transport on {source}: [gains.motor] state_feedback"
        f" refined on OS4's loops\n(tuning/state_feedback.py): hard {', '.join(r.hard)};"
        f" soft {', '.join(r.soft)};\ntargets {targets}; SLSQP {r.iterations} iterations"
        f" ({r.message}; the best point, iteration {r.kept}), least soft requirement"
        f" t = {r.t:.4f}"
    )
    atomic_write_text(out, gains_to_toml(r.gains, header))
    t = Table(title="least requirement per case (measured over target; >= 1 meets it)")
    for col in ("case", "phase margin", "delay margin", "damping < 5 Hz", "wind step"):
        t.add_column(col)

    def least(reqs: dict[str, float], case: str, kind: str) -> float | None:
        v = [
            x for k, x in reqs.items() if k.startswith(case + " ") and f" {kind}" in k[len(case) :]
        ]
        return min(v) if v else None

    short = []
    for case in (*r.hard, *r.soft):
        cells = []
        for kind in ("pm", "dm", "zeta", "wind"):
            a, b = least(r.start, case, kind), least(r.result, case, kind)
            cells.append(("" if a is None else f"{a:.3f} -> ") + ("-" if b is None else f"{b:.3f}"))
            if case in r.hard and b is not None and b < 1.0:
                short.append(f"{case} {kind} {b:.3f}")
        t.add_row(case + (" (hard)" if case in r.hard else ""), *cells)
    o = Console()
    o.print(t)
    o.print(f"wrote {out} ({r.iterations} iterations, the best point from iteration {r.kept},"
            f" {r.wall_time_s:.1f} s; the least soft requirement {r.t:.3f})", highlight=False,
            markup=False)  # fmt: skip
    # the flights: a refinement on margins alone may trade the path's tracking for them
    from slungload import fly
    from slungload.gainsets import with_gains

    errors = {}
    for label, gains in (("start", g), ("refined", r.gains)):
        met = fly(with_gains(m, gains), model="os4").metrics()
        tr = met.get("transport", {})
        e, f = tr.get("max_load_error_m"), tr.get("final_load_error_m")
        errors[label] = e if met["status"] == "ok" and e is not None else math.inf
        o.print(
            f"flown with the {label} gain: {met['status']}, transport max "
            + ("-" if e is None else f"{1e3 * e:.2f} mm")
            + ", at the path's end "
            + ("-" if f is None else f"{1e3 * f:.3f} mm"),
            highlight=False,
            markup=False,
        )
    if errors["refined"] > 1.02 * errors["start"]:  # (2 %: not a rounding's worth)
        err.print(
            "warning: the refined gain tracks the path worse than the start's (the refinement"
            " has margins, damping and the wind step as requirements, not the tracking:"
            " docs/state-feedback.md); check it in wind and in a Monte Carlo study before"
            " keeping it",
            highlight=False, markup=False, soft_wrap=True,
        )  # fmt: skip
    if short:
        err.print(
            f"warning: hard requirements short of their targets: {'; '.join(short)} (SLSQP:"
            f" {r.message}; give more --max-evals, or lower the targets)",
            highlight=False, markup=False, soft_wrap=True,
        )  # fmt: skip
