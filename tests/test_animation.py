"""``slungload animate`` and ``slungload run --animate``: video, GIF, HTML view, bad input.

One short mission (2 s pull, 2 s transport) is flown once through the CLI; every test
animates (a copy of) its run directory at a low frame rate and a small size.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from slungload.analysis import animation
from slungload.analysis.animation import (
    ANIMATE_EXTRA_HINT,
    body_points,
    cable_curve,
    frame_count,
    frame_rows,
    frame_times,
)
from slungload.analysis.io import read_timeseries_csv
from slungload.analysis.view3d import DATA_ELEMENT_ID
from slungload.cli import app
from slungload.config import default_mission, mission_to_toml

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
pytest.importorskip("plotly")

SHORT = {"pull.duration": 2.0, "transport.duration": 2.0, "transport.target": [0.0, 0.0, 1.5]}
ATTITUDE = [f"R{i}{j}" for i in range(3) for j in range(3)]


def invoke(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def listing(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


@pytest.fixture(scope="module")
def mission_file(tmp_path_factory) -> Path:
    f = tmp_path_factory.mktemp("mission") / "short.toml"
    f.write_text(mission_to_toml(default_mission().with_updates(SHORT)), encoding="utf-8")
    return f


@pytest.fixture(scope="module")
def flown(tmp_path_factory, mission_file) -> Path:
    out = tmp_path_factory.mktemp("flown") / "run"
    r = invoke(
        "run",
        "--model",
        "design",
        "--mission",
        mission_file,
        "--out",
        out,
        "--no-figures",
        "--quiet",
    )
    assert r.exit_code == 0, r.output
    return out


@pytest.fixture
def run_dir(flown, tmp_path) -> Path:
    """A private copy of the flown run directory."""
    d = tmp_path / "run"
    shutil.copytree(flown, d)
    return d


def mp4_frames(path: Path) -> tuple[tuple[int, int], list[np.ndarray]]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    return (w, h), frames


def gif_frames(path: Path) -> tuple[tuple[int, int], list[np.ndarray]]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        size = im.size
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]
    return size, frames


def difference(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a.astype(float) - b.astype(float))))


# ------------------------------------------------------------------------ the CSV


def test_run_csv_has_the_attitude_and_it_is_a_rotation(flown):
    ts = read_timeseries_csv(flown / "timeseries.csv")
    assert list(ts)[-10:] == [*ATTITUDE, "quadrotor_on_ground"]
    r = np.stack([ts[c] for c in ATTITUDE], axis=1).reshape(-1, 3, 3)
    np.testing.assert_allclose(
        r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), r.shape), atol=1e-6
    )
    np.testing.assert_allclose(r[0], np.eye(3), atol=1e-9)  # starts level, yaw 0


# ------------------------------------------------------------------------ geometry


def test_frame_count_follows_fps_and_speed():
    assert frame_count(28.0, 25, 1.0) == 700  # the paper's mission at the defaults
    assert frame_count(28.0, 25, 2.0) == 350
    assert frame_count(0.0, 25, 1.0) == 2
    t = np.array([0.0, 0.5, 1.0, 1.0, 2.0])  # duplicate t: an event's before/after rows
    times = frame_times(t, 4, 1.0)
    assert times.size == 8 and times[0] == 0.0 and times[-1] == 2.0
    np.testing.assert_array_equal(frame_rows(t, np.array([0.0, 0.7, 1.0, 2.0])), [0, 1, 3, 4])


def test_body_points_follow_the_attitude():
    c = np.array([1.0, 2.0, 3.0])
    level = body_points(c, np.eye(3), 0.23)
    tips = level["arms"][[0, 1, 3, 4]]
    np.testing.assert_allclose(np.linalg.norm(tips - c, axis=1), 0.23)
    np.testing.assert_allclose(tips[0], c + [0.0, 0.23, 0.0])  # rotor 1 on +y (eq. 1)
    np.testing.assert_allclose(level["stick"][1] - c, [0.0, 0.0, 0.6 * 0.23])
    a = 0.4  # roll about x: the thrust stick tilts with the body z axis
    rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    tilted = body_points(c, rot, 0.23)
    np.testing.assert_allclose(tilted["stick"][1] - c, 0.6 * 0.23 * rot[:, 2])
    rotors = tilted["rotors"][np.all(np.isfinite(tilted["rotors"]), axis=1)]
    np.testing.assert_allclose((rotors - c) @ rot[:, 2], 0.0, atol=1e-12)  # in the body plane


def test_cable_taut_is_straight_slack_sags_and_stays_above_the_surface():
    q, ld = np.array([0.0, 0.0, 0.8]), np.array([0.5, 0.0, 0.0])
    np.testing.assert_array_equal(cable_curve(q, ld, 1.0, taut=True), [ld, q])
    slack = cable_curve(q, ld, 1.0, taut=False, surface_height=0.0)
    np.testing.assert_allclose(slack[0], ld)
    np.testing.assert_allclose(slack[-1], q)
    chord = np.linspace(ld, q, slack.shape[0])
    assert np.all(slack[:, 2] <= chord[:, 2] + 1e-12) and np.any(slack[:, 2] < chord[:, 2] - 0.05)
    assert slack[:, 2].min() >= 0.0
    length = np.linalg.norm(np.diff(slack, axis=0), axis=1).sum()
    assert np.linalg.norm(q - ld) < length
    vertical = cable_curve(np.array([0.0, 0.0, 0.5]), np.zeros(3), 1.0, taut=False)
    assert np.all(np.isfinite(vertical))


# ------------------------------------------------------------------------ video and GIF


def test_mp4_has_the_frames_size_and_motion(run_dir, tmp_path):
    out = tmp_path / "flight.mp4"
    r = invoke(
        "animate", run_dir, "--out", out, "--fps", "5", "--size", "160x120", "--no-html", "--quiet"
    )
    assert r.exit_code == 0, r.output
    t = read_timeseries_csv(run_dir / "timeseries.csv")["t"]
    expected = frame_count(t[-1] - t[0], 5, 1.0)
    assert expected == 20
    size, frames = mp4_frames(out)
    assert size == (160, 120)
    assert len(frames) == expected
    assert difference(frames[0], frames[len(frames) // 2]) > 1.0
    assert difference(frames[len(frames) // 2], frames[-1]) > 1.0
    assert not (run_dir / "flight.html").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp
    assert "wrote" in r.stdout and str(out) in r.stdout


def test_default_output_is_run_dir_flight_mp4_and_html(run_dir):
    r = invoke("animate", run_dir, "--fps", "3", "--size", "128x96", "--quiet")
    assert r.exit_code == 0, r.output
    assert (run_dir / "flight.mp4").is_file() and (run_dir / "flight.html").is_file()
    size, frames = mp4_frames(run_dir / "flight.mp4")
    assert size == (128, 96) and len(frames) == 12
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".")]


def test_gif_has_the_frames_size_and_motion(run_dir, tmp_path):
    out = tmp_path / "flight.gif"
    r = invoke(
        "animate",
        run_dir,
        "--out",
        out,
        "--fps",
        "4",
        "--speed",
        "2",
        "--size",
        "128x96",
        "--no-html",
        "--quiet",
    )
    assert r.exit_code == 0, r.output
    size, frames = gif_frames(out)
    assert size == (128, 96)
    assert len(frames) == frame_count(4.0, 4, 2.0) == 8
    assert difference(frames[0], frames[len(frames) // 2]) > 1.0


def test_gif_by_format_option(run_dir):
    r = invoke(
        "animate",
        run_dir,
        "--format",
        "gif",
        "--fps",
        "2",
        "--size",
        "96x64",
        "--no-html",
        "--quiet",
    )
    assert r.exit_code == 0, r.output
    size, frames = gif_frames(run_dir / "flight.gif")
    assert size == (96, 64) and len(frames) == 8
    assert not (run_dir / "flight.mp4").exists()


def test_csv_without_attitude_draws_level_and_says_so_once(run_dir, tmp_path):
    csv = run_dir / "timeseries.csv"
    rows = csv.read_text(encoding="utf-8").splitlines()
    assert rows[0].split(",")[-10:] == [*ATTITUDE, "quadrotor_on_ground"]
    # a file from before both were added
    csv.write_text("\n".join(",".join(r.split(",")[:-10]) for r in rows) + "\n", encoding="utf-8")
    out = tmp_path / "level.gif"
    r = invoke(
        "animate", run_dir, "--out", out, "--fps", "2", "--size", "96x64", "--no-html", "--quiet"
    )
    assert r.exit_code == 0, r.output
    assert r.output.count("drawn level") == 1
    assert len(gif_frames(out)[1]) == 8


def test_a_failing_render_leaves_nothing(run_dir, tmp_path, monkeypatch):
    def boom(self, k, t):
        raise RuntimeError("render failed")

    monkeypatch.setattr(animation.render._Scene, "frame", boom)
    before = listing(tmp_path)
    for out in (tmp_path / "x.mp4", tmp_path / "x.gif"):
        with pytest.raises(RuntimeError, match="render failed"):
            animation.animate_run(animation.plan_animation(run_dir, out, fps=2, html=False))
    assert listing(tmp_path) == before


# ------------------------------------------------------------------------ HTML view


def test_html_holds_the_paths_and_works_offline(run_dir):
    r = invoke("animate", run_dir, "--format", "gif", "--fps", "1", "--size", "64x64", "--quiet")
    assert r.exit_code == 0, r.output
    html = (run_dir / "flight.html").read_text(encoding="utf-8")
    ts = read_timeseries_csv(run_dir / "timeseries.csv")
    first = [ts[f"{a}_L"][0] for a in "xyz"]
    last = [ts[f"{a}_L"][-1] for a in "xyz"]

    # the embedded JSON data block
    m = re.search(
        rf'<script type="application/json" id="{DATA_ELEMENT_ID}">(.*?)</script>', html, re.S
    )
    assert m is not None
    data = json.loads(m.group(1))
    load = data["load"]
    assert [load[a][0] for a in "xyz"] == first
    assert [load[a][-1] for a in "xyz"] == last
    assert data["t"][0] == ts["t"][0] and data["t"][-1] == ts["t"][-1]
    ref = data["load_reference"]
    zs = [z for z in ref["z"] if z is not None]
    assert zs and zs[-1] == pytest.approx(1.5)  # the transport target
    assert any(z is not None for z in data["quadrotor_reference"]["z"])

    # the plotly figure itself: traces with the same path, animation frames
    call = re.compile(r'Plotly\.newPlot\(\s*"[^"]+",\s*').search(html)
    assert call is not None
    traces, _ = json.JSONDecoder().raw_decode(html, call.end())
    by_name = {t.get("name"): t for t in traces}
    path = by_name["load path"]
    assert [path[a][0] for a in "xyz"] == first
    assert [path[a][-1] for a in "xyz"] == last
    for name in (
        "surface",
        "quadrotor path",
        "quadrotor reference (pull)",
        "load reference (transport)",
        "cable",
        "quadrotor",
        "load",
    ):
        assert name in by_name
    assert html.count('"traces":[') >= 2  # animation frames moving cable, body and load
    # plotly.js is inlined: nothing is fetched
    assert not re.search(r"<script[^>]*\ssrc=", html)
    assert len(html) > 1_000_000


def html_parts(html: str) -> tuple[dict, list[dict], list[dict]]:
    """The embedded JSON data block, the figure's traces and its animation frames."""
    m = re.search(
        rf'<script type="application/json" id="{DATA_ELEMENT_ID}">(.*?)</script>', html, re.S
    )
    assert m is not None
    dec = json.JSONDecoder()
    call = re.compile(r'Plotly\.newPlot\(\s*"[^"]+",\s*').search(html)
    assert call is not None
    traces, end = dec.raw_decode(html, call.end())
    add = re.compile(r"""Plotly\.addFrames\(\s*['"][^'"]+['"],\s*""").search(html, end)
    assert add is not None
    frames, _ = dec.raw_decode(html, add.end())
    return json.loads(m.group(1)), traces, frames


