"""The runs of a reproduction: what the paper states (:data:`PAPER`), the records of a
run and of the report, and the (model, gain set) pairs a report flies."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slungload import gainsets
from slungload.config import Gains, Mission, MissionError

#: What the paper states (Sec. 5) and how its qualitative remarks are judged.
PAPER: dict[str, float] = {
    # bounds (Sec. 5.3, 5.4)
    "pull_quad_error_m": 0.04,  # "tracking error is less than 4cm"
    "transport_load_error_m": 0.25,  # "tracking error is less than 25cm"
    # "the cable is taut about one second before t = 8 s" (Sec. 5.3): lead in [0.5, 1.5] s
    "taut_lead_s": 1.0,
    "taut_lead_tolerance_s": 0.5,
    "paper_pull_end_s": 8.0,
    # "final steady state error in z-direction is not zero" (Fig. 7): visible = >= 1 mm
    "visible_z_error_m": 1e-3,
    # "rotor speeds only a bit higher than hovering speeds" (Figs. 6, 10): <= 1.2 x hover
    "rotor_over_hover": 1.2,
    # "psi_L and psi_R are close to zero during the mission" (Figs. 8, 9): <= 0.1
    "psi_close_to_zero": 0.1,
}


MISSION_GAINS = "mission"


@dataclass(frozen=True)
class RunSpec:
    """One validated run: ``name`` is the directory (``<model>-<gain set>``)."""

    model: str
    gain_spec: str
    gain_set: str
    name: str
    gains: Gains


@dataclass(frozen=True)
class Check:
    """One comparison with the paper; ``meets`` is None when it is not judged (a remark
    about the end of a mission the run did not complete)."""

    key: str
    quantity: str
    paper: str
    measured: str
    meets: bool | None
    finding: str | None  # the sentence for "do not reproduce" when not met


@dataclass
class RunRecord:
    """What one run produced."""

    name: str
    model: str
    gain_set: str
    gain_spec: str
    directory: Path
    status: str  # short: ok, diverged, chattering, ..., error
    metrics: dict[str, Any]
    figures: list[Path]
    timeseries: Path | None
    wall_time_s: float
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@dataclass
class ReproductionReport:
    """The outcome of :func:`reproduce`."""

    out_dir: Path
    report_path: Path
    summary_path: Path
    mission: Mission
    runs: list[RunRecord]
    findings: list[str]  # the sentences of "Where the published results do not reproduce"

    @property
    def all_reproduced(self) -> bool:
        return not self.findings


def _models(reports_only: bool = False) -> list[str]:
    """The registered plants (only those the report flies by default, ``Plant.in_reports``)."""
    from slungload.models.plant import PLANTS

    return [p.name for p in PLANTS if p.in_reports or not reports_only]


def default_runs(mission: Mission | None = None) -> list[tuple[str, str]]:
    """Every model of the reports (not "slow"), each with "paper" and its tuned set(s).

    A tuned set of model ``M`` is ``gainsets.DEFAULT_FOR_MODEL[M]`` (if not "paper") and
    any built-in name ``M-...-tuned``.  If ``mission`` carries gains other than the
    paper's, each model also flies them (gain spec ``"mission"``).

    Parameters
    ----------
    mission : Mission or None, optional
        The mission whose gains are checked. Default: None (no ``"mission"`` runs).

    Returns
    -------
    list of tuple of (str, str)
        The runs ``(model, gain spec)``, model by model.
    """
    runs: list[tuple[str, str]] = []
    for model in _models(reports_only=True):
        specs = ["paper"]
        dflt = gainsets.DEFAULT_FOR_MODEL.get(model)
        if dflt and dflt in gainsets.BUILTIN and dflt not in specs:
            specs.append(dflt)
        for name in sorted(gainsets.BUILTIN):
            if name.startswith(f"{model}-") and name.endswith("-tuned") and name not in specs:
                specs.append(name)
        if mission is not None and mission.gains != Gains():
            specs.append(MISSION_GAINS)
        runs.extend((model, s) for s in specs)
    return runs


def parse_run(text: str) -> tuple[str, str]:
    """``"MODEL:GAINS"`` -> ``(model, gains)``; MissionError naming ``--run`` if malformed.

    Parameters
    ----------
    text : str
        The ``--run`` value, ``"MODEL:GAINS"``.

    Returns
    -------
    tuple of (str, str)
        The model and the gain spec, stripped.

    Raises
    ------
    MissionError
        Naming ``--run``, if ``text`` has no ``:`` or an empty part.
    """
    model, sep, spec = text.partition(":")
    if not sep or not model.strip() or not spec.strip():
        raise MissionError(f"--run: must be MODEL:GAINS, e.g. design:paper (got {text!r})")
    return model.strip(), spec.strip()


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._") or "gains"


def resolve_runs(mission: Mission, runs: Sequence[tuple[str, str]]) -> list[RunSpec]:
    """Validate every (model, gain spec) and load the gains.

    Nothing is flown or written.

    Parameters
    ----------
    mission : Mission
        The mission the gains are checked against.
    runs : sequence of tuple of (str, str)
        The runs ``(model, gain spec)``.

    Returns
    -------
    list of RunSpec
        The validated runs with their gains and unique directory names
        (``<model>-<gain set>``).

    Raises
    ------
    MissionError
        One line naming ``--run``, on the first bad one (or if ``runs`` is empty).
    """
    if not runs:
        raise MissionError("--run: no runs given")
    models = _models()
    out: list[RunSpec] = []
    used: set[str] = set()
    for model, spec in runs:
        tag = f"--run {model}:{spec}"
        if model not in models:
            raise MissionError(f"{tag}: unknown model {model!r} (models: {', '.join(models)})")
        if spec == MISSION_GAINS:
            gains, label = mission.gains, MISSION_GAINS
        elif spec in gainsets.BUILTIN or spec in gainsets.RENAMED:
            try:
                gains = gainsets.load_gain_set(spec)
            except MissionError as e:
                raise MissionError(f"{tag}: {e}") from None
            label = spec
        else:
            p = Path(spec)
            if not p.is_file():
                raise MissionError(
                    f"{tag}: unknown gain set {spec!r} (built-in: "
                    f"{', '.join(gainsets.gain_set_names())}, {MISSION_GAINS}; or a TOML file "
                    "with a [gains] table)"
                )
            try:
                gains = gainsets.load_gain_set(spec)
            except MissionError as e:
                raise MissionError(f"{tag}: {e}") from None
            label = p.stem
        try:
            gainsets.with_gains(mission, gains)
        except MissionError as e:
            raise MissionError(f"{tag}: {e}") from None
        name = base = f"{_safe(model)}-{_safe(label)}"
        k = 2
        while name in used:
            name = f"{base}-{k}"
            k += 1
        used.add(name)
        out.append(RunSpec(model, spec, label, name, gains))
    return out
