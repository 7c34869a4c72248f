"""``slungload reproduce``: the report is computed from the runs, never written by hand.

Flights are few: one module-scoped reproduction of the paper's mission with two runs
(design model with the published gains; design model with a gain file whose transport
k_p = 1e6 makes the transport phase blow up), one more run of an edited mission, and
one run through the command line.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from slungload import default_mission
from slungload.analysis.figures import FIGURE_FILES
from slungload.analysis.report import (
    PAPER,
    default_runs,
    paper_checks,
    reproduce,
)
from slungload.cli.reproduce import reproduce_command
from slungload.config import MissionError

DIVERGING_GAINS = "[gains.transport]\nk_p = 1e6\n"
DNR = "## Where the published results do not reproduce"


def _app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:  # a group, so that "reproduce" is a subcommand as in the CLI
        pass

    app.command("reproduce")(reproduce_command)
    return app


def invoke(*args: str):
    return CliRunner().invoke(_app(), ["reproduce", *args])


def nonblank(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def section(md: str, heading: str) -> str:
    """The text of the section starting with ``heading`` up to the next ``## ``."""
    start = md.index(heading + "\n")
    rest = md[start + len(heading) + 1 :]
    end = rest.find("\n## ")
    return rest if end < 0 else rest[:end]


def table_cell(md_section: str, row_label: str, column: int) -> str:
    """Cell ``column`` (0 = the label) of the table row whose first cell is ``row_label``."""
    for line in md_section.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if cells and cells[0] == row_label:
            return cells[column]
    raise AssertionError(f"no row {row_label!r}")


def first_mm(cell: str) -> float:
    m = re.search(r"(-?[0-9.]+(?:e[+-]?[0-9]+)?) mm", cell)
    assert m, cell
    return float(m.group(1)) / 1e3


def close(printed: float, exact: float) -> bool:
    """``printed`` is ``exact`` rounded to 4 significant digits."""
    return abs(printed - exact) <= 6e-4 * abs(exact) + 1e-300


@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    root = tmp_path_factory.mktemp("repro")
    gfile = root / "wild.toml"
    gfile.write_text(DIVERGING_GAINS, encoding="utf-8")
    out = root / "out"
    calls: list[tuple] = []
    rep = reproduce(
        default_mission(),
        [("design", "paper"), ("design", str(gfile))],
        out,
        progress=lambda *a: calls.append(a),
    )
    return rep, out, (out / "report.md").read_text(encoding="utf-8"), calls


def run_metrics(out: Path, name: str) -> dict:
    return json.loads((out / name / "metrics.json").read_text(encoding="utf-8"))


# ----------------------------------------------------------------------- the report


def test_layout_and_runs(repro):
    rep, out, md, calls = repro
    assert [r.name for r in rep.runs] == ["design-paper", "design-wild"]
    assert rep.report_path == out / "report.md"
    for name in ("design-paper", "design-wild"):
        assert (out / name / "metrics.json").is_file()
        assert (out / name / "mission.toml").is_file()
        assert not (out / name / "timeseries.csv").exists()  # CSV is opt-in
        assert f"## Run {name}" in md
    for heading in ("## Mission", "## Comparison across runs", DNR):
        assert heading in md
    assert "slungload version: " in md and "machine: " in md and "date: " in md
    # progress reached every run and ended each with "done"
    assert {c[2] for c in calls} == {"design-paper", "design-wild"}
    assert [c[2] for c in calls if c[3] == "done"] == ["design-paper", "design-wild"]


def test_summary_json_holds_every_runs_metrics(repro):
    rep, out, _, _ = repro
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert [r["run"] for r in s["runs"]] == ["design-paper", "design-wild"]
    for r in s["runs"]:
        assert r["metrics"] == run_metrics(out, r["run"])
    assert s["findings"] == rep.findings


