"""``slungload run``: fly a mission and write its run directory (figures, CSV, metrics,
the mission as flown), or replay a run directory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from slungload.analysis.metrics import short_status
from slungload.cli.options import (
    EXIT_RUN_FAILED,
    TEAM_GAINS,
    AllowCodeOption,
    ModelOption,
    Terminated,
    check_out_dir,
    err,
    fail,
    fmt,
    grant_code,
    load_checked,
    model_error,
    out,
    select_gains,
    signalled,
    version,
)
from slungload.config import Mission, mission_to_toml


def summary_table(metrics: dict[str, Any]) -> Table:
    """The short summary printed after a run."""
    p, i, tr, c = metrics["pull"], metrics["impact"], metrics["transport"], metrics["conditions"]
    t = Table(
        title=f"slungload run: {short_status(metrics)} ({metrics['model']} model, "
        + (
            f"gains: {metrics.get('gain_set', '?')})"
            if metrics.get("controller", "paper") == "paper"
            else f"controller: motor-aware, gains: {metrics.get('gain_set', '?')})"
            if metrics.get("controller") == "motor-aware"
            else f"controller: {metrics['controller']})"
        )
    )
    t.add_column("quantity")
    t.add_column("value", justify="right")
    rows = [
        ("pull: cable taut at", fmt(p["t_taut_s"], " s")),
        ("pull: transport began at", fmt(metrics["t_switch_s"], " s")),
        ("pull: max quadrotor error", fmt(p["max_quad_error_m"], " mm", 1e3)),
        ("pull: rms quadrotor error", fmt(p["rms_quad_error_m"], " mm", 1e3)),
        ("pull: max rotor speed", fmt(p["max_rotor_speed_rad_s"], " rad/s")),
        ("impact: speed along cable", fmt(i["speed_along_cable_m_s"], " m/s")),
        ("impact: energy lost", fmt(i["energy_lost_J"], " J")),
        ("transport: max load error", fmt(tr["max_load_error_m"], " mm", 1e3)),
        ("transport: rms load error", fmt(tr["rms_load_error_m"], " mm", 1e3)),
        ("transport: final load error", fmt(tr["final_load_error_m"], " mm", 1e3)),
        ("transport: max psi_L / psi_R", f"{fmt(tr['max_psi_L'])} / {fmt(tr['max_psi_R'])}"),
        ("transport: slack episodes", str(tr["slack_episodes"])),
        ("load left the surface", fmt(metrics.get("load_left_surface"))),
        ("transport: max rotor speed", fmt(tr["max_rotor_speed_rad_s"], " rad/s")),
    ]
    pk = metrics.get("pickup")
    if pk:
        lift = pk["liftoff_t_s"]
        rows += [
            ("pick-up: slack->taut jerks", str(pk["jerks"])),
            (
                "pick-up: load lifted off for good at",
                "-" if lift is None else f"{lift:.4g} s, after {pk['hops_before_liftoff']} hops",
            ),
        ]
        if pk["hops_before_liftoff"] and pk.get("highest_hop_m") is not None:
            rows.append(("pick-up: highest hop", f"{1e6 * pk['highest_hop_m']:.3g} µm"))
        up = pk.get("quadrotor_takeoff_t_s")
        down = pk.get("quadrotor_touchdowns") or 0
        if up is not None or down:
            rows.append(
                (
                    "quadrotor: left the surface at",
                    ("-" if up is None else f"{up:.4g} s")
                    + (f", touched down {down} times" if down else ""),
                )
            )
    if "settling_time_s" in tr:
        ts_ = tr["settling_time_s"]
        tol = f"{1e3 * tr['settle_tolerance_m']:.3g} mm"
        rows.append(
            (
                f"target: load settled within {tol}",
                "not within the flight"
                if ts_ is None
                else "at arrival"
                if ts_ == 0.0
                else f"{ts_:.3g} s after arrival",
            )
        )
    st = metrics.get("steady")
    if st and st.get("quad_position_amplitude_m") is not None:
        a, b = st["window_s"]
        rows.append(
            (
                f"after the transients (t = {a:.4g}..{b:.4g} s)",
                f"quadrotor ±{fmt(st['quad_position_amplitude_m'], ' mm', 1e3, 2)}, tilt"
                f" ±{fmt(st['tilt_amplitude_deg'], ' deg', 1.0, 2)}, rotors"
                f" ±{fmt(st['rotor_speed_amplitude_rad_s'], ' rad/s', 1.0, 2)}",
            )
        )
    for key in ("eq28", "eq41_pull", "eq41_transport", "eq51"):
        if key in c:
            rows.append(
                (f"condition eq. {c[key]['equation']}", "held" if c[key]["held"] else "not held")
            )
    for r in rows:
        t.add_row(*r)
    return t


def run(
    mission: Annotated[
        Path | None, typer.Option("--mission", help="mission TOML file (default: the paper's)")
    ] = None,
    model: ModelOption = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="gain set: a built-in name (paper, ...) or a TOML file with a [gains] table;"
            " default: the mission file's [gains] if it has one, else the best set known"
            " for the model",
        ),
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="output directory")] = Path(
        "slungload-run"
    ),
    replay: Annotated[
        Path | None,
        typer.Option(
            "--replay",
            help="fly the run in DIR again as it flew: its mission.toml, which records the"
            " model, the gains and the seeds (same as --mission DIR/mission.toml)",
        ),
    ] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
    animate: Annotated[
        bool,
        typer.Option(
            "--animate",
            help="then write DIR/flight.mp4 and DIR/flight.html (as `slungload animate DIR`)",
        ),
    ] = False,
    html: Annotated[
        bool,
        typer.Option("--html/--no-html", help="with --animate: also write DIR/flight.html"),
    ] = True,
    allow_code: AllowCodeOption = False,
) -> None:
    """Fly the mission and write metrics.json, timeseries.csv, mission.toml, figures/."""
    grant_code(allow_code)
    if bad := model_error(model):
        fail(bad)
    if not html and not animate:
        fail("--no-html: only with --animate (it is the animation's HTML view)")
    if replay is not None:
        if mission is not None:
            fail("--replay: flies DIR/mission.toml; give it or --mission, not both")
        mission = replay / "mission.toml"
        if not mission.is_file():
            fail(f"--replay: {replay}: no mission.toml (not the directory of a run)")
    m, model = load_checked(mission, model, team=True)
    if replay is not None and m.flight.slungload_version not in ("", version()):
        err.print(
            f"note: {replay} was flown by slungload {m.flight.slungload_version}, this is"
            f" {version()}; the replay may differ",
            highlight=False,
        )
    if m.quadrotors:  # a team (issue 20): its controller's gains are [team]'s
        from slungload.simulation.team_mission import team_error

        if gains is not None:
            fail(TEAM_GAINS)
        if bad := team_error(m, model):
            fail(bad)
        gain_set = ""
    else:
        m, gain_set = select_gains(m, mission, gains, model)
    check_out_dir(out_dir, () if no_figures else ("figures",))
    from slungload.analysis.rundir import RunDirectory

    here = Path.cwd().resolve()
    if out_dir.resolve() in (here, *here.parents):
        fail(
            f"--out: {out_dir} is the current directory or holds it; a run replaces its"
            " directory whole: name a directory of its own"
        )
    run_dir = RunDirectory(out_dir)
    if msg := run_dir.open():  # locked from here until the process ends
        fail(f"--out: {msg}")
    try:
        if m.quadrotors:
            _run_team_locked(
                m, model, out_dir, run_dir, no_figures=no_figures, quiet=quiet,
                animate=animate, html=html,
            )  # fmt: skip
        else:
            _run_locked(
                m, model, gain_set, out_dir, run_dir, no_figures=no_figures, quiet=quiet,
                animate=animate, html=html,
            )  # fmt: skip
    finally:
        run_dir.close()


def _run_locked(
    m: Mission,
    model: str,
    gain_set: str,
    out_dir: Path,
    run_dir: Any,
    *,
    no_figures: bool,
    quiet: bool,
    animate: bool,
    html: bool,
) -> None:
    """`run` once its output directory is locked: fly, write the run into the staging
    directory, swap it in (analysis.rundir), animate, report."""
    animation_plan = _animation_plan(out_dir, html) if animate else None
    # Imported here so that `slungload mission` and input errors stay instant.
    from slungload._progress import progress_bar
    from slungload.analysis.figures import write_figures
    from slungload.analysis.io import (
        atomic_write_text,
        write_json,
        write_timeseries_csv,
    )
    from slungload.simulation.mission import fly

    with progress_bar(
        err, "flying", m.pull.duration + m.transport.duration, quiet=quiet,
        detail="t = {task.completed:.2f} / {task.total:.2f} s",
    ) as update:  # fmt: skip
        report = None
        if update is not None:

            def report(t: float, t_end: float) -> None:
                update(t, total=max(t_end, t))

        result = fly(m, model=model, progress=report)
    if (code := signalled()) is not None or result.status == "interrupted":
        # a signal whose exception was lost (it fell in a finalizer): stop here all the
        # same, with nothing written
        raise Terminated(code or 130)

    metrics = result.metrics()
    metrics["gain_set"] = gain_set
    # the whole run goes into a fresh directory, swapped in for the previous one at
    # the end: a kill leaves one run or the other, never a mix
    d = run_dir.stage(subdirs=() if no_figures else ("figures",))
    record = m.flight.model_copy(
        update={"model": model, "gain_set": gain_set, "slungload_version": version()}
    )
    atomic_write_text(d / "mission.toml", mission_to_toml(m.model_copy(update={"flight": record})))
    ts = result.timeseries()
    write_timeseries_csv(ts, d / "timeseries.csv")
    write_json(metrics, d / "metrics.json")
    if not no_figures:
        from slungload.analysis.metrics import figure_hover_speeds

        hover = figure_hover_speeds(metrics)
        with progress_bar(
            err, "figures", 9, quiet=quiet, count=True, detail="{task.fields[name]}", name="Fig. 2"
        ) as update:  # fmt: skip
            step = None
            if update is not None:

                def step(done: int, total: int) -> None:
                    update(done, total=total, name=f"Fig. {done + 2}" if done < total else "")

            write_figures(
                ts, d / "figures", label=f"{model} model", hover_speed=hover, progress=step
            )
    d = run_dir.commit()  # (an earlier run's figures and animations go with it)
    out.print(summary_table(metrics))
    for w in metrics.get("warnings", []):
        err.print(f"warning: {w}", highlight=False, markup=False, soft_wrap=True)
    out.print(
        f"wrote {d}/ (metrics.json, timeseries.csv, mission.toml"
        f"{'' if no_figures else ', figures/'})",
        highlight=False,
    )
    if animation_plan is not None:
        _animate(animation_plan, quiet)
    if not result.ok:
        err.print(
            f"run stopped: {result.failure_report()}",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
        raise typer.Exit(EXIT_RUN_FAILED)


def _animation_plan(out_dir: Path, html: bool) -> Any:
    """`run --animate`'s plan, checked before flying (ffmpeg, plotly, the options)."""
    from slungload.analysis.animation import AnimationInputError, plan_animation

    try:
        return plan_animation(out_dir, html=html, check_run_dir=False)
    except AnimationInputError as e:
        fail(str(e))


