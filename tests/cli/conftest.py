"""Fixtures of the fault matrix: logs (good and damaged), simulated servos on ptys whose torque
is read back with the real dynamixel-sdk, and a serial port held by another program."""

from __future__ import annotations

import gzip
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.cli.harness import ENV, PY, ROOT

#: X-series control table: Torque Enable (1 byte)
TORQUE_ENABLE = 64


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    """A good xsens log (2 s at 100 Hz) and the damaged files users meet."""
    from orientbridge.imusim.synth_log import write_synth_log

    folder = tmp_path_factory.mktemp("logs")
    good = folder / "good.oblog"
    write_synth_log(good, "xsens", 2.0, 100.0, motion="spin_z")
    # longer than a pipe holds (64 KiB): `| head` then surely meets a closed pipe
    write_synth_log(folder / "long.oblog", "xsens", 60.0, 100.0, motion="spin_z")
    data = good.read_bytes()
    (folder / "empty.oblog").write_bytes(b"")
    (folder / "cut.oblog").write_bytes(data[:20])  # inside the header
    flipped = bytearray(data)
    flipped[30] ^= 0x01  # a byte of the header's JSON: its CRC fails
    (folder / "flipped.oblog").write_bytes(bytes(flipped))
    (folder / "notgzip.oblog.gz").write_bytes(b"this is a text file, not gzip\n" * 4)
    (folder / "good.oblog.gz").write_bytes(gzip.compress(data))
    write_synth_log(folder / "raw.bin", "xsens", 1.0, 100.0)
    return {p.name.split(".")[0]: p for p in folder.iterdir()}


class ServoSim:
    """`orientbridge simulate servos` (pan ID 1, tilt ID 2) on a pty link, as a user runs it;
    `torques` reads Torque Enable back over the link with the stock dynamixel-sdk."""

    def __init__(self, link: Path):
        self.link = link
        self.proc = subprocess.Popen(
            [*PY, "simulate", "servos", "--ids", "1,2", "--pty-link", str(link)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=ENV,
            cwd=ROOT,
        )
        line = self.proc.stdout.readline()  # the pty path, once it serves
        if not line:
            raise RuntimeError(f"simulate servos did not start: {self.proc.stderr.read()!r}")

    def torques(self) -> list[bool]:
        from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

        port = PortHandler(str(self.link))
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            handler = PacketHandler(2.0)
            states = []
            for dxl_id in (1, 2):
                # the simulator answers within milliseconds, but a loaded machine may not run
                # it for a while: retry for seconds rather than call the servo gone
                deadline = time.monotonic() + 15
                while True:
                    value, comm, _err = handler.read1ByteTxRx(port, dxl_id, TORQUE_ENABLE)
                    if comm == COMM_SUCCESS or time.monotonic() > deadline:
                        break
                    time.sleep(0.05)
                assert comm == COMM_SUCCESS, f"ID {dxl_id} did not answer the read-back"
                states.append(bool(value))
            return states
        finally:
            port.closePort()

    def set_torque(self, on: bool) -> None:
        from dynamixel_sdk import PacketHandler, PortHandler

        port = PortHandler(str(self.link))
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            for dxl_id in (1, 2):
                PacketHandler(2.0).write1ByteTxRx(port, dxl_id, TORQUE_ENABLE, int(on))
        finally:
            port.closePort()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture
def servo_sims(tmp_path):
    """A factory of `ServoSim`s, all stopped at the end of the test."""
    made: list[ServoSim] = []

    def make(name: str) -> ServoSim:
        sim = ServoSim(tmp_path / f"dxl-{name}")
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.close()


@pytest.fixture
def held_port():
    """A pseudo-terminal's device path, opened exclusively by this process (another program
    using the IMU port): yields (path, our PID)."""
    import serial

    master, slave = os.openpty()
    path = os.ttyname(slave)
    holder = serial.Serial(path, exclusive=True)
    try:
        yield path, os.getpid()
    finally:
        holder.close()
        os.close(master)
        os.close(slave)


@pytest.fixture
def small_disks(tmp_path):
    """``make(name)`` mounts a 64 KiB tmpfs at ``tmp_path / name`` (root only) and returns it:
    what a recording meets when the disk fills up; all are unmounted after the test."""
    if os.geteuid() != 0:
        pytest.skip("the disk-full cases mount a small tmpfs, which needs root")
    mounted = []

    def make(name: str):
        where = tmp_path / name
        where.mkdir()
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(where)],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()})")
        mounted.append(where)
        return where

    try:
        yield make
    finally:
        for where in mounted:
            subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture
def full_disk(small_disks):
    """A 64 KiB tmpfs (root only): what a recording meets when the disk fills up."""
    return small_disks("full")
