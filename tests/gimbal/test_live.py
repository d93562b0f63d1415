"""The live view: status lines in degrees, events printed as they come."""

import io
import math

from orientbridge.gimbal.controller import Goal
from orientbridge.gimbal.follow import CycleStatus
from orientbridge.gimbal.live import LiveView


def status(t, events=(), **goal):
    g = Goal(math.radians(10), math.radians(88), **goal)
    return CycleStatus(t, g, g.pan, g.tilt, math.radians(1.5), 0.0, True, False, list(events))


def test_lines_events_and_rate_limit():
    out = io.StringIO()
    view = LiveView(out, interval=0.25)
    view(status(5.0, ["gimbal lock: tilt within 2.0 deg of 90"], locked=True))
    view(status(5.1, locked=True))  # within the interval: no status line
    view(status(5.3, flipped=True))
    lines = out.getvalue().splitlines()
    assert lines[0].strip().startswith("0.00  gimbal lock")
    assert lines[1] == LiveView.HEADER
    assert lines[2].split() == ["0.00", "10.0", "88.0", "1.5", "LOCK"]
    assert lines[3].split() == ["0.30", "10.0", "88.0", "1.5", "over-the-top"]
    assert len(lines) == 4


def test_quiet_prints_only_events():
    out = io.StringIO()
    view = LiveView(out, quiet=True)
    view(status(0.0))
    view(status(1.0, ["IMU stalled for 0.5 s: holding"]))
    assert out.getvalue().splitlines() == ["    1.00  IMU stalled for 0.5 s: holding"]


def test_a_three_axis_rig_shows_roll():
    out = io.StringIO()
    g = Goal(math.radians(10), math.radians(20), roll=math.radians(-30))
    view = LiveView(out)
    view(CycleStatus(0.0, g, g.pan, g.tilt, 0.001, 0.0, True, False, [], g.roll))
    lines = out.getvalue().splitlines()
    assert lines[0] == LiveView.HEADER_3AXIS
    assert lines[1].split() == ["0.00", "10.0", "20.0", "-30.0", "0.1"]
