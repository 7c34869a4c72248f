"""``slungload reproduce``: fly the paper's reproduction runs and write the report
(:mod:`slungload.analysis.report`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from slungload.analysis.report import default_runs, parse_run, reproduce, resolve_runs
from slungload.cli.options import check_out_dir, err, fail
from slungload.config import MissionError


def reproduce_command(
    mission: Annotated[
        Path | None,
        typer.Option("--mission", help="mission TOML file (default: the paper's)"),
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="output directory")] = Path(
        "slungload-reproduction"
    ),
    run: Annotated[
        list[str] | None,
        typer.Option(
            "--run",
            metavar="MODEL:GAINS",
            help="MODEL:GAINS to fly (repeatable; GAINS is a built-in set, a TOML file or "
            "'mission'); default: the design and OS4 models, each with 'paper' and the"
            " tuned sets shipped for it (the slow model only when named)",
        ),
    ] = None,
    csv: Annotated[
        bool, typer.Option("--csv", help="also write each run's timeseries.csv (large)")
    ] = False,
) -> None:
    """Fly the paper's mission on each model and gain set; write report.md comparing
    every measured figure with the paper's."""
    from slungload.cli.options import read_mission

    try:
        m = read_mission(mission)
    except MissionError as e:
        fail(str(e))
        raise
    try:
        pairs = [parse_run(r) for r in run] if run else default_runs(m)
        specs = resolve_runs(m, pairs)
    except MissionError as e:
        fail(str(e))
        raise
    from slungload.simulation.mission import flight_error

    for s in specs:  # what each run's flight needs, before any is flown
        if msg := flight_error(m, s.model, start=False):
            fail(f"--run {s.model}:{s.gain_spec}: {msg}")
    # each run writes OUT/<run>/ and its figures/: all must be directories or absent
    check_out_dir(out_dir, [f"{s.name}/figures" for s in specs] + [s.name for s in specs])

    t0 = time.perf_counter()
    from slungload._progress import progress_bar

    with progress_bar(err, "", 1.0, detail="{task.fields[detail_text]}", detail_text="") as update:
        show = None
        if update is not None:

            def show(i: int, n: int, name: str, stage: str, t: float, te: float) -> None:
                frac = min(t / te, 1.0) if te > 0 else 0.0
                text = f"t = {t:.1f} / {te:.1f} s" if stage == "flying" else stage
                update(frac, description=f"run {i + 1}/{n} {name}", detail_text=text)

        rep = reproduce(m, pairs, out_dir, progress=show, write_csv=csv)
    runs = ", ".join(f"{r.name} {r.status}" for r in rep.runs)
    Console().print(
        f"wrote {rep.report_path} ({len(rep.runs)} run{'' if len(rep.runs) == 1 else 's'}:"
        f" {runs}; "
        f"{len(rep.findings)} findings; {time.perf_counter() - t0:.1f} s)",
        markup=False,
        highlight=False,
        soft_wrap=True,
    )
