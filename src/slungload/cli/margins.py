"""``slungload margins``: loop analysis of the closed loop that flies (docs/margins.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from slungload.cli.options import (
    check_out_file,
    fail,
    fmt,
    load_checked,
    model_error,
    out,
    select_gains,
)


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
                fmt(lo["gain_margin_db"], " dB"),
                fmt(lo["phase_crossover_hz"], " Hz"),
                fmt(lo["phase_margin_deg"], " deg"),
                fmt(lo["gain_crossover_hz"], " Hz"),
                fmt(lo["delay_margin_s"], " ms", 1e3),
            )
        tables.append(t)
        p = Table(title=f"{tr['trim']}: dominant closed-loop poles (s = ln z / dt)")
        for col in ("s (1/s)", "f_n", "damping", "mode"):
            p.add_column(col, justify="right" if col != "mode" else "left")
        for pole in tr["poles"][:n_poles]:
            im = pole["s_im"]
            p.add_row(
                f"{pole['s_re']:.4g}" + (f" ± {im:.4g}j" if im > 0 else ""),
                fmt(pole["natural_frequency_hz"], " Hz"),
                f"{pole['damping_ratio']:.3f}",
                f"{pole['mode']} ({pole['mode_share']:.0%})",
            )
        tables.append(p)
    return tables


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
        fail(bad)
    m, model = load_checked(mission, model)
    m, gain_set = select_gains(m, mission, gains, model)
    if bad := margins_error(m, model):
        fail(bad)
    if json_file is not None:
        check_out_file(json_file, "--json")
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
