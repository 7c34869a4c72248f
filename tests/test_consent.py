"""A mission file runs code only by consent (issue 18): a ``module:Class`` controller is
refused, unimported, unless the user allows it for the run or a package registers it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from slungload import MissionError, default_mission, fly
from slungload.config import mission_to_toml
from slungload.controllers.registry import ALLOW_CODE_ENV, make_controller

CONTROLLER = (
    "import numpy as np\n"
    "from pathlib import Path\n"
    "from slungload.controllers.interface import Command\n"
    "Path({marker!r}).write_text('imported')\n"
    "class Hover:\n"
    "    def reset(self, mission):\n"
    "        self.U = mission.quadrotor.mass * mission.environment.gravity\n"
    "    def command(self, obs):\n"
    "        return Command(thrust=self.U, torque=np.zeros(3))\n"
)


@pytest.fixture
def module(tmp_path, monkeypatch):
    """A controller module that leaves a marker file when it is imported."""
    marker = tmp_path / "imported.txt"
    name = f"consent_mod_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{name}.py").write_text(CONTROLLER.format(marker=str(marker)))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv(ALLOW_CODE_ENV, raising=False)
    yield name, marker
    sys.modules.pop(name, None)


def short(name: str):
    return default_mission().with_updates(
        {"controller.name": name, "integration.stop_time": 0.05, "pull.duration": 3.0}
    )


def test_without_consent_nothing_is_imported(module):
    name, marker = module
    m = short(f"{name}:Hover")  # validating the mission imports nothing either
    for call in (lambda: fly(m), lambda: make_controller(m)):
        with pytest.raises(MissionError, match="--allow-code"):
            call()
    assert not marker.exists() and name not in sys.modules
    # os:abort is refused the same way, before anything is imported or called
    with pytest.raises(MissionError, match="refused"):
        fly(short("os:abort"))


def test_consent_by_argument_or_environment(module, monkeypatch):
    name, marker = module
    m = short(f"{name}:Hover")
    assert fly(m, allow_code=True).ok and marker.exists()
    monkeypatch.setenv(ALLOW_CODE_ENV, "1")
    assert fly(m).ok
    with pytest.raises(MissionError, match="--allow-code"):
        fly(m, allow_code=False)  # the argument wins over the environment


def test_a_registered_controller_needs_no_consent(module, tmp_path):
    """A package that registers the controller through the entry-point group
    ``slungload.controllers`` (its installed metadata) has the user's consent."""
    name, marker = module
    info = tmp_path / "consent_pkg-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: consent-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[slungload.controllers]\nhover-demo = {name}:Hover\n")
    m = short("hover-demo")  # a bare name: valid only because it is registered
    assert not marker.exists()
    assert fly(m).ok and marker.exists()


def test_the_command_line_refuses_in_one_line_and_accepts_with_allow_code(module, tmp_path):
    name, marker = module
    f = tmp_path / "m.toml"
    f.write_text(mission_to_toml(short(f"{name}:Hover")))
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    env.pop(ALLOW_CODE_ENV, None)
    exe = Path(sys.executable).with_name("slungload")  # the console script
    cmd = [str(exe), "run", "--mission", str(f), "--model", "design"]
    out = tmp_path / "out"
    r = subprocess.run([*cmd, "--out", str(out), "--no-figures", "--quiet"], env=env,
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "--allow-code" in lines[0]
    assert not marker.exists() and not Path(out).exists()
    r = subprocess.run([*cmd, "--out", str(out), "--no-figures", "--quiet", "--allow-code"],
                       env=env, capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert marker.exists() and (out / "metrics.json").exists()


def test_with_consent_a_failing_module_or_constructor_is_one_line(tmp_path, monkeypatch):
    """Issue 18: a constructor raising anything but TypeError/ValueError escaped as a
    traceback; so did a module raising on import."""
    (tmp_path / "bad_ctor.py").write_text(
        "class Broken:\n    def __init__(self):\n        raise RuntimeError('no GPU here')\n"
    )
    (tmp_path / "bad_import.py").write_text("raise OSError('cannot open the radio')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        with pytest.raises(MissionError, match="constructing bad_ctor:Broken raised RuntimeError"):
            make_controller(short("bad_ctor:Broken"), allow_code=True)
        with pytest.raises(MissionError, match="cannot import 'bad_import:X' .OSError"):
            make_controller(short("bad_import:X"), allow_code=True)
    finally:
        for name in ("bad_ctor", "bad_import"):
            sys.modules.pop(name, None)
