"""``slungload mission``: print the default mission as TOML, ready to edit."""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from slungload.cli.options import (
    TEAM_GAINS,
    ModelOption,
    fail,
    model_error,
    resolve_model,
    select_gains,
)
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
    team: Annotated[
        int | None,
        typer.Option(
            "--team",
            min=1,
            max=6,
            help="print issue 20's team mission with N quadrotors instead (docs/team.md;"
            " the design model unless --model slow or os4; on os4 with the os4-motor-aware"
            " set's attitude and motor gains)",
        ),
    ] = None,
) -> None:
    """Print the full default mission (the paper's) as TOML, ready to edit, with the
    gains `slungload run --model MODEL` flies, so that the file unedited flies as the
    plain command does; with --team N, issue 20's mission for N quadrotors."""
    if bad := model_error(model):
        fail(bad)
    if team is not None:
        from slungload.config import MissionError, team_mission

        if gains is not None:
            fail(TEAM_GAINS)
        try:
            m = team_mission(team, model or "design")
        except MissionError as e:
            fail(str(e))
        sys.stdout.write(f"# issue 20's mission for a team of {team} (docs/team.md)\n")
        sys.stdout.write(mission_to_toml(m))
        return
    m = default_mission()
    if model is not None:  # the file then flies on it, as `run --model MODEL` does
        m = m.model_copy(update={"flight": m.flight.model_copy(update={"model": model})})
    flown = resolve_model(model, m)
    m, gain_set = select_gains(m, None, gains, flown)
    about = "--gains" if gains is not None else f"what `slungload run --model {flown}` flies"
    sys.stdout.write(f"# [gains]: {gain_set}, {about}\n")
    sys.stdout.write(mission_to_toml(m))
