"""Command line: ``slungload run``, ``slungload mission``, ``slungload margins``.

The shell only: it validates every input before any work starts (one line naming the
field on error, exit code 2, nothing written), flies the mission through
:func:`slungload.fly`, and writes the outputs atomically.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from slungload._cli_options import (
    AllowCodeOption,
    ModelOption,
    Terminated,
    grant_code,
    model_error,
    out_dir_error,
    read_mission,
    resolve_model,
    sets_gains,
    signalled,
)
from slungload.analysis.metrics import short_status
from slungload.config import Mission, MissionError, _one_line, default_mission, mission_to_toml

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    # plain help: rich's markup would take "[gains]" or "[seed, i]" in a help text for a
    # style tag and drop it
    rich_markup_mode=None,
    help="Plan and fly a quadrotor that picks up a cable-suspended load and carries it.",
    context_settings={"help_option_names": ["-h", "--help"]},
    # an unexpected exception is main()'s: one line and a log, not a page of traceback
    pretty_exceptions_enable=False,
)
err = Console(stderr=True)
out = Console()

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 1


def _version() -> str:
    from slungload import __version__

    return __version__


def _print_version(value: bool) -> None:
    if value:
        from slungload import __version__

        out.print(f"slungload {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _housekeeping(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    # at the start of every command: the compile caches of earlier versions go
    # (slungload._numba_cache.prune_stale; never the one in use)
    from slungload._cli_options import exit_on_sigterm
    from slungload._numba_cache import prune_stale

    exit_on_sigterm()  # so that `kill` leaves no temporary file behind
    prune_stale()


def _fail(message: str) -> None:
    """Print one line and exit non-zero (bad input: nothing has been written)."""
    err.print(f"error: {message}", highlight=False, markup=False, soft_wrap=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def _load(mission_file: Path | None, model: str | None = None) -> tuple[Mission, str]:
    """The mission to fly, its controller resolved (a ``[controller] name`` that cannot be
    imported or built is refused here, before anything is flown or written), and the
    model to fly it on (:func:`slungload._cli_options.resolve_model`)."""
    from slungload.controllers.registry import make_controller

    try:
        m = read_mission(mission_file)
    except MissionError as e:
        _fail(str(e))
        raise  # unreachable, for type checkers
    try:
        make_controller(m)
    except MissionError as e:
        _fail(f"--mission: {e}")
    from slungload.simulation.mission import flight_error

    model = resolve_model(model, m)
    if msg := flight_error(m, model, start=False):  # (the start: read_mission)
        _fail(f"--mission: {mission_file}: {msg}")
    from slungload.config import plausibility_warnings

    for w in plausibility_warnings(m):
        err.print(f"warning: {w}", highlight=False, markup=False, soft_wrap=True)
    return m, model


def _select_gains(m: Mission, mission_file: Path | None, spec: str | None, model: str):
    """The mission with the gains to fly, and the gain set's name for the record."""
    from slungload.gainsets import DEFAULT_FOR_MODEL, load_gain_set, with_gains

    if spec is None and sets_gains(mission_file):
        # a run's own mission.toml names the set its gains came from
        return m, m.flight.gain_set or f"mission file {mission_file}"
    name = spec if spec is not None else DEFAULT_FOR_MODEL.get(model, "paper")
    try:
        return with_gains(m, load_gain_set(name)), name
    except MissionError as e:  # named by the option, as its other errors are
        _fail(f"--gains: {e}")
        raise


def _check_out_dir(path: Path, figures: bool = True) -> None:
    """Refuse an output directory that cannot hold the results (and, if ``figures``,
    ``figures/``) before anything is flown."""
    if bad := out_dir_error(path, subdirs=("figures",) if figures else ()):
        _fail(bad)