def _animate(plan: Any, quiet: bool) -> None:
    """Animate the run just written (`run --animate`)."""
    from slungload.analysis.animation import AnimationInputError, run_with_progress

    try:
        run_with_progress(plan, quiet)
    except AnimationInputError as e:  # e.g. a run that stopped before its first row
        err.print(f"animate: {e}", highlight=False, markup=False, soft_wrap=True)
        raise typer.Exit(EXIT_RUN_FAILED) from None


def team_summary_table(metrics: dict[str, Any]) -> Table:
    """The short summary printed after a team's run."""
    t = Table(
        title=f"slungload run: {metrics['status']} (a team of {metrics['n']},"
        f" {metrics['model']} model, Lee-Sreenath-Kumar controller)"
    )
    t.add_column("quantity")
    t.add_column("value", justify="right")
    tr = metrics.get("transport") or {}
    up = metrics.get("after_liftoff") or {}
    rows = [
        ("first cable taut at", fmt(metrics["t_first_taut_s"], " s")),
        ("load lifted off at", fmt(metrics["t_liftoff_s"], " s")),
        ("transport began at", fmt(metrics["t_switch_s"], " s")),
        ("jerks / lift-offs / landings",
         f"{metrics['jerks']} / {metrics['liftoffs']} / {metrics['landings']}"),
        ("cables going slack after the lift-off", str(sum(metrics["slack_after_liftoff"]))),
        ("closest two vehicles", fmt(metrics["min_vehicle_distance_m"], " m")),
        ("largest cable angle after the lift-off",
         fmt(None if not up else up["max_cable_angle_rad"] * 57.29577951308232, " deg")),
        ("transport: max load error", fmt(tr.get("max_load_error_m"), " mm", 1e3)),
        ("transport: final load error", fmt(tr.get("final_load_error_m"), " mm", 1e3)),
    ]  # fmt: skip
    for name, value in rows:
        t.add_row(name, value)
    return t


