"""Command-line options that several commands share: one declaration, one check."""

from __future__ import annotations

from typing import Annotated

import typer

from slungload.simulation.packing import MODEL_IDS

#: the plant models of ``--model``: those the compiled core knows
MODELS = tuple(MODEL_IDS)

ModelOption = Annotated[
    str,
    typer.Option(
        "--model",
        help="plant model: os4 (the evaluation model), design or slow (ideal attitude)",
    ),
]


def model_error(model: str) -> str | None:
    """The one-line message for a ``--model`` not in :data:`MODELS`, else None."""
    if model in MODELS:
        return None
    return f"--model: must be one of {', '.join(MODELS)} (got {model!r})"