def _fmt(v: Any, unit: str = "", scale: float = 1.0, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v * scale:.{digits}g}{unit}"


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
        ("pull: cable taut at", _fmt(p["t_taut_s"], " s")),
        ("pull: transport began at", _fmt(metrics["t_switch_s"], " s")),
        ("pull: max quadrotor error", _fmt(p["max_quad_error_m"], " mm", 1e3)),
        ("pull: rms quadrotor error", _fmt(p["rms_quad_error_m"], " mm", 1e3)),
        ("pull: max rotor speed", _fmt(p["max_rotor_speed_rad_s"], " rad/s")),
        ("impact: speed along cable", _fmt(i["speed_along_cable_m_s"], " m/s")),
        ("impact: energy lost", _fmt(i["energy_lost_J"], " J")),
        ("transport: max load error", _fmt(tr["max_load_error_m"], " mm", 1e3)),
        ("transport: rms load error", _fmt(tr["rms_load_error_m"], " mm", 1e3)),
        ("transport: final load error", _fmt(tr["final_load_error_m"], " mm", 1e3)),
        ("transport: max psi_L / psi_R", f"{_fmt(tr['max_psi_L'])} / {_fmt(tr['max_psi_R'])}"),
        ("transport: slack episodes", str(tr["slack_episodes"])),
        ("load left the surface", _fmt(metrics.get("load_left_surface"))),
        ("transport: max rotor speed", _fmt(tr["max_rotor_speed_rad_s"], " rad/s")),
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
                f"quadrotor ±{_fmt(st['quad_position_amplitude_m'], ' mm', 1e3, 2)}, tilt"
                f" ±{_fmt(st['tilt_amplitude_deg'], ' deg', 1.0, 2)}, rotors"
                f" ±{_fmt(st['rotor_speed_amplitude_rad_s'], ' rad/s', 1.0, 2)}",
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


@app.command()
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
        _fail(bad)
    if not html and not animate:
        _fail("--no-html: only with --animate (it is the animation's HTML view)")
    if replay is not None:
        if mission is not None:
            _fail("--replay: flies DIR/mission.toml; give it or --mission, not both")
        mission = replay / "mission.toml"
        if not mission.is_file():
            _fail(f"--replay: {replay}: no mission.toml (not the directory of a run)")
    m, model = _load(mission, model)
    if replay is not None and m.flight.slungload_version not in ("", _version()):
        err.print(
            f"note: {replay} was flown by slungload {m.flight.slungload_version}, this is"
            f" {_version()}; the replay may differ",
            highlight=False,
        )
    m, gain_set = _select_gains(m, mission, gains, model)
    _check_out_dir(out_dir, figures=not no_figures)
    from slungload.analysis.rundir import RunDirectory

    here = Path.cwd().resolve()
    if out_dir.resolve() in (here, *here.parents):
        _fail(
            f"--out: {out_dir} is the current directory or holds it; a run replaces its"
            " directory whole: name a directory of its own"
        )
    run_dir = RunDirectory(out_dir)
    if msg := run_dir.open():  # locked from here until the process ends
        _fail(f"--out: {msg}")
    try:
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
    animation_plan = None
    if animate:  # check the animation's needs (ffmpeg, plotly) before flying
        from slungload.analysis.animation import AnimationInputError, plan_animation

        try:
            animation_plan = plan_animation(out_dir, html=html, check_run_dir=False)
        except AnimationInputError as e:
            _fail(str(e))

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
        update={"model": model, "gain_set": gain_set, "slungload_version": _version()}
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
        from slungload.analysis.animation import AnimationInputError, run_with_progress

        try:
            run_with_progress(animation_plan, quiet)
        except AnimationInputError as e:  # e.g. a run that stopped before its first row
            err.print(f"animate: {e}", highlight=False, markup=False, soft_wrap=True)
            raise typer.Exit(EXIT_RUN_FAILED) from None
    if not result.ok:
        err.print(
            f"run stopped: {result.failure_report()}",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
        raise typer.Exit(EXIT_RUN_FAILED)


@app.command("mission")
def mission_cmd(
    model: ModelOption = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="gain set to write into [gains]: a built-in name or a gain TOML file;"
            " default: the one `slungload run` flies on --model",
        ),
    ] = None,
) -> None:
    """Print the full default mission (the paper's) as TOML, ready to edit, with the
    gains `slungload run --model MODEL` flies, so that the file unedited flies as the
    plain command does."""
    if bad := model_error(model):
        _fail(bad)
    m = default_mission()
    if model is not None:  # the file then flies on it, as `run --model MODEL` does
        m = m.model_copy(update={"flight": m.flight.model_copy(update={"model": model})})
    flown = resolve_model(model, m)
    m, gain_set = _select_gains(m, None, gains, flown)
    about = "--gains" if gains is not None else f"what `slungload run --model {flown}` flies"
    sys.stdout.write(f"# [gains]: {gain_set}, {about}\n")
    sys.stdout.write(mission_to_toml(m))