def test_single_vehicle_html_moves_one_cable_one_body_and_the_load(run_dir):
    """One vehicle's view as before the team's (the traces' names and count, the JSON
    keys): each frame moves three traces, the cable styled as the CSV's mode says."""
    from slungload.analysis.view3d import write_flight_html

    run = animation.load_run(run_dir)
    html = write_flight_html(run, run_dir / "flight.html").read_text(encoding="utf-8")
    data, traces, frames = html_parts(html)
    assert sorted(data) == ["load", "load_reference", "quadrotor", "quadrotor_reference", "t"]
    assert [t["name"] for t in traces] == [
        "surface",
        "load path",
        "quadrotor path",
        "quadrotor reference (pull)",
        "load reference (transport)",
        "cable",
        "quadrotor",
        "load",
    ]
    assert 2 <= len(frames) <= 150
    q = run.positions("Q")
    modes = set()
    for f in frames:
        assert f["traces"] == [5, 6, 7] and len(f["data"]) == 3
        cable = f["data"][0]
        # the frame shows a CSV row: the cable ends at its quadrotor, styled by its mode
        end = np.array([cable[a][-1] for a in "xyz"])
        rows = np.flatnonzero(np.all(np.abs(q - end) < 1e-12, axis=1))
        assert rows.size and run.t[rows[0]] <= float(f["name"]) + 0.005  # (name: 2 decimals)
        taut = cable["line"]["dash"] == "solid"
        assert {bool(run.ts["mode"][i] == 1) for i in rows} == {taut}
        assert ("cable taut" in f["layout"]["title"]["text"]) == taut
        modes.add(taut)
    assert modes == {True, False}  # the run has both, slack at the start