def _run_team_locked(
    m: Mission,
    model: str,
    out_dir: Path,
    run_dir: Any,
    *,
    no_figures: bool,
    quiet: bool,
    animate: bool,
    html: bool,
) -> None:
    """`run` for a team (issue 20): fly it by the hybrid reference, write the run into the
    staging directory and swap it in, animate (the video and the HTML view), as for one
    vehicle."""
    animation_plan = _animation_plan(out_dir, html) if animate else None
    from slungload._progress import progress_bar
    from slungload.analysis.io import atomic_write_text, write_json, write_timeseries_csv
    from slungload.simulation.team_mission import (
        fly_team,
        team_metrics,
        team_setup,
        team_timeseries,
    )

    setup = team_setup(m, model)
    total = m.pull.duration + m.transport.duration + m.transport.hold
    with progress_bar(
        err, "flying the team", total, quiet=quiet, detail="t = {task.completed:.2f} s"
    ) as update:
        if update is not None:
            inner = setup.commands

            def commands(t: float, y: Any) -> Any:  # (asked once a period)
                update(t, total=max(total, t))
                return inner(t, y)

            setup.commands = commands
        f = fly_team(setup)
    if (code := signalled()) is not None:
        raise Terminated(code)
    ts = team_timeseries(setup, f)
    metrics = team_metrics(setup, f, ts)
    d = run_dir.stage(subdirs=() if no_figures else ("figures",))
    record = m.flight.model_copy(update={"model": model, "slungload_version": version()})
    atomic_write_text(d / "mission.toml", mission_to_toml(m.model_copy(update={"flight": record})))
    write_timeseries_csv(ts, d / "timeseries.csv", columns=list(ts))
    write_json(metrics, d / "metrics.json")
    if not no_figures:
        from slungload.analysis.team_figures import write_team_figure

        write_team_figure(ts, metrics, d / "figures" / "team.png")
    d = run_dir.commit()
    out.print(team_summary_table(metrics))
    out.print(
        f"wrote {d}/ (metrics.json, timeseries.csv, mission.toml"
        f"{'' if no_figures else ', figures/team.png'})",
        highlight=False,
    )
    if animation_plan is not None:
        _animate(animation_plan, quiet)
    if metrics["status"] != "ok":
        err.print(f"run stopped: {metrics['status']}: {metrics['message']}", highlight=False,
                  markup=False, soft_wrap=True)  # fmt: skip
        raise typer.Exit(EXIT_RUN_FAILED)
