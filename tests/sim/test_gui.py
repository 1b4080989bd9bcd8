"""sumo-gui under Xvfb: a screenshot taken through TraCI mid-mission shows the UAV, its zone and the target.

The view follows the target at a zoom that shows the zone, the UAV (an arrow in its own colour),
its zone, the planned path and the predicted zones are drawn, the window stays open at the end
unless ``gui_quit``, and the start prints nothing on stdout (traci's "Retrying in 1 seconds").
Xvfb is Debian's ``xvfb``, installed on CI (with the X11/OpenGL libraries sumo-gui links to) by
``.ci/install-debian-tools``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import sumolib

from covert_sumo.config import PlannerConfig
from covert_sumo.export import TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR
from covert_sumo.model import sumo
from covert_sumo.sim import session
from covert_sumo.sim.cosim import run_mission

XVFB = shutil.which("Xvfb")
SMALL = PlannerConfig(grid_radial=8, grid_angular=10)
SHOT_STEP = 12  # the SUMO step at which the screenshot is asked for (mid-mission: 20 slots)
needs_xvfb = pytest.mark.skipif(XVFB is None, reason="Xvfb not installed (Debian package `xvfb`; CI installs it "
                                                     "with .ci/install-debian-tools)")


def _rgb(colour: str) -> tuple[int, int, int]:
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16)


def test_gui_colours_are_the_exports_colours() -> None:
    assert session.TARGET_RGBA[:3] == _rgb(TARGET_COLOUR)
    assert session.rgba(UAV_COLOUR)[:3] == _rgb(UAV_COLOUR)
    assert session.ZONE_RGBA[:3] == _rgb(ZONE_COLOUR)


def _mission(nets, **sim):
    path, route = nets["t"]
    return sumo({"net": str(path), "route": tuple(route), "slots_to_finish": 20, "planner_config": SMALL,
                 "planner": "heading", "sim.gui": True, **{f"sim.{k}": v for k, v in sim.items()}})


def test_gui_command_line(nets) -> None:
    path, route = nets["t"]
    net = sumolib.net.readNet(str(path))

    def command(**sim) -> list[str]:
        return session.SumoSession(object(), _mission(nets, **sim), net, str(path), route, None, gui=True).command()

    default = command()
    assert default[default.index("--delay") + 1] == "100" and "--start" in default
    assert "--quit-on-end" not in default  # the window stays open at the end
    quitting = command(gui_delay_ms=250, gui_quit=True)
    assert quitting[quitting.index("--delay") + 1] == "250" and "--quit-on-end" in quitting


@pytest.fixture
def display(monkeypatch):
    """A new Xvfb display as DISPLAY for the test (the free number chosen by Xvfb itself)."""
    read, write = os.pipe()
    xvfb = subprocess.Popen([XVFB, "-displayfd", str(write), "-screen", "0", "1600x1200x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as stream:
        number = stream.readline().strip()
    assert number.isdigit(), "Xvfb did not report its display"
    monkeypatch.setenv("DISPLAY", f":{number}")
    yield
    xvfb.terminate()
    xvfb.wait(timeout=10)


class _Screenshot:
    """The traci module, taking a ``gui.screenshot`` at one step and noting the polygons drawn then."""

    def __init__(self, path: Path, step: int) -> None:
        import traci

        self._traci, self.path, self.step, self.steps, self.polygons = traci, path, step, 0, {}
        self.boundary, self.target = ((0.0, 0.0), (0.0, 0.0)), (0.0, 0.0)

    def __getattr__(self, name):
        return getattr(self._traci, name)

    def simulationStep(self, *args):
        self.steps += 1
        if self.steps == self.step:
            self._traci.gui.screenshot(session.GUI_VIEW, str(self.path))
            self.polygons = {pid: self._traci.polygon.getShape(pid) for pid in self._traci.polygon.getIDList()}
            self.boundary = self._traci.gui.getBoundary(session.GUI_VIEW)
            self.target = self._traci.vehicle.getPosition(session.TARGET_ID)
        return self._traci.simulationStep(*args)


def _sumo_gui_children() -> list[int]:
    """Process ids of this process's sumo-gui children."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        name, rest = text[text.index("(") + 1:text.rindex(")")], text[text.rindex(")") + 2:].split()
        if name.startswith("sumo-gui") and int(rest[1]) == os.getpid() and rest[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _pixels_near(image: np.ndarray, colour: str, tol: int = 30) -> int:
    return int(np.all(np.abs(image - np.array(_rgb(colour))) <= tol, axis=2).sum())


@needs_xvfb
def test_sumo_gui_screenshot_mid_mission(nets, display, tmp_path, capfd) -> None:
    from PIL import Image

    shot = tmp_path / "view.png"
    spy = _Screenshot(shot, SHOT_STEP)
    record = run_mission(_mission(nets, gui_delay_ms=0), connection=spy)
    out = capfd.readouterr().out
    assert "Retrying" not in out  # traci's connection retries are not the run's output
    assert record.to_summary()["slots"] >= SHOT_STEP
    # the window stays open at the end (the run does not wait for it): close this test's own sumo-gui
    time.sleep(0.5)
    children = _sumo_gui_children()
    assert len(children) == 1
    os.kill(children[0], signal.SIGTERM)
    os.waitpid(children[0], 0)

    assert {session.UAV_ICON_ID, session.ZONE_POLYGON_ID, session.PLAN_POLYGON_ID, session.TARGET_MARKER_ID} <= \
        set(spy.polygons)
    assert any(pid.startswith(session.PREDICTED_ZONE_PREFIX) for pid in spy.polygons)  # the predicted zones
    assert len(spy.polygons[session.PLAN_POLYGON_ID]) >= 2  # the planned path from the UAV on
    # the view follows the target at the zone's scale: R2 = 80 m, VIEW_HALF_WIDTH_R2 R2 on each side
    (x0, y0), (x1, y1) = spy.boundary
    assert min(x1 - x0, y1 - y0) == pytest.approx(2 * session.VIEW_HALF_WIDTH_R2 * 80.0, rel=0.05)
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx(spy.target, abs=1.0)
    image = np.asarray(Image.open(shot).convert("RGB"), dtype=int)
    assert image.shape[0] >= 400 and image.shape[1] >= 600
    # the zoom shows the zone: the UAV arrow, the zone outline and the target's ring are all visible
    assert _pixels_near(image, UAV_COLOUR) > 40
    assert _pixels_near(image, ZONE_COLOUR) > 300
    assert _pixels_near(image, TARGET_COLOUR) > 40


@needs_xvfb
def test_gui_quit_closes_sumo_gui(nets, display) -> None:
    record = run_mission(_mission(nets, gui_delay_ms=0, gui_quit=True))
    assert record.to_summary()["slots"] >= 10
    assert _sumo_gui_children() == []


def test_ci_installs_xvfb() -> None:
    ci = Path(__file__).resolve().parents[2] / ".ci"
    script = ci / "install-debian-tools"
    assert os.access(script, os.X_OK)
    assert "xvfb" in script.read_text(encoding="utf-8").split("PACKAGES=(")[1].split(")")[0].split()
    assert "bash .ci/install-debian-tools" in (ci / "run").read_text(encoding="utf-8")


@needs_xvfb
def test_sumo_gui_draws_every_uav_and_target(display, tmp_path) -> None:
    from PIL import Image

    from covert_sumo.results.colours import target_colour, uav_colour

    shot = tmp_path / "team.png"
    spy = _Screenshot(shot, SHOT_STEP)
    mission = sumo({"route": "helsinki-1", "team.uavs": 3, "team.targets": 2, "planner_config": SMALL,
                    "sim.gui": True, "sim.gui_delay_ms": 0, "sim.gui_quit": True, "sim.max_slots": SHOT_STEP + 3})
    record = run_mission(mission, connection=spy)
    assert record.team is not None and len(record.team.target_poses) == 2
    icons = [session.UAV_ICON_ID, f"{session.UAV_ICON_ID}_1", f"{session.UAV_ICON_ID}_2"]
    rings = [session.TARGET_MARKER_ID, f"{session.TARGET_MARKER_ID}_1"]
    assert set(icons + rings) <= set(spy.polygons)
    # each UAV's arrow is drawn on that UAV's flown track (its centre is 3/16 of the 12 m arrow behind the UAV)
    for i, icon in enumerate(icons):
        centre = np.mean(np.array(spy.polygons[icon]), axis=0)
        assert np.hypot(*(centre - record.team.results[i].uav_pose[:, :2]).T).min() < 5.0
    image = np.asarray(Image.open(shot).convert("RGB"), dtype=int)
    assert _pixels_near(image, uav_colour(1), tol=20) > 20  # UAV 1's arrow in its own colour
    assert _pixels_near(image, target_colour(1), tol=20) > 20  # target 1's ring (and vehicle) in its own
