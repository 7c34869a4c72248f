"""What a compiled controller tells the rest of the package: the
:class:`CompiledController` record (registered in :mod:`slungload.controllers.compiled`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from slungload.models.layout import G_OWN, N_OWN, N_XC, XC


@dataclass(frozen=True)
class OwnGain:
    """A gain a compiled controller reads beyond ``[gains]``: set in the mission's
    ``[controller] options``, checked against its range before any flight, and packed into
    the gain vector's slot ``G_OWN + i`` (``i``: its position in the record's ``gains``;
    :meth:`CompiledController.slot`).

    Attributes
    ----------
    name : str
        Its key in ``[controller] options``.
    unit : str
        Its unit (for the error messages and the docs).
    description : str
        What it does, in one line.
    default : float
        Its value when the mission leaves it out (an off value keeps the controller's
        behaviour without it).
    low, high : float
        The accepted range, both ends included.
    """

    name: str
    unit: str
    description: str
    default: float
    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise ValueError(f"OwnGain {self.name}: low <= high, both finite")
        if not self.low <= self.default <= self.high:
            raise ValueError(f"OwnGain {self.name}: default outside [{self.low}, {self.high}]")

    def error(self, value: float) -> str | None:
        """Why ``value`` is refused (one line, naming the range and unit), or None.

        Parameters
        ----------
        value : float
            The value the mission gives.

        Returns
        -------
        str or None
            The reason, or None if it is accepted.
        """
        if math.isfinite(value) and self.low <= value <= self.high:
            return None
        return f"must be in [{self.low:g}, {self.high:g}] {self.unit} (got {value!r})"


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
    gains : tuple of OwnGain
        The gains it reads beyond ``[gains]``, from ``[controller] options`` (at most
        ``N_OWN``); empty: it takes no options.
    states : tuple of str
        The names (with units) of its own states, which the kernel integrates in the
        slots ``XC ..`` (at most ``N_XC``; layout) from the rates its
        ``own_state_rates_into`` gives (dispatched in ``controllers/compiled.py``); they start
        at zero. Empty: it has none (and the slots keep the motor-aware controller's).
    states_gain : str or None
        The own gain whose value 0 switches its states off (then nothing reads them and
        their rates are zero, so the loop analysis may leave them out); None: they are
        always on.
    """

    name: str
    summary: str
    paper_conditions: bool = True
    selectable: bool = True
    gains: tuple[OwnGain, ...] = ()
    states: tuple[str, ...] = ()
    states_gain: str | None = None

    def __post_init__(self) -> None:
        if self.states_gain is not None and self.states_gain not in [g.name for g in self.gains]:
            raise ValueError(f"{self.name}: states_gain {self.states_gain!r} is not an own gain")
        if len(self.states) > N_XC:
            raise ValueError(f"{self.name}: at most {N_XC} own states (got {len(self.states)})")
        if len(self.gains) > N_OWN:
            raise ValueError(f"{self.name}: at most {N_OWN} own gains (got {len(self.gains)})")
        names = [g.name for g in self.gains]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: own gains' names must differ ({names})")

    def slot(self, name: str) -> int:
        """The gain vector's slot of own gain ``name`` (``G_OWN`` + its position).

        Parameters
        ----------
        name : str
            The own gain's name.

        Returns
        -------
        int
            Its slot in ``Gn``.
        """
        for i, g in enumerate(self.gains):
            if g.name == name:
                return G_OWN + i
        raise KeyError(f"{self.name} has no own gain {name!r}")

    def state_slot(self, name: str) -> int:
        """The state vector's slot of own state ``name`` (``XC`` + its position).

        Parameters
        ----------
        name : str
            The own state's name, as in ``states``.

        Returns
        -------
        int
            Its slot in ``x``.
        """
        if name not in self.states:
            raise KeyError(f"{self.name} has no own state {name!r}")
        return XC + self.states.index(name)

    def states_on(self, options: dict[str, float]) -> bool:
        """Whether its own states are on with the mission's ``options``.

        Parameters
        ----------
        options : dict of str to float
            The mission's ``[controller] options``.

        Returns
        -------
        bool
            False if it has no states, or its ``states_gain`` is 0.
        """
        if not self.states:
            return False
        if self.states_gain is None:
            return True
        return self.own_gains(options)[self.slot(self.states_gain) - G_OWN] != 0.0

    def options_error(self, options: dict[str, float]) -> tuple[str, str] | None:
        """The first of ``options`` this controller refuses, as ``(key, reason)``, or None.

        Parameters
        ----------
        options : dict of str to float
            The mission's ``[controller] options``.

        Returns
        -------
        tuple of (str, str) or None
            The option's key (``""`` when the controller takes none) and one line why.
        """
        if options and not self.gains:
            return "", f"the {self.name} controller takes its gains from [gains], not options"
        known = {g.name: g for g in self.gains}
        for key, value in options.items():
            if key not in known:
                return key, f"not a gain of {self.name} (accepted: {', '.join(known)})"
            if msg := known[key].error(value):
                return key, msg
        return None

    def own_gains(self, options: dict[str, float]) -> list[float]:
        """The own gains' values in slot order: ``options``' or the defaults.

        Parameters
        ----------
        options : dict of str to float
            The mission's ``[controller] options`` (checked by :meth:`options_error`).

        Returns
        -------
        list of float
            One value per own gain.
        """
        return [float(options.get(g.name, g.default)) for g in self.gains]