def test_printed_errors_equal_metrics_json(repro):
    _, out, md, _ = repro
    for name in ("design-paper", "design-wild"):
        m = run_metrics(out, name)
        sec = section(md, f"## Run {name}")
        pull = first_mm(table_cell(sec, "pull: max quadrotor tracking error", 2))
        load = first_mm(table_cell(sec, "transport: max load tracking error", 2))
        assert close(pull, m["pull"]["max_quad_error_m"]), (name, pull)
        assert close(load, m["transport"]["max_load_error_m"]), (name, load)
        # and the comparison table, in mm
        comp = section(md, "## Comparison across runs")
        row = next(ln for ln in comp.splitlines() if ln.startswith(f"| [{name}]"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert close(float(cells[2]) / 1e3, m["pull"]["max_quad_error_m"])
        assert close(float(cells[3]) / 1e3, m["transport"]["max_load_error_m"])
        assert close(float(cells[4]) / 1e3, m["transport"]["final_load_error_m"])
        assert float(cells[5]) == pytest.approx(m["pull"]["t_taut_s"], rel=6e-4)


def test_conditions_printed_with_both_sides(repro):
    _, out, md, _ = repro
    labels = {
        "eq28": "eq. 28 (cable direction, transport)",
        "eq41_pull": "eq. 41 (attitude, pull)",
        "eq41_transport": "eq. 41 (attitude, transport)",
        "eq51": "eq. 51 (load position, transport)",
    }
    for name in ("design-paper", "design-wild"):
        c = run_metrics(out, name)["conditions"]
        sec = section(md, f"## Run {name}")
        for key, label in labels.items():
            held = table_cell(sec, label, 1)
            assert held == ("held" if c[key]["held"] else "**not held**")
            assert close(float(table_cell(sec, label, 2)), c[key]["lhs"])
            assert close(float(table_cell(sec, label, 3)), c[key]["rhs"])


def test_nine_figures_and_links_resolve(repro):
    rep, out, md, _ = repro
    paper = rep.runs[0]
    names = sorted(p.name for p in (out / "design-paper" / "figures").glob("*.png"))
    assert names == sorted(FIGURE_FILES.values())
    assert sorted(p.name for p in paper.figures) == names
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) == sum(len(r.figures) for r in rep.runs)
    for link in links:
        assert not Path(link).is_absolute()
        assert (out / link).is_file(), link
    for f in FIGURE_FILES.values():
        assert f"](design-paper/figures/{f})" in md


def test_diverging_run_reported_and_others_kept(repro):
    rep, out, md, _ = repro
    wild = rep.runs[1]
    m = run_metrics(out, "design-wild")
    assert wild.status != "ok"
    assert m["status"].startswith(wild.status)
    assert m["transport"]["max_load_error_m"] > PAPER["transport_load_error_m"]
    comp = section(md, "## Comparison across runs")
    row = next(ln for ln in comp.splitlines() if ln.startswith("| [design-wild]"))
    assert f"| {wild.status} |" in row
    ok_row = next(ln for ln in comp.splitlines() if ln.startswith("| [design-paper]"))
    assert "| ok |" in ok_row
    assert rep.runs[0].ok
    dnr = section(md, DNR)
    assert f"design-wild: the flight stopped ({wild.status})" in dnr
    # a remark about the end of a completed transport is not judged on a run that blew up
    z = next(c for c in wild.checks if c.key == "final_z_error")
    assert z.meets is None and z.finding is None
    sec = section(md, "## Run design-wild")
    assert table_cell(sec, "transport: final load error (z component; norm)", 3) == "not judged"
    assert not [s for s in dnr.splitlines() if s.startswith("- design-wild: the final z")]


def test_unmet_bound_gives_a_sentence_and_met_bound_none(repro):
    rep, out, md, _ = repro
    dnr = section(md, DNR)
    for name in ("design-paper", "design-wild"):
        m = run_metrics(out, name)
        v = m["transport"]["max_load_error_m"]
        said = [s for s in dnr.splitlines() if s.startswith(f"- {name}: the transport-phase")]
        if v < PAPER["transport_load_error_m"]:
            assert said == []
        else:
            assert len(said) == 1
            assert close(first_mm(said[0]), v)
        said = [s for s in dnr.splitlines() if s.startswith(f"- {name}: the pull-phase")]
        assert bool(said) == (m["pull"]["max_quad_error_m"] >= PAPER["pull_quad_error_m"])
        # the cable-taut remark: judged from t_taut
        lead = m["reproduction"]["taut_lead_s"]
        said = [s for s in dnr.splitlines() if s.startswith(f"- {name}: the cable went taut")]
        assert bool(said) == (abs(lead - 1.0) > PAPER["taut_lead_tolerance_s"])
        if said:
            assert f"t = {m['pull']['t_taut_s']:.4g} s" in said[0]
    # the paper's own gains and eq. 51: a sentence iff it does not hold
    eq51 = run_metrics(out, "design-paper")["conditions"]["eq51"]
    said = [s for s in dnr.splitlines() if "design-paper: with the paper's published gains" in s]
    assert bool([s for s in said if "eq. 51" in s]) == (not eq51["held"])
    assert rep.findings == [s[2:] for s in dnr.splitlines() if s.startswith("- ")]


def test_checks_follow_the_numbers(repro):
    """Push one number of real metrics past a bound: the check and its sentence follow."""
    _, out, _, _ = repro
    base = run_metrics(out, "design-paper")
    m = copy.deepcopy(base)
    m["pull"]["max_quad_error_m"] = 0.0512345
    got = {c.key: c for c in paper_checks("X", m)}
    assert got["pull_quad_error"].meets is False
    assert "51.23 mm" in got["pull_quad_error"].finding
    assert "40 mm" in got["pull_quad_error"].finding
    m["pull"]["max_quad_error_m"] = 0.0399
    assert paper_checks("X", m)[0].meets is True and paper_checks("X", m)[0].finding is None
    m["pull"]["t_taut_s"] = 7.1
    m["reproduction"]["taut_lead_s"] = 0.9
    got = {c.key: c for c in paper_checks("X", m)}
    assert got["taut_time"].meets is True
    m["transport"]["slack_episodes"] = 3
    got = {c.key: c for c in paper_checks("X", m)}
    assert got["slack"].meets is False and "3 times" in got["slack"].finding


def test_edited_mission_changes_the_numbers(repro, tmp_path):
    _, out, md, _ = repro
    base = run_metrics(out, "design-paper")
    m2 = default_mission().with_updates({"load.mass": 0.3})
    rep2 = reproduce(m2, [("design", "paper")], tmp_path / "heavy")
    md2 = rep2.report_path.read_text(encoding="utf-8")
    new = run_metrics(tmp_path / "heavy", "design-paper")
    assert "| load | 0.3 kg at" in md2 and "| load | 0.1 kg at" in md
    w_old = base["transport"]["max_rotor_speed_rad_s"]
    w_new = new["transport"]["max_rotor_speed_rad_s"]
    assert w_new > w_old * 1.05  # a heavier load needs faster rotors
    cell = table_cell(section(md2, "## Run design-paper"), "transport: max rotor speed", 2)
    printed = float(cell.split(" rad/s")[0])
    assert close(printed, w_new) and not close(printed, w_old)
    assert md2 != md


# ----------------------------------------------------------------------- default runs


def test_default_runs_cover_models_with_paper_gains():
    from slungload import gainsets
    from slungload.models.plant import PLANTS

    runs = default_runs(default_mission())
    models = [p.name for p in PLANTS if p.in_reports]
    assert "design" in models and "os4" in models and "slow" not in models
    assert sorted({m for m, _ in runs}) == sorted(models)
    assert all((m, "paper") in runs for m in models)
    assert all(g in gainsets.BUILTIN for _, g in runs)
    edited = default_mission().with_updates({"gains.pull.k_p": 30.0})
    assert all((m, "mission") in default_runs(edited) for m in models)


# ----------------------------------------------------------------------- command line


@pytest.mark.parametrize(
    ("run", "needle"),
    [
        ("nomodel:paper", "nomodel"),
        ("design:no-such-gains", "no-such-gains"),
        ("design", "MODEL:GAINS"),
        ("design:", "MODEL:GAINS"),
        (":paper", "MODEL:GAINS"),
    ],
)
def test_bad_run_is_one_line_and_writes_nothing(tmp_path, run, needle):
    out = tmp_path / "out"
    r = invoke("--run", "design:paper", "--run", run, "--out", str(out))
    assert r.exit_code == 2, r.output
    err = nonblank(r.stderr)
    assert len(err) == 1, r.stderr
    assert err[0].startswith("error: --run")
    assert needle in err[0]
    assert r.stdout == ""
    assert not out.exists()


def test_bad_gain_file_and_bad_mission_name_the_field(tmp_path):
    g = tmp_path / "g.toml"
    g.write_text("[gains.transport]\nk_p = -1.0\n", encoding="utf-8")
    out = tmp_path / "out"
    r = invoke("--run", f"design:{g}", "--out", str(out))
    assert r.exit_code == 2
    err = nonblank(r.stderr)
    assert len(err) == 1 and "--run" in err[0] and "gains.transport.k_p" in err[0]
    bad = tmp_path / "m.toml"
    bad.write_text("[load]\nmass = -0.1\n", encoding="utf-8")
    r = invoke("--mission", str(bad), "--out", str(out))
    assert r.exit_code == 2
    err = nonblank(r.stderr)
    assert len(err) == 1 and "--mission" in err[0] and "load.mass" in err[0]
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    r = invoke("--run", "design:paper", "--out", str(f))
    assert r.exit_code == 2 and "--out" in nonblank(r.stderr)[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "g.toml", "m.toml"]


def test_resolve_errors_raise_before_writing(tmp_path):
    with pytest.raises(MissionError, match="--run"):
        reproduce(default_mission(), [("design", "paper"), ("nope", "paper")], tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_command_writes_report_and_csv(tmp_path):
    out = tmp_path / "cli"
    r = invoke("--run", "design:paper", "--out", str(out), "--csv")
    assert r.exit_code == 0, r.output
    assert str(out / "report.md") in r.stdout
    assert (out / "report.md").is_file()
    assert (out / "design-paper" / "timeseries.csv").is_file()
    assert "timeseries.csv](design-paper/timeseries.csv)" in (out / "report.md").read_text()


def test_a_run_directory_that_is_a_file_is_refused_before_anything_is_flown(tmp_path):
    from typer.testing import CliRunner

    from slungload.cli import app

    out = tmp_path / "rep"
    out.mkdir()
    (out / "design-paper").write_text("not a directory")
    (out / "report.md").write_text("old")
    r = CliRunner().invoke(app, ["reproduce", "--run", "design:paper", "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "design-paper exists and is not a directory" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["design-paper", "report.md"]
    assert (out / "report.md").read_text() == "old"
