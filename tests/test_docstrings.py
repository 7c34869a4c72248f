"""The public Python API documents its parameters and returns in numpydoc sections, and
the sections match the signatures (a parameter added, renamed or removed without its
documentation fails here), as python-control checks its own.

The scope is :data:`API`, the functions a user of the package calls (docs/, README);
the compiled core's functions document their equations and units in prose instead.
"""

from __future__ import annotations

import importlib
import inspect

import pytest

docscrape = pytest.importorskip("numpydoc.docscrape")

API = (
    "slungload.simulation.mission:fly",
    "slungload.config:default_mission",
    "slungload.config:load_mission",
    "slungload.simulation.batch:fly_batch",
    "slungload.simulation.stepper:fly_with",
    "slungload.simulation.reference:fly_reference",
    "slungload.analysis.margins:mission_margins",
    "slungload.analysis.margins:linearise",
    "slungload.study.montecarlo:run_study",
    "slungload.study.montecarlo:summarise",
    "slungload.study.montecarlo:replay",
    "slungload.study.uncertainties:sample_inputs",
    "slungload.study.uncertainties:run_missions",
    "slungload.gainsets:load_gain_set",
    "slungload.gainsets:with_gains",
    "slungload.disturbances.wind:wind_series",
)


def _function(spec: str):
    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def _documented(section: list) -> set[str]:
    names: set[str] = set()
    for p in section:
        names |= {n.strip() for n in p.name.split(",") if n.strip()}
    return names


@pytest.mark.parametrize("spec", API)
def test_public_function_has_numpydoc_sections_matching_its_signature(spec: str) -> None:
    f = _function(spec)
    doc = docscrape.NumpyDocString(inspect.getdoc(f) or "")
    assert doc["Summary"], f"{spec}: no summary line"
    sig = inspect.signature(f)
    want = set()
    for p in sig.parameters.values():
        if p.kind is p.VAR_POSITIONAL:
            want.add("*" + p.name)
        elif p.kind is p.VAR_KEYWORD:
            want.add("**" + p.name)
        else:
            want.add(p.name)
    got = _documented(doc["Parameters"])
    assert got == want, f"{spec}: Parameters documents {sorted(got)}, signature has {sorted(want)}"
    for p in doc["Parameters"]:
        assert p.type and p.desc, f"{spec}: parameter {p.name} needs a type and a description"
    if sig.return_annotation not in (None, "None"):
        assert doc["Returns"], f"{spec}: no Returns section"


def test_the_check_fails_on_an_undocumented_parameter() -> None:
    def f(a: int, b: int = 0) -> int:
        """Add.

        Parameters
        ----------
        a : int
            First.

        Returns
        -------
        int
            The sum.
        """
        return a + b

    doc = docscrape.NumpyDocString(inspect.getdoc(f))
    assert _documented(doc["Parameters"]) == {"a"} != set(inspect.signature(f).parameters)
