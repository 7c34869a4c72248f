"""``slungload mission``: print the default mission as TOML, ready to edit."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from slungload.cli.options import ModelOption, fail, model_error, resolve_model, select_gains
from slungload.config import default_mission, mission_to_toml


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
        fail(bad)
    m = default_mission()
    if model is not None:  # the file then flies on it, as `run --model MODEL` does
        m = m.model_copy(update={"flight": m.flight.model_copy(update={"model": model})})
    flown = resolve_model(model, m)
    m, gain_set = select_gains(m, None, gains, flown)
    about = "--gains" if gains is not None else f"what `slungload run --model {flown}` flies"
    sys.stdout.write(f"# [gains]: {gain_set}, {about}\n")
    sys.stdout.write(mission_to_toml(m))
