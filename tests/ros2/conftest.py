"""ROS 2 tests stay on this machine: every participant (here and in the subprocesses, which
inherit the environment) runs in ROS 2's LOCALHOST discovery range, which orientbridge maps to
the loopback interface only, multicast off, unicast discovery to 127.0.0.1; each test gets a
domain id of its own, so concurrent runs on one machine do not hear each other (under
pytest-xdist each worker draws from its own residue class of ids: two workers never share one)."""

import json
import os
import random
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CAPTURE = Path(__file__).with_name("capture.py")
#: generous: subprocesses import numpy and the DDS library on a loaded 2-core machine
START_TIMEOUT = 60.0


@pytest.fixture(autouse=True)
def localhost_only(monkeypatch):
    """LOCALHOST range, multicast off, a random domain; no user DDS configuration."""
    for name in ("CYCLONEDDS_URI", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain := _random_domain()))
    return domain


def _random_domain() -> int:
    """A random domain id in 1..232; under pytest-xdist worker K of N, one that is K modulo N."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
    ids = [d for d in range(1, 233) if workers > 232 or d % workers == worker % workers]
    return random.SystemRandom().choice(ids)


def needs_dds():
    """Skip unless the ros2 extra is installed and a participant here sends no multicast:
    Cyclone DDS probes multicast on a loopback interface that lacks the MULTICAST flag."""
    dds = pytest.importorskip("cyclonedds", reason="the ros2 extra (cyclonedds) is not installed")
    from orientbridge.net.ros2.discovery import loopback_has_multicast_flag

    if not loopback_has_multicast_flag():
        pytest.skip(
            "lo has no MULTICAST flag, so Cyclone DDS would send a multicast probe on it at "
            "start-up and the tests send no multicast at all; set it with "
            "`ip link set lo multicast on` (as .ci/run does)",
            allow_module_level=True,
        )
    return dds


def child_env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT))


def wait_for_line(proc, stream, marker: str, timeout: float = START_TIMEOUT) -> str:
    """The first line of ``stream`` (a pipe of ``proc``) containing ``marker``; fails after
    ``timeout`` seconds or when the process ends first."""
    end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], 0.5)
        if ready:
            line = stream.readline()
            if not line:
                break
            seen.append(line)
            if marker in line:
                return line
    proc.kill()
    raise AssertionError(f"no {marker!r} from {proc.args}: {''.join(seen)}")


class Capture:
    """A subscriber in its own process (tests/ros2/capture.py) that prints every payload it
    receives on the given topics, raw, for an independent decoder to read."""

    def __init__(
        self,
        *topics: tuple[str, str],
        count: int | None = None,
        until_gone: bool = False,
        seconds: float = 60,
    ):
        args = [sys.executable, str(CAPTURE), "--seconds", str(seconds)]
        if count is not None:
            args += ["--count", str(count)]
        if until_gone:  # ends when the publishers it matched have left (the publisher ended)
            args.append("--until-gone")
        for topic, type_name in topics:
            args += ["--topic", f"{topic}={type_name}"]
        self.proc = subprocess.Popen(
            args,
            cwd=ROOT,
            env=child_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        wait_for_line(self.proc, self.proc.stderr, "subscribed")

    def wait_matched(self, topic: str, timeout: float = START_TIMEOUT) -> None:
        """Until the capture says a publisher of ``topic`` is matched."""
        wait_for_line(self.proc, self.proc.stderr, f"matched {topic}", timeout)

    def finish(self, timeout: float = 60) -> dict[str, list[tuple[bytes, int]]]:
        """{topic: [(payload, source timestamp ns), ...]} once the capture has ended."""
        out, err = self.proc.communicate(timeout=timeout)
        got: dict[str, list] = {}
        for line in out.splitlines():
            rec = json.loads(line)
            got.setdefault(rec["topic"], []).append((bytes.fromhex(rec["cdr"]), rec["source_ns"]))
        self.stderr = err
        return got

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def capture():
    made = []

    def start(*topics, **kwargs):
        made.append(Capture(*topics, **kwargs))
        return made[-1]

    yield start
    for c in made:
        c.kill()
