"""``slungload montecarlo``: the command-line shell of :mod:`slungload.study.montecarlo`."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from slungload._checks import install_hint
from slungload.cli.options import (
    EXIT_RUN_FAILED,
    AllowCodeOption,
    ModelOption,
    Terminated,
    check_out_dir,
    err,
    fail,
    grant_code,
    load_checked,
    model_error,
    out,
    select_gains,
    signalled,
)

if TYPE_CHECKING:
    from slungload.study.montecarlo import Study


#: the most runs of one study (its rows are held in memory: about 2 GB at this bound)
MAX_STUDY_RUNS = 1_000_000


def montecarlo_command(
    mission: Annotated[
        Path | None,
        typer.Option(
            "--mission",
            help="mission TOML file; its [montecarlo] table holds the distributions"
            " (default: the paper's mission and the default uncertainties)",
        ),
    ] = None,
    model: ModelOption = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="gain set: built-in name or TOML file (default as for `run`)",
        ),
    ] = None,
    n: Annotated[int, typer.Option("--n", help="number of runs (>= 1)")] = 100,
    seed: Annotated[
        int, typer.Option("--seed", help="study seed (>= 0); run i uses [seed, i]")
    ] = 0,
    jobs: Annotated[
        int | None, typer.Option("--jobs", help="worker threads (local backend; default: cores)")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="output directory")] = Path(
        "slungload-montecarlo"
    ),
    backend: Annotated[
        str, typer.Option("--backend", help="local (this machine) or dask (a running cluster)")
    ] = "local",
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786"),
    ] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip the PNG figures")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
    allow_code: AllowCodeOption = False,
) -> None:
    """Fly N runs under sampled uncertainties; write runs.csv (and runs.parquet with the
    parquet extra), summary.json, summary.md and figures/. An interrupted study resumes:
    run it again with the same --out (runs already in OUT/runs.jsonl are not flown again;
    a larger --n extends it)."""
    grant_code(allow_code)
    if bad := model_error(model):
        fail(bad)
    from slungload.config import MAX_SEED

    if not 1 <= n <= MAX_STUDY_RUNS:
        fail(
            f"--n: must be 1 .. {MAX_STUDY_RUNS:,} (got {n}): a study keeps a row per run in"
            " memory, about 2 kB each"
        )
    if not 0 <= seed <= MAX_SEED:
        fail(f"--seed: must be 0 .. {MAX_SEED} (numpy's seeds, got {seed})")
    if jobs is not None and jobs < 1:
        fail(f"--jobs: must be >= 1 (got {jobs})")
    if backend not in ("local", "dask"):
        fail(f"--backend: must be local or dask (got {backend!r})")
    if backend == "dask":
        if not scheduler:
            fail("--scheduler: the dask backend needs the scheduler's address (tcp://HOST:PORT)")
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            fail(f"--backend dask: dask.distributed is not installed ({install_hint('dask')})")
    elif scheduler:
        fail("--scheduler: only used with --backend dask")
    m, model = load_checked(mission, model, team=True)
    if m.quadrotors:
        _team_study(m, model, gains, n, seed, jobs, out_dir, backend, quiet)
        return
    m, gain_set = select_gains(m, mission, gains, model)
    check_out_dir(out_dir)
    if backend == "local":  # each worker thread holds one flight at a time
        import os

        from slungload.config import BASE_MEMORY_MB

        threads = jobs or os.cpu_count() or 1
        need = BASE_MEMORY_MB + threads * (m.memory_estimate_mb - BASE_MEMORY_MB)
        if need > m.integration.memory_budget:
            fail(
                f"--jobs: {threads} flights at a time need about {need:,.0f} MB of memory,"
                f" over integration.memory_budget = {m.integration.memory_budget:g} MB:"
                " fewer --jobs, a shorter flight, or a larger budget"
            )

    from slungload.analysis.rundir import DirectoryLock

    lock = DirectoryLock(out_dir)  # one writer per study directory
    if msg := lock.acquire():
        fail(f"--out: {msg}")
    try:
        from slungload.study.montecarlo import (
            NoWorkers,
            SchedulerUnreachable,
            Study,
            StudyInterrupted,
            StudyMismatch,
            check_study_dir,
            support_error,
        )

        if bad := support_error(m):
            fail(bad)

        study = Study(mission=m, model=model, seed=seed, gain_set=gain_set)
        try:
            check_study_dir(out_dir, study)
        except StudyMismatch as e:
            fail(str(e))

        from slungload._progress import progress_bar
        from slungload.study.montecarlo import run_study

        try:
            with progress_bar(err, "montecarlo", n, quiet=quiet, count=True) as update:
                rows, info = run_study(study, n, out_dir, jobs, backend, scheduler, update)
        except SchedulerUnreachable as e:  # raised before anything is written
            fail(str(e))
            raise  # unreachable
        except NoWorkers as e:
            err.print(f"stopped: {e}", highlight=False, markup=False, soft_wrap=True)
            raise typer.Exit(EXIT_RUN_FAILED) from None
        except (KeyboardInterrupt, Terminated, StudyInterrupted) as e:
            if (out_dir / "study.json").exists():  # the study began: it resumes
                err.print(
                    f"interrupted: finished runs are kept in {out_dir}/runs.jsonl; run the"
                    " same command again to resume",
                    highlight=False,
                )
            else:  # (stopped before the study began: nothing to resume)
                err.print("interrupted: nothing was written", highlight=False)
            code = 143 if isinstance(e, Terminated) else 130
            raise typer.Exit(signalled() or code) from None
        s = write_outputs(study, rows, info, out_dir, figures=not no_figures)
        lo, hi = s["success_rate_ci95"]
        fe = s["errors_m"]["transport_final_load_error_m"]
        p95 = "-" if fe["p95"] is None else f"{1e3 * fe['p95']:.3g} mm"
        out.print(
            f"{s['successes']}/{s['runs']} runs succeeded ({100 * s['success_rate']:.1f} %,"
            f" 95 % CI {100 * lo:.1f}..{100 * hi:.1f} %); final load error p95 {p95}; "
            f"{info['flown_now']} flown now, {info['resumed']} resumed, {info['wall_s']:.1f} s",
            highlight=False,
        )
        files = [*s["tables"], "summary.json", "summary.md", *([] if no_figures else ["figures/"])]
        out.print(f"wrote {out_dir}/ ({', '.join(files)})", highlight=False, soft_wrap=True)
        if "runs.parquet" not in s["tables"]:
            out.print(
                "runs.parquet not written: pyarrow is not installed"
                ' (pip install "slungload[parquet]")',
                highlight=False,
                markup=False,  # (else "[parquet]" reads as a style tag and vanishes)
                soft_wrap=True,
            )

    finally:
        lock.release()


def _team_study(
    m: Any,
    model: str,
    gains: str | None,
    n: int,
    seed: int,
    jobs: int | None,
    out_dir: Path,
    backend: str,
    quiet: bool,
) -> None:
    """`montecarlo` on a team's mission (:mod:`slungload.study.team`): fly the runs in
    worker processes, write runs.csv and summary.json (each atomically), report."""
    from slungload.cli.options import TEAM_GAINS
    from slungload.simulation.team_mission import team_error

    if gains is not None:
        fail(TEAM_GAINS)
    if backend != "local":
        fail("--backend: a team's study runs on this machine only (local)")
    if bad := team_error(m, model):
        fail(f"--mission: {bad}")
    check_out_dir(out_dir)
    import csv
    import io
    import os

    from slungload._progress import progress_bar
    from slungload.analysis.io import atomic_write_text, write_json
    from slungload.analysis.rundir import DirectoryLock
    from slungload.study.team import TEAM_RUN_COLUMNS, team_study

    out_dir.mkdir(parents=True, exist_ok=True)  # (checked writable above)
    lock = DirectoryLock(out_dir)
    if msg := lock.acquire():
        fail(f"--out: {msg}")
    try:
        workers = min(jobs or os.cpu_count() or 1, n)
        with progress_bar(err, "team study", n, quiet=quiet, count=True) as update:
            rows, summary = team_study(m, model, n, seed, jobs=workers, progress=update)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=TEAM_RUN_COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        atomic_write_text(out_dir / "runs.csv", buf.getvalue())
        write_json(summary, out_dir / "summary.json")
    finally:
        lock.release()
    lo, hi = summary["wilson_95"]
    out.print(
        f"{summary['successes']}/{n} runs succeeded ({100 * summary['success_rate']:.1f} %,"
        f" 95 % CI {100 * lo:.1f}..{100 * hi:.1f} %; a team of {summary['vehicles']},"
        f" {model} model, seed {seed}); wrote {out_dir}/ (runs.csv, summary.json)",
        highlight=False,
        soft_wrap=True,
    )


def write_outputs(
    study: Study,
    rows: list[dict[str, Any]],
    info: dict[str, Any],
    out_dir: Path,
    figures: bool = True,
) -> dict[str, Any]:
    """Tables, summary (JSON and Markdown) and figures of a finished study; returns the
    summary."""
    from slungload.analysis.io import atomic_write_text, write_json
    from slungload.study.montecarlo import replay, summarise, summary_markdown, write_tables

    tables = write_tables(rows, out_dir)
    s = summarise(rows, study)
    s["tables"] = [p.name for p in tables]
    steps = sum(
        (r["t_final_s"] or 0.0) / study.mission.integration.control_period
        for r in rows
        if r.get("t_final_s") is not None
    )
    s["this_call"] = dict(info)
    if info["flown_now"] and info["wall_s"] > 0:
        s["this_call"]["runs_per_s"] = info["flown_now"] / info["wall_s"]
    s["control_periods_total"] = steps
    write_json(s, out_dir / "summary.json")
    atomic_write_text(out_dir / "summary.md", summary_markdown(s))
    if figures:
        from slungload.analysis.study_figures import error_histograms, worst_paths

        fig_dir = out_dir / "figures"
        fig_dir.mkdir(exist_ok=True)
        title = f"{s['runs']} runs, {study.model} model, gains {study.gain_set}, seed {study.seed}"
        error_histograms(rows, fig_dir / "error_histograms.png", title)
        # runs that never flew to the end of a flight cannot be replayed as paths
        valid = {
            r["index"] for r in rows if r["status"] not in ("invalid sample", "controller error")
        }
        worst = [
            (i, replay(study.mission, study.model, study.seed, i))
            for i in s["worst_runs"]
            if i in valid
        ]
        worst_paths(worst, fig_dir / "worst_runs.png", f"worst runs: {title}")
    return s
