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
    "slungload.analysis.io:atomic_output",
    "slungload.analysis.io:atomic_write_bytes",
    "slungload.analysis.io:atomic_write_text",
    "slungload.analysis.io:out_dir_error",
    "slungload.analysis.io:out_file_error",
    "slungload.analysis.io:prepare_output_dir",
    "slungload.analysis.io:read_timeseries_csv",
    "slungload.analysis.io:to_jsonable",
    "slungload.analysis.io:write_json",
    "slungload.analysis.io:write_timeseries_csv",
    "slungload.analysis.margins:linearise",
    "slungload.analysis.margins:mission_margins",
    "slungload.analysis.metrics:compute_metrics",
    "slungload.analysis.metrics:figure_hover_speeds",
    "slungload.analysis.metrics:flight_warnings",
    "slungload.analysis.metrics:pickup",
    "slungload.analysis.metrics:reference_alpha",
    "slungload.analysis.metrics:residual_oscillation",
    "slungload.analysis.metrics:settling_time",
    "slungload.analysis.metrics:short_status",
    "slungload.analysis.metrics:steady_window",
    "slungload.analysis.metrics:time_at_limit",
    "slungload.analysis.metrics:tracking_errors",
    "slungload.config:default_mission",
    "slungload.config:load_mission",
    "slungload.config.errors:fmt_num",
    "slungload.config.errors:fmt_value",
    "slungload.config.errors:format_validation_error",
    "slungload.config.errors:one_line",
    "slungload.config.schema:load_start_error",
    "slungload.config.schema:mission_from_dict",
    "slungload.config.schema:motor_aware_settings",
    "slungload.config.schema:plausibility_warnings",
    "slungload.config.toml:gains_to_toml",
    "slungload.config.toml:load_gains",
    "slungload.config.toml:mission_to_toml",
    "slungload.config.toml:read_toml_file",
    "slungload.disturbances.wind:wind_series",
    "slungload.gainsets:gain_set_names",
    "slungload.gainsets:load_gain_set",
    "slungload.gainsets:with_gains",
    "slungload.simulation.batch:fly_batch",
    "slungload.simulation.mission:build_result",
    "slungload.simulation.mission:check_progress",
    "slungload.simulation.mission:flight_error",
    "slungload.simulation.mission:fly",
    "slungload.simulation.mission:kernel_args",
    "slungload.simulation.mission:log_capacity",
    "slungload.simulation.mission:new_log",
    "slungload.simulation.mission:pack",
    "slungload.simulation.mission:pull_end_height",
    "slungload.simulation.mission:pull_path",
    "slungload.simulation.mission:require_mission",
    "slungload.simulation.mission:set_initial_state",
    "slungload.simulation.mission:stop_flights",
    "slungload.simulation.packing:gain_vector",
    "slungload.simulation.packing:initial_state",
    "slungload.simulation.packing:mission_vector",
    "slungload.simulation.packing:os4_parameters",
    "slungload.simulation.packing:physical_parameters",
    "slungload.simulation.packing:plant_parameters",
    "slungload.simulation.packing:settings_vector",
    "slungload.simulation.packing:wind_array",
    "slungload.simulation.reference:fly_reference",
    "slungload.simulation.stepper:fly_with",
    "slungload.study.montecarlo:check_study_dir",
    "slungload.study.montecarlo:connect",
    "slungload.study.montecarlo:dask_backend",
    "slungload.study.montecarlo:local_backend",
    "slungload.study.montecarlo:parquet_available",
    "slungload.study.montecarlo:read_checkpoint",
    "slungload.study.montecarlo:replay",
    "slungload.study.montecarlo:run_chunk",
    "slungload.study.montecarlo:run_one",
    "slungload.study.montecarlo:run_study",
    "slungload.study.montecarlo:sampled_missions",
    "slungload.study.montecarlo:succeeded",
    "slungload.study.montecarlo:summarise",
    "slungload.study.montecarlo:summary_markdown",
    "slungload.study.montecarlo:support_error",
    "slungload.study.montecarlo:wilson_interval",
    "slungload.study.montecarlo:write_tables",
    "slungload.study.uncertainties:run_missions",
    "slungload.study.uncertainties:sample_inputs",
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
