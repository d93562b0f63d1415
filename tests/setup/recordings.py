"""Two-way recordings of set-up conversations, replayed through ``replay://`` as regression
tests (test_recordings.py): the host must write exactly the recorded bytes and read the same
answers out of them. ``python -m tests.setup.recordings [NAME ...]`` records them (all, or the
cases named) again from the simulated devices, after a deliberate change of a conversation, and
writes what each set-up reported to ``recordings/manifest.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from orientbridge.protocols.setups import SetupReport

FOLDER = Path(__file__).with_name("recordings")
MANIFEST = FOLDER / "manifest.json"

#: name -> (simulated device URL, protocol, set-up keywords)
CASES = {
    "um7-rate-outputs": (
        "imusim://um7?rate=50&speed=max",
        "um7",
        {"rate": 200, "outputs": "quaternion,euler", "query": True},
    ),
    "um7-baud-save": (
        "imusim://um7?rate=50&speed=max",
        "um7",
        {"baud": 921600, "save": True, "query": True},
    ),
    "xsens-rate-query": (
        "imusim://xsens?rate=50&speed=max",
        "xsens",
        {"rate": 200, "outputs": "quaternion,gyro,time", "query": True},
    ),
    "xsens-baud-save": (
        "imusim://xsens?rate=50&speed=max",
        "xsens",
        {"baud": 921600, "rate": 400, "save": True},
    ),
    "witmotion-factory-quaternion": (
        "imusim://witmotion?speed=max",
        "witmotion",
        {"rate": 100, "outputs": "quaternion,accel,time", "baud": 115200, "query": True},
    ),
    "text-rate": ("imusim://text?rate=50&speed=max&sketch=bno08x", "text", {"rate": 200}),
    "mpu6050-dmp-rate": (
        "imusim://mpu6050-dmp?speed=max",
        "mpu6050-dmp",
        {"rate": 50, "query": True},
    ),
    "mavlink-rate-query": (
        "imusim://mavlink?rate=50&speed=max",
        "mavlink",
        {"rate": 200, "outputs": "quaternion,accel", "query": True},
    ),
    "mavlink-fallback": (
        "imusim://mavlink?rate=50&speed=max&firmware=ardupilot-3.6",
        "mavlink",
        {"rate": 100},
    ),
    "vectornav-rate-outputs-query": (
        "imusim://vectornav?rate=50&speed=max",
        "vectornav",
        {"rate": 200, "outputs": "quaternion,accel,gyro,mag", "query": True},
    ),
    "vectornav-baud-save": (
        "imusim://vectornav?rate=50&speed=max",
        "vectornav",
        {"baud": 921600, "save": True, "query": True},
    ),
    "mip-rate-outputs-query": (
        "imusim://mip?rate=50&speed=max",
        "mip",
        {"rate": 100, "outputs": "quaternion,gyro,mag,time", "query": True},
    ),
    "mip-baud-save": (
        "imusim://mip?rate=50&speed=max",
        "mip",
        {"baud": 921600, "rate": 200, "save": True},
    ),
    "bno08x-shtp-rate-query": (
        "imusim://bno08x-shtp?speed=max",
        "bno08x-shtp",
        {"rate": 200, "outputs": "quaternion,accel", "query": True},
    ),
    "bno055-query": ("imusim://bno055?speed=max", "bno055", {"query": True}),
}


def outcome(report: SetupReport) -> dict:
    """What a replay must report again: settings, round trips, the query, the timing figure."""
    return {
        "rate": report.rate,
        "outputs": list(report.outputs) if report.outputs is not None else None,
        "baud": report.baud,
        "saved": report.saved,
        "round_trips": report.round_trips,
        "config": report.config.lines() if report.config is not None else None,
        "notes": report.notes,
        "first_sample_s": report.first_sample_s,
    }


def record(names: list[str]) -> None:
    """Record the cases ``names`` (all when empty) again; the manifest keeps the others."""
    from orientbridge.setup import setup

    manifest = json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}
    manifest = {name: entry for name, entry in manifest.items() if name in CASES}
    for name, (url, protocol, kwargs) in CASES.items():
        if names and name not in names:
            continue
        path = FOLDER / f"{name}.oblog"
        report = setup(url, protocol, record=path, **kwargs)
        manifest[name] = {"protocol": protocol, "request": kwargs, "outcome": outcome(report)}
        print(f"{path.name}: {report.summary()}")
    MANIFEST.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    record(sys.argv[1:])