# ------------------------------------------------------------------------ a team's HTML view

TEAM_ROWS = 4001  # over the view's 3000 path samples: the paths are decimated


def _rot(axis: int, a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    r = np.zeros((a.size, 3, 3))
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    r[:, axis, axis] = 1.0
    r[:, i, i], r[:, j, j], r[:, i, j], r[:, j, i] = c, c, -s, s
    return r


def team_taut(t: np.ndarray) -> np.ndarray:
    """The synthetic run's cable modes (rows, 3): cable 0 taut from 1 s, cable 1 from
    1.5 s, cable 2 taut from 1.2 s to 2.5 s and slack again after."""
    return np.column_stack([t >= 1.0, t >= 1.5, (t >= 1.2) & (t < 2.5)])


@pytest.fixture
def team_dir(tmp_path) -> Path:
    """A team's run directory (the design-model team of three, ``team_mission(3)``) whose
    CSV is written here: the vehicles circle and climb, each turning and tilting on its
    own, the load rests then rises, the cables go taut and slack on their own
    (:func:`team_taut`); one event pair (two rows at 1.2 s) as the simulator writes it."""
    from slungload.analysis.io import write_json, write_timeseries_csv
    from slungload.config import team_mission

    d = tmp_path / "team"
    d.mkdir()
    m = team_mission(3)
    (d / "mission.toml").write_text(mission_to_toml(m), encoding="utf-8")
    t = np.linspace(0.0, 4.0, TEAM_ROWS - 2)
    t = np.sort(np.concatenate([t[t != 1.2], [1.2, 1.2]]))
    ts: dict[str, np.ndarray] = {"t": t}
    for i in range(3):
        a = 2.0 * np.pi * i / 3.0 + 0.3 * t
        for k, v in enumerate((0.5 * np.cos(a), 0.5 * np.sin(a), 0.2 + 0.3 * t)):
            ts[f"{'xyz'[k]}_Q{i}"] = v
        r = _rot(2, a + i) @ _rot(0, 0.2 * np.sin(2.0 * t + i)) @ _rot(1, 0.1 * (i + 1) * t)
        for j in range(3):
            for k in range(3):
                ts[f"R{j}{k}_Q{i}"] = r[:, j, k]
    lift = np.maximum(t - 2.0, 0.0)
    ts.update(x_L=0.05 * t, y_L=-0.05 * t, z_L=0.1 * lift)
    ts.update(x_L_ref=np.where(t >= 2.0, 0.05 * t, np.nan), y_L_ref=np.where(t >= 2.0, -0.05 * t,
              np.nan), z_L_ref=np.where(t >= 2.0, 0.1 * lift, np.nan))  # fmt: skip
    taut = team_taut(t)
    taut[t == 1.2] = [[True, False, False], [True, False, True]]  # the pair: before, after
    for i in range(3):
        ts[f"taut_{i}"] = taut[:, i].astype(float)
        ts[f"T_{i}"] = taut[:, i] * 1.0
    ts["on_surface"] = (t < 2.0).astype(float)
    write_timeseries_csv(ts, d / "timeseries.csv", columns=list(ts))
    write_json({"status": "ok", "model": "design", "n": 3, "t_switch_s": 2.0}, d / "metrics.json")
    return d


@pytest.mark.slow
def test_team_html_draws_every_vehicle_and_cable_as_the_csv_says(team_dir):
    """``slungload animate`` on a team's run writes flight.html: per vehicle a path, a
    body and a cable (grouped in the legend); at every frame each cable runs from the
    load to its vehicle as the CSV has them at the frame's row (the last at or before
    the frame's time), solid when the CSV says taut and dashed when slack, each body
    centred on its vehicle with its arms along the CSV's attitude; the paths are the
    CSV's, decimated with the first and last samples; the file stays a few MB."""
    r = invoke("animate", team_dir, "--format", "gif", "--fps", "1", "--size", "64x64", "--quiet")
    assert r.exit_code == 0, r.output
    assert "not built" not in r.output
    html = (team_dir / "flight.html").read_text(encoding="utf-8")
    assert len(html) < 15_000_000
    data, traces, frames = html_parts(html)
    ts = read_timeseries_csv(team_dir / "timeseries.csv")
    t, n = ts["t"], 3
    arm = default_mission().quadrotor.arm_length  # team_mission(3) keeps the airframe
    q = np.stack([np.column_stack([ts[f"{a}_Q{i}"] for a in "xyz"]) for i in range(n)], 1)
    rot = np.stack(
        [np.column_stack([ts[f"R{j}{k}_Q{i}"] for j in range(3) for k in range(3)])
         for i in range(n)], 1,
    ).reshape(t.size, n, 3, 3)  # fmt: skip
    load = np.column_stack([ts[f"{a}_L"] for a in "xyz"])

    names = [tr["name"] for tr in traces]
    for i in range(n):
        for name in (f"quadrotor {i} path", f"quadrotor {i}", f"cable {i}"):
            assert names.count(name) == 1
            assert traces[names.index(name)]["legendgroup"] == f"quadrotor {i}"
    assert "quadrotor" not in names and "cable" not in names and names.count("load") == 1
    assert f"quadrotor {n}" not in names

    # the paths: decimated to 3000 samples, ends kept, each vehicle's own
    assert len(data["t"]) == 3000 < t.size and data["t"][0] == t[0] and data["t"][-1] == t[-1]
    assert len(data["quadrotors"]) == n and "quadrotor" not in data
    idx = np.searchsorted(t, data["t"])
    for i in range(n):
        got = np.array([data["quadrotors"][i][a] for a in "xyz"], float).T
        np.testing.assert_array_equal(got, q[idx, i])
        assert traces[names.index(f"quadrotor {i} path")]["x"] == data["quadrotors"][i]["x"]

    # the frames: every cable and body where the CSV has them
    assert len(frames) == len(data["frame_t"]) == 150
    moving = [names.index(f"cable {i}") for i in range(n)]
    moving += [names.index(f"quadrotor {i}") for i in range(n)] + [names.index("load")]
    seen = set()
    for f, tf in zip(frames, data["frame_t"], strict=True):
        assert f["traces"] == moving
        row = int(np.flatnonzero(t <= tf)[-1])
        taut = [bool(ts[f"taut_{i}"][row]) for i in range(n)]
        seen.add(tuple(taut))
        for i in range(n):
            c = np.array([f["data"][i][a] for a in "xyz"], float).T
            np.testing.assert_allclose(c[0], load[row], rtol=0, atol=1e-12)
            np.testing.assert_allclose(c[-1], q[row, i], rtol=0, atol=1e-12)
            style = f["data"][i]["line"]
            assert style["dash"] == ("solid" if taut[i] else "dash")
            assert (len(c) == 2) == taut[i]  # taut: straight; slack: a sagging curve
            body = np.array([f["data"][n + i][a] for a in "xyz"], float).T
            # arms: rotor 1 (+y body) - rotor 3, a break, rotor 2 (-x body) - rotor 4
            np.testing.assert_allclose(body[0], q[row, i] + arm * rot[row, i][:, 1], atol=1e-12)
            np.testing.assert_allclose(body[3], q[row, i] - arm * rot[row, i][:, 0], atol=1e-12)
            np.testing.assert_allclose(0.5 * (body[0] + body[1]), q[row, i], atol=1e-12)
        slack = [str(i) for i in range(n) if not taut[i]]
        title = f["layout"]["title"]["text"]
        assert f"cables taut {sum(taut)}/{n}" in title
        assert (f"(slack: {', '.join(slack)})" in title) == bool(slack)
        assert ("transport" in title) == (ts["t"][row] >= 2.0)
        np.testing.assert_allclose([f["data"][-1][a][0] for a in "xyz"], load[row], atol=1e-12)
    # the frames saw each cable taut and slack, and cable 2 slack between taut neighbours
    assert (True, True, False) in seen and (False, False, False) in seen
    assert (True, True, True) in seen


def test_team_html_refuses_a_csv_without_a_cable_mode(team_dir):
    """A team's CSV without ``taut_1``: one line naming it, exit 2, nothing written."""
    csv = team_dir / "timeseries.csv"
    ts = read_timeseries_csv(csv)
    del ts["taut_1"]
    from slungload.analysis.io import write_timeseries_csv

    write_timeseries_csv(ts, csv, columns=list(ts))
    before = listing(team_dir)
    r = invoke("animate", team_dir, "--format", "gif", "--fps", "1", "--size", "64x64", "--quiet")
    assert r.exit_code == 2
    err = lines(r.stderr)
    assert len(err) == 1 and "taut_1" in err[0] and "taut_0" not in err[0], r.stderr
    assert listing(team_dir) == before


# ------------------------------------------------------------------------ bad input

BAD_OPTIONS = {
    "fps zero": (["--fps", "0"], "--fps"),
    "fps too high": (["--fps", "61"], "--fps"),
    "fps not a number": (["--fps", "fast"], "--fps"),
    "fps fractional": (["--fps", "2.5"], "--fps"),
    "gif fps too high": (["--format", "gif", "--fps", "55"], "--fps"),
    "speed zero": (["--speed", "0"], "--speed"),
    "speed negative": (["--speed", "-1"], "--speed"),
    "speed nan": (["--speed", "nan"], "--speed"),
    "speed too high": (["--speed", "1000"], "--speed"),
    "size one number": (["--size", "640"], "--size"),
    "size odd": (["--size", "641x480"], "--size"),
    "size too small": (["--size", "32x32"], "--size"),
    "size too large": (["--size", "8000x480"], "--size"),
    "size not numbers": (["--size", "wide"], "--size"),
    "unknown format": (["--format", "avi"], "--format"),
    "out suffix": (["--out", "flight.avi"], "--out"),
    "out and format disagree": (["--out", "flight.gif", "--format", "mp4"], "--out"),
    "out in a missing directory": (["--out", "nowhere/flight.mp4"], "--out"),
}


@pytest.mark.parametrize(("args", "needle"), BAD_OPTIONS.values(), ids=BAD_OPTIONS.keys())
def test_bad_option_is_one_line_exit_2_and_writes_nothing(run_dir, args, needle, monkeypatch):
    monkeypatch.chdir(run_dir.parent)
    before = listing(run_dir.parent)
    r = invoke("animate", run_dir, *args)
    assert r.exit_code == 2, r.output
    err = lines(r.stderr)
    assert len(err) == 1, r.stderr
    assert needle in err[0] and "Traceback" not in r.output
    assert listing(run_dir.parent) == before


def test_missing_run_dir_and_missing_csv(tmp_path):
    r = invoke("animate", tmp_path / "nothing")
    assert r.exit_code == 2 and "RUN_DIR" in r.stderr and len(lines(r.stderr)) == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    r = invoke("animate", empty)
    assert r.exit_code == 2 and "timeseries.csv" in r.stderr and len(lines(r.stderr)) == 1
    (empty / "timeseries.csv").write_text("t,phase\n", encoding="utf-8")
    r = invoke("animate", empty)
    assert r.exit_code == 2 and "timeseries.csv" in r.stderr and len(lines(r.stderr)) == 1
    assert listing(tmp_path) == ["empty", "empty/timeseries.csv"]


def test_without_the_extra_names_the_install_and_writes_nothing(run_dir, monkeypatch):
    before = listing(run_dir)
    monkeypatch.setattr(animation.plan, "_have_plotly", lambda: False)
    r = invoke("animate", run_dir)
    assert r.exit_code == 2
    assert len(lines(r.stderr)) == 1 and ANIMATE_EXTRA_HINT in r.stderr
    monkeypatch.setattr(animation.plan, "_ffmpeg_exe", lambda: None)
    r = invoke("animate", run_dir, "--format", "mp4", "--no-html")
    assert r.exit_code == 2
    assert len(lines(r.stderr)) == 1 and ANIMATE_EXTRA_HINT in r.stderr
    assert listing(run_dir) == before


def test_without_ffmpeg_the_default_falls_back_to_gif(run_dir, monkeypatch):
    monkeypatch.setattr(animation.plan, "_ffmpeg_exe", lambda: None)
    r = invoke("animate", run_dir, "--fps", "2", "--size", "96x64", "--no-html", "--quiet")
    assert r.exit_code == 0, r.output
    assert "GIF" in r.output and ANIMATE_EXTRA_HINT in r.output
    assert (run_dir / "flight.gif").is_file() and not (run_dir / "flight.mp4").exists()


# ------------------------------------------------------------------------ run --animate


@pytest.mark.slow
def test_run_animate_flies_then_animates(mission_file, tmp_path):
    out = tmp_path / "run"
    r = invoke(
        "run",
        "--model",
        "design",
        "--mission",
        mission_file,
        "--out",
        out,
        "--no-figures",
        "--quiet",
        "--animate",
    )
    assert r.exit_code == 0, r.output
    for name in ("metrics.json", "timeseries.csv", "mission.toml", "flight.mp4", "flight.html"):
        assert (out / name).is_file(), name
    size, frames = mp4_frames(out / "flight.mp4")
    assert size == animation.DEFAULT_SIZE
    assert len(frames) == frame_count(4.0, animation.DEFAULT_FPS, 1.0) == 100


def test_run_animate_without_the_extra_fails_before_flying(mission_file, tmp_path, monkeypatch):
    monkeypatch.setattr(animation.plan, "_have_plotly", lambda: False)
    out = tmp_path / "run"
    r = invoke("run", "--model", "design", "--mission", mission_file, "--out", out, "--animate")
    assert r.exit_code == 2
    assert len(lines(r.stderr)) == 1 and ANIMATE_EXTRA_HINT in r.stderr
    assert "--no-html" in r.stderr
    assert not out.exists()
    # the way out the message names is an option of run too: the video, no HTML view
    r = invoke(
        "run", "--model", "design", "--mission", mission_file, "--out", out, "--quiet",
        "--no-figures", "--animate", "--no-html",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert (out / "flight.mp4").is_file() and not (out / "flight.html").exists()


def test_a_run_that_ends_on_nan_states_is_drawn_to_its_last_finite_state(run_dir, tmp_path):
    from slungload.analysis.animation import AnimationInputError, load_run

    csv = run_dir / "timeseries.csv"
    full = load_run(run_dir)
    rows = csv.read_text(encoding="utf-8").splitlines()
    header = rows[0].split(",")
    ix = header.index("x_Q")
    tail = []
    for r in rows[-3:]:  # the last three rows: finite time, NaN position (a divergence)
        cells = r.split(",")
        cells[ix] = "nan"
        tail.append(",".join(cells))
    csv.write_text("\n".join(rows[:-3] + tail) + "\n", encoding="utf-8")
    cut = load_run(run_dir)
    assert cut.ts["t"].size == full.ts["t"].size - 3
    assert np.all(np.isfinite(cut.ts["x_Q"]))
    assert any("non-finite" in note for note in cut.notes)
    out = tmp_path / "cut.gif"
    r = invoke(
        "animate", run_dir, "--out", out, "--fps", "2", "--size", "96x64", "--no-html", "--quiet"
    )
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 0
    # times that go backwards are refused
    rows = csv.read_text(encoding="utf-8").splitlines()
    csv.write_text("\n".join([rows[0], *reversed(rows[1:])]) + "\n", encoding="utf-8")
    with pytest.raises(AnimationInputError, match="times go backwards"):
        load_run(run_dir)


def _read_only(path):
    """A command prefix that runs with ``path`` bind-mounted read-only (a private mount
    namespace: as root no directory is read-only otherwise), or None where that cannot
    be had."""
    import shutil
    import subprocess

    if shutil.which("unshare") is None:
        return None
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", f"mount --bind -o ro {path} {path}"],
        capture_output=True,
    )
    if probe.returncode != 0:
        return None
    return ["unshare", "-m", "sh", "-c", f'mount --bind -o ro {path} {path} && exec "$0" "$@"']


def test_a_read_only_target_is_refused_before_rendering(run_dir, tmp_path):
    """Issue 18: animate into a read-only directory rendered for 19 s, then raised."""
    import subprocess
    import sys
    from pathlib import Path

    target = tmp_path / "ro"
    target.mkdir()
    prefix = _read_only(target)
    if prefix is None:
        pytest.skip("no private read-only mount here (unshare -m)")
    exe = str(Path(sys.executable).with_name("slungload"))
    r = subprocess.run(
        [*prefix, exe, "animate", str(run_dir), "--out", str(target / "f.gif"), "--no-html"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "cannot write in" in lines[0] and "Read-only" in lines[0]
