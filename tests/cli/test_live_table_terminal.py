"""The live table on a real 80-column terminal (pyte, a VT emulator): it fits, and stays clean
when the gimbal-lock marker appears (it used to wrap there, leaving stale lines and a second
header behind)."""

from __future__ import annotations

import fcntl
import os
import select
import struct
import subprocess
import termios
import time

import pytest

from tests.cli.harness import ENV, PY, ROOT

pyte = pytest.importorskip("pyte", reason="pyte (a VT emulator) is in the test extra")

#: over the zenith and back (pitch through 90 deg, gimbal lock for ZYX, at 1.7 s and 2.3 s): it
#: rises to 93 deg only, so it stays within the table's 5 deg lock band from 1.6 s to 2.4 s. (A
#: pass to 150 deg was in the band for 0.17 s in all: a process the machine's load let redraw
#: the table only a few times a second missed the marker.)
ZENITH = "imusim://xsens?motion=zenith-pass&period=4&amplitude=93&rate=100"


def _terminal(columns: int, rows: int):
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    return master, slave


def _watch(columns: int, seconds: float = 3.0):
    """Run the live table on a ``columns`` wide terminal; yield the screen after each read."""
    master, slave = _terminal(columns, 24)
    env = {k: v for k, v in ENV.items() if k not in ("COLUMNS", "LINES")}
    argv = ["stream", "--port", ZENITH, "--protocol", "xsens", "--duration", str(seconds)]
    proc = subprocess.Popen(
        [*PY, *argv], stdin=slave, stdout=slave, stderr=slave, env=dict(env, TERM="xterm"),
        cwd=ROOT, close_fds=True,
    )  # fmt: skip
    os.close(slave)
    screen = pyte.Screen(columns, 24)
    stream = pyte.ByteStream(screen)
    deadline = time.monotonic() + seconds + 30
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if not ready:
                if proc.poll() is not None:
                    break
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # the other side closed: the command ended
                break
            if not data:
                break
            stream.feed(data)
            yield screen
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == 0


@pytest.mark.parametrize("columns", [80])
def test_the_live_table_fits_the_terminal_through_gimbal_lock(columns):
    saw_lock = False
    snapshots = 0
    for screen in _watch(columns):
        rows = [line.rstrip() for line in screen.display]
        text = "\n".join(rows)
        # every line of the block once: a wrapped line shifts the redraw and leaves copies
        for head in ("orientbridge stream", "rate", "q ", "frames"):
            count = sum(row.startswith(head) for row in rows)
            assert count <= 1, f"{count} lines start with {head!r}:\n{text}"
        euler = [row for row in rows if row.startswith(("euler", "ZYX"))]
        assert len(euler) <= 1, text
        saw_lock = saw_lock or any("LOCK" in row for row in euler)
        snapshots += 1
    assert snapshots > 5 and saw_lock, "the table never showed the gimbal-lock marker"
    # the counters after the table start on a line of their own: nothing left half-drawn
    assert "xsens: " in text and "samples from" in text


def test_the_follow_table_of_a_three_axis_rig_fits_80_columns_in_every_state():
    """follow's live rows (`LiveView`) on an 80-column terminal: the roll column of a
    pan-tilt-roll and every state word at once (LOCK, over-the-top, clamped, IMU stalled) still
    fit, shortened; an event too long for the width is cut, never wrapped."""
    import math

    from orientbridge.gimbal.controller import Goal
    from orientbridge.gimbal.follow import CycleStatus
    from orientbridge.gimbal.live import LiveView

    master, slave = _terminal(80, 24)
    out = os.fdopen(slave, "w")
    view = LiveView(out, interval=0.0)
    screen = pyte.Screen(80, 24)
    stream = pyte.ByteStream(screen)
    locked = Goal(1.0, 1.55, locked=True, flipped=True, clamped=True, roll=0.2)
    long_event = "solution switched to over the top (pan + 180, tilt mirrored) " + "x" * 40
    still = CycleStatus(0.0, Goal(0.0, 0.0, roll=0.2), 0.0, 0.0, 0.0, 0.0, True, False, [], 0.1)
    extreme = CycleStatus(
        0.5, locked, -math.pi, math.pi / 2, math.pi, 0.0, True, True, [long_event], -3.0
    )
    over = CycleStatus(
        0.25, Goal(3.1, 1.7, flipped=True, roll=0.2), 3.1, 1.7, 0.0, 0.0, True, False, []
    )
    statuses = [still, over, extreme]
    try:
        for status in statuses:
            view(status)
        out.flush()
        data = b""
        while select.select([master], [], [], 0.2)[0]:
            chunk = os.read(master, 65536)
            if not chunk:
                break
            data += chunk
    finally:
        out.close()
        os.close(master)
    lines = data.decode().replace("\r", "").splitlines()
    assert len(lines) == 5 and all(len(line) < 80 for line in lines), lines
    stream.feed(data)
    rows = [row.rstrip() for row in screen.display if row.strip()]
    assert rows[0].split() == [
        "t",
        "s",
        "pan",
        "deg",
        "tilt",
        "deg",
        "roll",
        "deg",
        "error",
        "deg",
        "state",
    ]
    assert rows == [line.rstrip() for line in lines]  # no row wrapped onto the next
    assert rows[-1].endswith("LOCK over clamp stall"), rows[-1]
    assert rows[3].endswith("..."), rows[3]  # the event, cut to the width