def _margin_tables(result: dict[str, Any], n_poles: int = 10) -> list[Table]:
    """Two tables per trim of :func:`slungload.analysis.margins.mission_margins`: the
    margins per broken loop and the dominant closed-loop poles."""
    tables = []
    for tr in result["trims"]:
        stable = "stable" if tr["stable"] else "UNSTABLE"
        t = Table(
            title=f"{tr['trim']} ({result['model']} model, {result['gain_set']}): {stable}",
            caption=tr["description"],
        )
        for col in ("loop broken at", "gain margin", "phase crossover", "phase margin",
                    "gain crossover", "delay margin"):  # fmt: skip
            t.add_column(col, justify="left" if col == "loop broken at" else "right")
        for lo in tr["loops"]:
            t.add_row(
                lo["channel"],
                _fmt(lo["gain_margin_db"], " dB"),
                _fmt(lo["phase_crossover_hz"], " Hz"),
                _fmt(lo["phase_margin_deg"], " deg"),
                _fmt(lo["gain_crossover_hz"], " Hz"),
                _fmt(lo["delay_margin_s"], " ms", 1e3),
            )
        tables.append(t)
        p = Table(title=f"{tr['trim']}: dominant closed-loop poles (s = ln z / dt)")
        for col in ("s (1/s)", "f_n", "damping", "mode"):
            p.add_column(col, justify="right" if col != "mode" else "left")
        for pole in tr["poles"][:n_poles]:
            im = pole["s_im"]
            p.add_row(
                f"{pole['s_re']:.4g}" + (f" ± {im:.4g}j" if im > 0 else ""),
                _fmt(pole["natural_frequency_hz"], " Hz"),
                f"{pole['damping_ratio']:.3f}",
                f"{pole['mode']} ({pole['mode_share']:.0%})",
            )
        tables.append(p)
    return tables


@app.command("margins")
def margins_cmd(
    mission: Annotated[
        Path | None, typer.Option("--mission", help="mission TOML file (default: the paper's)")
    ] = None,
    model: Annotated[
        str | None,
        typer.Option(
            "--model",
            help="plant model: os4 (the evaluation model) or design; default: the mission"
            " file's [flight] model, else os4",
            show_default=False,
        ),
    ] = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="gain set: a built-in name (paper, ...) or a TOML file with a [gains] table;"
            " default: as `slungload run`",
        ),
    ] = None,
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write every margin and pole to FILE")
    ] = None,
) -> None:
    """Loop analysis of the sampled closed loop that flies: gain, phase and delay margins
    per plant-input channel and the dominant closed-loop poles, at a slack hover, a taut
    hover and the transport path's peak speed (docs/margins.md)."""
    from slungload.analysis.margins import margins_error

    if bad := model_error(model):
        _fail(bad)
    m, model = _load(mission, model)
    if model not in ("design", "os4"):
        _fail(f"--model: margins needs rotors and an attitude: design or os4 (got {model!r})")
    m, gain_set = _select_gains(m, mission, gains, model)
    if bad := margins_error(m, model):
        _fail(bad)
    if json_file is not None:
        from slungload._cli_options import out_file_error

        if bad := out_file_error(json_file, "--json"):
            _fail(bad)
    from slungload.analysis.margins import mission_margins

    result = mission_margins(m, model)
    result = {"gain_set": gain_set, **result}
    for t in _margin_tables(result):
        out.print(t)
    out.print(
        f"control period {result['control_period_s'] * 1e3:g} ms, sensor delay"
        f" {result['sensor_delay_periods']} periods; {result['method']}",
        highlight=False,
        soft_wrap=True,
    )
    if json_file is not None:
        from slungload.analysis.io import write_json

        write_json(result, json_file)
        out.print(f"wrote {json_file}", highlight=False)


