"""What a plant (a force model) tells the rest of the package: the :class:`Plant` record.

A plant is one module under ``models/`` holding its compiled functions (the external
forces with its attitude and actuator dynamics, and the rotor speeds and thrust for the
log) and one :class:`Plant` record of its Python side; :mod:`slungload.models.plant`
registers it (``PLANTS``, and one branch in each of its two compiled dispatchers). The
command line, the mission schema, the environments, the margins, the tuning, the
reports and the gain defaults read the names and capabilities from that registry.
docs/architecture.md shows the whole of one such addition (``first-order-motors``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Plant:
    """The Python side of a plant model.

    Attributes
    ----------
    name : str
        Its name in mission files (``[flight] model``), on the command line
        (``--model``), in the environments and the reports.
    summary : str
        One line for the help and the docs.
    parameters : callable
        ``parameters(mission) -> P``: the parameter vector (layout ``P_*``, SI units,
        length ``layout.NP``) of this plant for a mission. A plant's own constants that
        have no slot go in ``P_PLANT`` onwards (``NP_PLANT`` of them).
    n_actuator : int
        Actuator states it appends to the state after ``layout.NX`` (OS4: 12 motor
        states; 0: none).
    hover_speed : callable or None
        ``hover_speed(P) -> float``: the rotor speed (rad/s) at which it hovers, the
        speed its actuators start at. Needed if ``n_actuator > 0``.
    actuator_trim : callable or None
        ``actuator_trim(w, P) -> z``: its actuator states (``n_actuator``) at rest at the
        rotor speeds ``w`` (4,) (rad/s). Needed if ``n_actuator > 0``.
    linear_coordinates : callable or None
        ``linear_coordinates(P) -> (slots, steps)``: the state slots of its actuators that
        carry dynamics (absolute indices) and the perturbation each is scaled by in the
        loop analysis (:mod:`slungload.analysis.margins`). Default: every actuator state,
        step 1e-2.
    attitude : bool
        True if it has rotors and an attitude of its own, so that rotor commands fly it
        (held inputs, the environments, the margins); False for the paper's slow model,
        whose attitude is ideal.
    default_gains : str or None
        The gain set ``slungload run --model NAME`` flies when none is named (None: the
        paper's).
    in_reports : bool
        Whether ``slungload reproduce`` flies it.
    settings : type or None
        A pydantic model of its own settings, read from the mission's
        ``[plant.settings.NAME]`` table (None: it has none).
    n_work : int
        Floats of scratch its compiled ``forces_into`` takes (``work``).
    """

    name: str
    summary: str
    parameters: Callable[[Any], np.ndarray]
    n_actuator: int = 0
    hover_speed: Callable[[np.ndarray], float] | None = None
    actuator_trim: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    linear_coordinates: Callable[[np.ndarray], tuple[list[int], list[float]]] | None = None
    attitude: bool = True
    default_gains: str | None = None
    in_reports: bool = True
    settings: type | None = None
    n_work: int = 0

    def __post_init__(self) -> None:
        if self.n_actuator < 0:
            raise ValueError(f"{self.name}: n_actuator must be >= 0 (got {self.n_actuator})")
        if self.n_actuator and (self.hover_speed is None or self.actuator_trim is None):
            raise ValueError(
                f"{self.name}: a plant with actuators needs hover_speed and actuator_trim"
            )

    def settings_of(self, mission: Any) -> Any:
        """This plant's settings in ``mission`` (its ``[plant.settings.NAME]`` table, validated).

        Parameters
        ----------
        mission : Mission
            The mission.

        Returns
        -------
        object or None
            An instance of :attr:`settings` (its defaults where the table is silent), or
            None if the plant has no settings.
        """
        if self.settings is None:
            return None
        table: Mapping[str, Any] = mission.plant.settings.get(self.name, {})
        return self.settings.model_validate(dict(table))
