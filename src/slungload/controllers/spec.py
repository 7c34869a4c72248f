"""What a compiled controller tells the rest of the package: the
:class:`CompiledController` record (registered in :mod:`slungload.controllers.compiled`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CompiledController:
    """A compiled controller's record.

    Attributes
    ----------
    name : str
        Its name in ``[controller] name`` (and in the metrics' ``controller``).
    summary : str
        One line for the docs.
    paper_conditions : bool
        Whether the paper's sufficient conditions (eqs. 28, 41, 51) are about its laws,
        so that the metrics report them.
    selectable : bool
        Whether a mission may name it (the thrust cut is ``fly(controller="cut")``'s).
    """

    name: str
    summary: str
    paper_conditions: bool = True
    selectable: bool = True
