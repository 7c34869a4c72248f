"""Tests for slungload.analysis.figures.write_figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from slungload.analysis.figures import FIGURE_FILES, write_figures  # noqa: E402
from slungload.analysis.io import TIMESERIES_COLUMNS  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ALL_NAMES = [
    "fig02_desired_quadrotor_path.png",
    "fig03_desired_load_path.png",
    "fig04_quadrotor_error_pull.png",
    "fig05_quadrotor_path_3d.png",
    "fig06_rotor_speeds_pull.png",
    "fig07_load_error_transport.png",
    "fig08_psi_L.png",
    "fig09_psi_R.png",
    "fig10_rotor_speeds_transport.png",
]
PULL_NAMES = [ALL_NAMES[i] for i in (0, 2, 3, 4, 7)]  # Figures 2, 4, 5, 6, 9


def _smooth(s: np.ndarray) -> np.ndarray:
    """Minimum-snap-like 0 -> 1 blend (7th-order polynomial), s in [0, 1]."""
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


def make_mission(scale: float = 1.0, with_transport: bool = True) -> dict[str, np.ndarray]:
    """Pull 0-8 s (quadrotor from the origin to 1 m above the load), then transport
    8-28 s (load to (1, -2, 3)), with a slack-cable interval at 12-12.6 s and duplicate-t
    event rows at the phase switch and at the slack->taut jerk."""
    load0 = np.array([-0.5, -0.2, 0.0])
    t_pull = np.linspace(0.0, 8.0, 401)
    pieces = [(t_pull, 0)]
    if with_transport:
        t_tr = np.linspace(8.0, 28.0, 1001)
        i_ev = int(np.searchsorted(t_tr, 12.6))
        t_tr = np.insert(t_tr, i_ev, t_tr[i_ev])  # duplicate t at the jerk
        pieces.append((t_tr, 1))
    t = np.concatenate([p[0] for p in pieces])
    phase = np.concatenate([np.full(p[0].size, p[1]) for p in pieces])
    n = t.size
    pull = phase == 0
    tr = phase == 1

    ts: dict[str, np.ndarray] = {c: np.full(n, np.nan) for c in TIMESERIES_COLUMNS}
    ts["t"] = t
    ts["phase"] = phase
    mode = np.where(pull, 0, 1)
    mode[tr & (t > 12.0) & (t < 12.6)] = 0
    if with_transport:
        # of the two rows at the jerk, the first is still slack, the second taut
        i_jerk = int(np.flatnonzero(tr & (np.diff(t, prepend=-1.0) == 0))[-1])
        mode[i_jerk - 1] = 0
    ts["mode"] = mode
    ts["load_on_ground"] = pull.astype(int)

    # pull: desired quadrotor path, flown path with a small error
    s = _smooth(np.clip(t / 8.0, 0, 1))
    target = load0 + [0, 0, 1.0]
    qd = np.outer(s, target)  # from the origin
    err = (
        scale
        * 0.02
        * np.stack([np.sin(2 * t), np.cos(3 * t) - 1, 0.5 * np.sin(5 * t)], axis=1)
        * np.exp(-t / 6)[:, None]
    )
    q = qd + err
    for i, ax in enumerate("xyz"):
        ts[f"{ax}_Qd"][pull] = qd[pull, i]
        ts[f"{ax}_Q"] = q[:, i]
        ts[f"{ax}_L"] = np.full(n, load0[i])

    # transport: desired load path and flown load path
    tt = t - 8.0
    sl = _smooth(np.clip(tt / 20.0, 0, 1))
    ld = load0 + np.outer(sl, np.array([1.0, -2.0, 3.0]) - load0)
    lerr = scale * 0.1 * np.stack([np.sin(0.5 * tt), np.sin(0.7 * tt), 0.05 * np.ones(n)], axis=1)
    for i, ax in enumerate("xyz"):
        ts[f"{ax}_Ld"][tr] = ld[tr, i]
        ts[f"{ax}_L"][tr] = ld[tr, i] + lerr[tr, i]
        ts[f"{ax}_Q"][tr] = ts[f"{ax}_L"][tr] + (1.0 if ax == "z" else 0.0)

    hover = 400.0
    for k in range(4):
        ts[f"w{k + 1}"] = hover + scale * (5 + k) * np.sin(0.8 * t + k)
    ts["U"] = 9.81 * 0.6 + 0.1 * np.sin(t)
    ts["tension"] = np.where(mode == 1, 0.98, 0.0)
    ts["psi_L"] = np.where(tr & (mode == 1), scale * 1e-3 * (1 + np.sin(t)), np.nan)
    ts["psi_R"] = scale * 1e-3 * (1 + np.cos(1.3 * t))
    ts["psi_R"][5] = np.nan  # a gap must not break anything
    return ts


@pytest.fixture
def mission() -> dict[str, np.ndarray]:
    return make_mission()


# Rendering nine PNGs takes a few seconds, so the runs the tests compare are made once.
@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Path]]:
    base = tmp_path_factory.mktemp("figs")
    no_slack = make_mission()
    no_slack["mode"] = np.where(no_slack["phase"] == 1, 1, no_slack["mode"])
    cases = {
        "base": (make_mission(), {}),
        "again": (make_mission(), {}),
        "labelled": (make_mission(), {"label": "run A", "hover_speed": 400.0}),
        "hover": (make_mission(), {"hover_speed": 400.0}),
        "scaled": (make_mission(scale=2.5), {}),
        "no_slack": (no_slack, {}),
    }
    out: dict[str, dict[str, Path]] = {}
    for name, (ts, kwargs) in cases.items():
        paths = write_figures(ts, base / name / "figures", **kwargs)
        out[name] = {p.name: p for p in paths}
    return out


def check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    img = mpimg.imread(path)
    assert img.ndim == 3
    assert img.shape[0] > 100 and img.shape[1] > 100, (path, img.shape)
    # not a blank canvas
    assert np.ptp(img[..., :3]) > 0.5


def test_writes_all_nine_figures(runs: dict[str, dict[str, Path]]) -> None:
    for case in ("base", "labelled"):
        paths = list(runs[case].values())
        assert [p.name for p in paths] == ALL_NAMES
        out = paths[0].parent
        assert out.name == "figures"
        assert sorted(x.name for x in out.iterdir()) == sorted(ALL_NAMES)  # no temp files
        for p in paths:
            assert p.parent == out
            check_png(p)
    assert list(FIGURE_FILES.values()) == ALL_NAMES
    assert plt.get_fignums() == []  # every figure closed


def _same(a: Path, b: Path) -> bool:
    return a.read_bytes() == b.read_bytes()


def test_same_data_gives_same_bytes(runs: dict[str, dict[str, Path]]) -> None:
    for name in ALL_NAMES:
        assert _same(runs["base"][name], runs["again"][name]), name


def test_different_data_gives_different_figures(runs: dict[str, dict[str, Path]]) -> None:
    for name in ALL_NAMES:
        if name in ("fig02_desired_quadrotor_path.png", "fig03_desired_load_path.png"):
            # desired paths do not depend on the scale of the errors
            assert _same(runs["base"][name], runs["scaled"][name]), name
        else:
            assert not _same(runs["base"][name], runs["scaled"][name]), name


def test_label_appears_in_every_figure(runs: dict[str, dict[str, Path]]) -> None:
    for name in ALL_NAMES:
        assert not _same(runs["base"][name], runs["labelled"][name]), name


def test_hover_speed_line_changes_only_rotor_figures(runs: dict[str, dict[str, Path]]) -> None:
    for name in ALL_NAMES:
        rotor = name in ("fig06_rotor_speeds_pull.png", "fig10_rotor_speeds_transport.png")
        assert _same(runs["base"][name], runs["hover"][name]) != rotor, name


def test_slack_interval_is_marked_in_transport_figures(
    runs: dict[str, dict[str, Path]],
) -> None:
    transport = {
        "fig03_desired_load_path.png",
        "fig07_load_error_transport.png",
        "fig08_psi_L.png",
        "fig10_rotor_speeds_transport.png",
    }
    for name in ALL_NAMES:
        if name in transport:
            assert not _same(runs["base"][name], runs["no_slack"][name]), name
        elif name != "fig09_psi_R.png":
            # the pull-phase figures do not depend on the transport's cable mode
            assert _same(runs["base"][name], runs["no_slack"][name]), name


def test_pull_only_writes_pull_figures(tmp_path: Path) -> None:
    ts = make_mission(with_transport=False)
    assert not np.any(ts["phase"] == 1)
    out = tmp_path / "figures"
    paths = write_figures(ts, out)
    assert [p.name for p in paths] == PULL_NAMES
    assert sorted(x.name for x in out.iterdir()) == sorted(PULL_NAMES)
    for p in paths:
        check_png(p)
    assert plt.get_fignums() == []


@pytest.mark.slow
def test_an_earlier_runs_figures_that_this_run_lacks_are_removed(tmp_path: Path) -> None:
    out = tmp_path / "figures"
    write_figures(make_mission(), out)
    (out / "notes.txt").write_text("mine")  # not a figure of ours: left alone
    paths = write_figures(make_mission(with_transport=False), out)
    assert [p.name for p in paths] == PULL_NAMES
    assert sorted(x.name for x in out.iterdir()) == sorted([*PULL_NAMES, "notes.txt"])


def test_truncated_pull_run(tmp_path: Path) -> None:
    """A run that diverged after 2 s of pulling: some rows, all later values NaN."""
    ts = make_mission(with_transport=False)
    keep = ts["t"] <= 2.0
    ts = {k: v[keep] for k, v in ts.items()}
    ts["x_Q"][-5:] = np.nan
    paths = write_figures(ts, tmp_path)
    assert [p.name for p in paths] == PULL_NAMES


def test_transport_only_and_empty(tmp_path: Path, mission: dict[str, np.ndarray]) -> None:
    tr = mission["phase"] == 1
    only_tr = {k: v[tr] for k, v in mission.items()}
    paths = write_figures(only_tr, tmp_path / "tr")
    assert [p.name for p in paths] == [ALL_NAMES[i] for i in (1, 5, 6, 7, 8)]
    empty = {k: v[:0] for k, v in mission.items()}
    assert write_figures(empty, tmp_path / "empty") == []
    assert plt.get_fignums() == []


def test_missing_desired_columns_skip_only_their_figures(
    tmp_path: Path, mission: dict[str, np.ndarray]
) -> None:
    ts = dict(mission)
    for k in ("x_Qd", "y_Qd", "z_Qd"):
        ts[k] = np.full_like(ts[k], np.nan)
    del ts["psi_L"]
    names = [p.name for p in write_figures(ts, tmp_path)]
    assert "fig02_desired_quadrotor_path.png" not in names
    assert "fig04_quadrotor_error_pull.png" not in names
    assert "fig08_psi_L.png" not in names
    assert "fig05_quadrotor_path_3d.png" in names  # flown path still drawable
    assert len(names) == 6


def test_existing_file_replaced_atomically(
    tmp_path: Path, mission: dict[str, np.ndarray], monkeypatch: pytest.MonkeyPatch
) -> None:
    import slungload.analysis.io as sio

    old = tmp_path / "fig04_quadrotor_error_pull.png"
    old.write_bytes(b"old")

    def boom(src, dst):  # noqa: ANN001
        raise OSError("simulated crash")

    monkeypatch.setattr(sio.os, "replace", boom)
    with pytest.raises(OSError, match="simulated crash"):
        write_figures(mission, tmp_path)
    assert old.read_bytes() == b"old"
    assert [x.name for x in tmp_path.iterdir()] == [old.name]
    assert plt.get_fignums() == []


def test_error_axes_read_in_mm_or_um_and_fig10_hovers_with_the_load():
    """The design model's errors are micrometres: its error axes read µm, not "0.000125
    cm"; OS4's read mm. Fig. 10's hover line carries the load too: for the paper's masses
    sqrt((0.65 + 0.1) 9.81 / (4 3.13e-5)) = 242.4 rad/s (the quadrotor alone: 225.7)."""
    import numpy as np

    from slungload import default_mission
    from slungload.analysis.figures import error_unit
    from slungload.analysis.metrics import figure_hover_speeds
    from slungload.simulation.mission import fly

    assert error_unit(np.array([1.25e-6, -3e-7, np.nan])) == ("µm", 1e6)
    assert error_unit(np.array([[0.0, 4e-3, 0.0]])) == ("mm", 1e3)
    mt = fly(default_mission().with_updates({"integration.stop_time": 0.5})).metrics()
    h = figure_hover_speeds(mt)
    assert h[10] == pytest.approx(np.sqrt(0.75 * 9.81 / (4 * 3.13e-5)), rel=1e-12)
    assert h[6] == pytest.approx(np.sqrt(0.65 * 9.81 / (4 * 3.13e-5)), rel=1e-12)
    assert round(h[10], 1) == 242.4 and round(h[6], 1) == 225.7


def test_progress_is_reported_after_every_figure(tmp_path):
    calls = []
    paths = write_figures(make_mission(), tmp_path, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(k, 9) for k in range(1, 10)] and len(paths) == 9