def _register_commands() -> None:
    from slungload.analysis.animation import animate_command
    from slungload.analysis.report import reproduce_command
    from slungload.study.command import montecarlo_command
    from slungload.tuning import tune_command

    app.command("tune")(tune_command)
    app.command("reproduce")(reproduce_command)
    app.command("montecarlo")(montecarlo_command)
    app.command("animate")(animate_command)


_register_commands()


class _PipeSafeStdout:
    """``sys.stdout`` for the command: when its reader closes the pipe early
    (``slungload mission | head``), the rest of the output is dropped and the command
    finishes its work and exits as it would have (click's default exits 1, the code of
    a diverged run, and a command that still had files to write lost them)."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._broken = False

    def write(self, text: str) -> int:
        if not self._broken:
            try:
                self._stream.write(text)
            except BrokenPipeError:
                self._drop()
        return len(text)

    def flush(self) -> None:
        if not self._broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._drop()

    def _drop(self) -> None:
        self._broken = True
        # the interpreter flushes the real stdout at exit: make that flush succeed
        # (Python's documented recipe for SIGPIPE)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, self._stream.fileno())
        os.close(devnull)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


#: the exit status of an unexpected exception (a bug, or a case nothing checks yet)
EXIT_INTERNAL = 3


def crash_log(exc: BaseException) -> Path | None:
    """Write the traceback of ``exc`` to a new file and return its path (None if no
    directory takes it): ``$SLUNGLOAD_LOG_DIR``, else the system's temporary directory."""
    import tempfile
    import traceback

    text = "".join(traceback.format_exception(exc))
    text = f"slungload {_version()}, python {sys.version.split()[0]}\n{' '.join(sys.argv)}\n{text}"
    for d in (os.environ.get("SLUNGLOAD_LOG_DIR"), tempfile.gettempdir()):
        if not d:
            continue
        try:
            fd, name = tempfile.mkstemp(prefix="slungload-error-", suffix=".log", dir=d)
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            return Path(name)
        except OSError:
            continue
    return None


def main() -> None:
    """The ``slungload`` command (the Typer app, its stdout safe for an early-closed pipe).

    Whatever escapes the commands' own checks ends in one line naming the exception and
    the log holding its traceback (:func:`crash_log`), exit status 3."""
    from typer import _click as click  # (typer carries its own click)

    sys.stdout = _PipeSafeStdout(sys.stdout)  # type: ignore[assignment]
    try:
        # not standalone: a usage error is ours to print, in one line (click's takes
        # three); the commands' exit codes come back as the return value
        rv = app(standalone_mode=False)
    except click.exceptions.ClickException as e:
        if type(e).__name__ == "NoArgsIsHelpError":  # `slungload` alone: the help
            e.show()
        else:
            hint = f" (see {e.ctx.command_path} -h)" if getattr(e, "ctx", None) else ""
            err.print(
                _one_line(f"error: {e.format_message()}{hint}"),
                highlight=False,
                markup=False,
                soft_wrap=True,
            )
        raise SystemExit(e.exit_code) from None
    except typer.Abort:
        raise SystemExit(1) from None
    except Exception as exc:  # (SystemExit, KeyboardInterrupt: the commands' own exits)
        log = crash_log(exc)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        where = f"traceback in {log}" if log else "no directory took the traceback"
        err.print(
            _one_line(
                f"error: unexpected {type(exc).__name__}"
                + (f": {first}" if first else "")
                + f" ({where}; please report it)"
            ),
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
        raise SystemExit(EXIT_INTERNAL) from None
    raise SystemExit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
