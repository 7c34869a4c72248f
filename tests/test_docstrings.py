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
    "slungload.analysis.animation.data:load_run",
    "slungload.analysis.animation.data:run_timeseries_path",
    "slungload.analysis.animation.frames:body_points",
    "slungload.analysis.animation.frames:cable_curve",
    "slungload.analysis.animation.frames:frame_count",
    "slungload.analysis.animation.frames:frame_rows",
    "slungload.analysis.animation.frames:frame_times",
    "slungload.analysis.animation.frames:scene_limits",
    "slungload.analysis.animation.plan:parse_fps",
    "slungload.analysis.animation.plan:parse_size",
    "slungload.analysis.animation.plan:parse_speed",
    "slungload.analysis.animation.plan:plan_animation",
    "slungload.analysis.animation.render:animate_run",
    "slungload.analysis.animation.render:render_animation",
    "slungload.analysis.animation.render:run_with_progress",
    "slungload.analysis.figures:error_unit",
    "slungload.analysis.figures:remove_figures",
    "slungload.analysis.figures:save_figure",
    "slungload.analysis.figures:write_figures",
    "slungload.analysis.team_figures:write_team_figure",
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
    "slungload.analysis.margins:analyse",
    "slungload.analysis.margins:analyse_gain",
    "slungload.analysis.state_feedback:motor_model_reduction",
    "slungload.analysis.state_feedback:lqr_gain",
    "slungload.analysis.state_feedback:load_outputs",
    "slungload.analysis.state_feedback:gain_on_chart",
    "slungload.analysis.robust_feedback:refine_gain",
    "slungload.analysis.margins:wind_input",
    "slungload.analysis.margins:broken_loop",
    "slungload.analysis.margins:closed_loop_poles",
    "slungload.analysis.margins:jacobian",
    "slungload.analysis.margins:linearise",
    "slungload.analysis.margins:loop_margins",
    "slungload.analysis.margins:margins_error",
    "slungload.analysis.margins:mission_margins",
    "slungload.analysis.margins:sampled_loop",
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
    "slungload.analysis.report.checks:condition_findings",
    "slungload.analysis.report.checks:fmt",
    "slungload.analysis.report.checks:mm_text",
    "slungload.analysis.report.checks:paper_checks",
    "slungload.analysis.report.checks:reproduction_block",
    "slungload.analysis.report.fly:reproduce",
    "slungload.analysis.report.markdown:machine_line",
    "slungload.analysis.report.markdown:report_markdown",
    "slungload.analysis.report.runs:default_runs",
    "slungload.analysis.report.runs:parse_run",
    "slungload.analysis.report.runs:resolve_runs",
    "slungload.analysis.rundir:foreign_entries",
    "slungload.analysis.rundir:lock_path",
    "slungload.analysis.study_figures:error_histograms",
    "slungload.analysis.study_figures:histogram_bins",
    "slungload.analysis.study_figures:worst_paths",
    "slungload.analysis.view3d:build_figure",
    "slungload.analysis.view3d:path_data",
    "slungload.analysis.view3d:write_flight_html",
    "slungload.config.errors:fmt_num",
    "slungload.config.errors:fmt_value",
    "slungload.config.errors:format_validation_error",
    "slungload.config.errors:one_line",
    "slungload.config.schema:default_mission",
    "slungload.config.schema:load_start_error",
    "slungload.config.schema:mission_from_dict",
    "slungload.config.schema:motor_aware_settings",
    "slungload.config.schema:plausibility_warnings",
    "slungload.config.schema:team_mission",
    "slungload.config.toml:gains_to_toml",
    "slungload.config.toml:load_gains",
    "slungload.config.toml:load_mission",
    "slungload.config.toml:mission_to_toml",
    "slungload.config.toml:read_toml_file",
    "slungload.config:default_mission",
    "slungload.config:load_mission",
    "slungload.controllers.compiled:controller_spec",
    "slungload.controllers.conditions:eq28_cable_direction",
    "slungload.controllers.conditions:eq41_attitude",
    "slungload.controllers.conditions:eq51_load",
    "slungload.controllers.conditions:eq51_margin",
    "slungload.controllers.registry:code_allowed",
    "slungload.controllers.registry:consent_error",
    "slungload.controllers.registry:make_controller",
    "slungload.controllers.registry:registered_controllers",
    "slungload.controllers.team:formation_directions",
    "slungload.controllers.team:formation_tensions",
    "slungload.controllers.team:tension_distribution",
    "slungload.disturbances.wind:dryden_gusts",
    "slungload.disturbances.wind:dryden_parameters",
    "slungload.disturbances.wind:wind_series",
    "slungload.envs.pickup:info_dict",
    "slungload.gainsets:gain_set_names",
    "slungload.gainsets:load_gain_set",
    "slungload.gainsets:with_gains",
    "slungload.models.design:physical_parameters",
    "slungload.models.first_order_motors:actuator_trim",
    "slungload.models.first_order_motors:hover_speed",
    "slungload.models.first_order_motors:parameters",
    "slungload.models.os4:os4_actuator_trim",
    "slungload.models.os4:os4_hover_speed",
    "slungload.models.os4:os4_linear_coordinates",
    "slungload.models.os4:os4_parameters",
    "slungload.models.plant:plant_spec",
    "slungload.models.team_vehicles:rotor_fault",
    "slungload.models.team_vehicles:attitudes",
    "slungload.models.team_vehicles:os4_inputs",
    "slungload.study.team:fly_team_run",
    "slungload.study.team:team_draw",
    "slungload.study.team:team_plant",
    "slungload.study.team:team_study",
    "slungload.study.team:team_summary",
    "slungload.models.team_contact:cable_directions",
    "slungload.models.team_contact:constraint_rows",
    "slungload.models.team_contact:project_constraints",
    "slungload.models.team_contact:team_accelerations",
    "slungload.models.team_contact:team_impulse",
    "slungload.simulation.team_flight:fly_setup_compiled",
    "slungload.study.team:flight_columns",
    "slungload.tuning.team:flight_score",
    "slungload.tuning.team:tune_team",
    "slungload.simulation.team_kernel:team_context",
    "slungload.simulation.team_reference:flight_context",
    "slungload.simulation.batch:fly_batch",
    "slungload.simulation.kernel:mission_arrays",
    "slungload.simulation.kernel:python_context",
    "slungload.simulation.kernel:simulate",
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
    "slungload.simulation.packing:plant_parameters",
    "slungload.simulation.packing:settings_vector",
    "slungload.simulation.packing:wind_array",
    "slungload.simulation.reference:fly_reference",
    "slungload.simulation.stepper:command_to_input",
    "slungload.simulation.stepper:controller_label",
    "slungload.simulation.stepper:fly_with",
    "slungload.simulation.stepper:held_input_error",
    "slungload.simulation.stepper:observation",
    "slungload.simulation.team_mission:fly_team",
    "slungload.simulation.team_mission:formation_points",
    "slungload.simulation.team_mission:team_error",
    "slungload.simulation.team_mission:team_metrics",
    "slungload.simulation.team_mission:team_setup",
    "slungload.simulation.team_mission:team_timeseries",
    "slungload.simulation.team_mission:team_wind",
    "slungload.simulation.team_reference:fly_team_reference",
    "slungload.simulation.team_reference:start_error",
    "slungload.simulation.team_reference:team_forces",
    "slungload.study.backends:connect",
    "slungload.study.backends:dask_backend",
    "slungload.study.backends:local_backend",
    "slungload.study.checkpoint:check_study_dir",
    "slungload.study.checkpoint:read_checkpoint",
    "slungload.study.checkpoint:run_study",
    "slungload.study.runs:replay",
    "slungload.study.runs:run_chunk",
    "slungload.study.runs:run_one",
    "slungload.study.runs:sampled_missions",
    "slungload.study.runs:succeeded",
    "slungload.study.runs:support_error",
    "slungload.study.summary:parquet_available",
    "slungload.study.summary:summarise",
    "slungload.study.summary:summary_markdown",
    "slungload.study.summary:wilson_interval",
    "slungload.study.summary:write_tables",
    "slungload.study.uncertainties:run_missions",
    "slungload.study.uncertainties:sample_inputs",
    "slungload.trajectories:derivative_cost",
    "slungload.tuning.gainfile:gain_file_header",
    "slungload.tuning.gainfile:millimetres",
    "slungload.tuning.gainfile:repeat_command",
    "slungload.tuning.gainfile:write_gain_file",
    "slungload.tuning.objective:bound_excess",
    "slungload.tuning.objective:fail_penalty",
    "slungload.tuning.objective:margin_cost",
    "slungload.tuning.objective:margin_shortfall",
    "slungload.tuning.objective:objective",
    "slungload.tuning.objective:paper_bounds",
    "slungload.tuning.objective:robust_objective",
    "slungload.tuning.search:tune",
    "slungload.tuning.state_feedback:loop_mission",
    "slungload.tuning.state_feedback:refine_state_feedback",
    "slungload.tuning.state_feedback:state_feedback_cases",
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


def test_every_public_python_function_is_in_the_checked_list() -> None:
    """A public plain-Python function added anywhere but the command line (whose
    commands document themselves in --help) must join :data:`API`, and so be documented
    in numpydoc form; compiled functions (numba dispatchers) document their equations in
    prose and are not plain functions."""
    import pkgutil

    import slungload

    found = set()
    for mod in pkgutil.walk_packages(slungload.__path__, "slungload."):
        parts = mod.name.split(".")[1:]
        if parts[0] == "cli" or any(p.startswith("_") for p in parts):
            continue
        module = importlib.import_module(mod.name)
        for name, value in vars(module).items():
            if name.startswith("_") or not inspect.isfunction(value):
                continue
            if value.__module__ == mod.name:
                found.add(f"{mod.name}:{name}")
    assert len(found) > 100  # (the walk found the package's modules)
    assert found - set(API) == set(), sorted(found - set(API))
