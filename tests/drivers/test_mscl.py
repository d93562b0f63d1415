"""MicroStrain's own MSCL (PyPI ``pymscl``, ``import mscl``), unchanged, on ``imusim://mip``
served by ``orientbridge simulate imu --pty-link PATH`` in a subprocess: its ping and Get Device
Information are answered, the estimation filter's quaternion it decodes is, at each shared
reference time, the one orientbridge's parser decodes from the simulator's bytes, and the
motion's, within float32, and its own set-up (features, idle, channel fields, data stream,
resume) is taken as a unit takes it.

The simulator runs in its own process, as a user runs it: MSCL's calls hold Python's lock while
they wait for the device, so a simulator in a thread of the same process could not answer."""

import contextlib
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orientbridge.imusim import get_motion
from orientbridge.protocols.frames import to_ros_enu_flu
from orientbridge.rotation import quat_angle
from orientbridge.streaming import SampleReader
from tests.drivers.taps import driver

mscl = driver("mscl", "pymscl")

pytestmark = pytest.mark.skipif(os.name != "posix", reason="ptys are POSIX only")

ROOT = Path(__file__).resolve().parents[2]
MOTION = "motion=sweep&period=6&amplitude=40"
URL = f"imusim://mip?sets=both&rate=50&{MOTION}"


@contextlib.contextmanager
def _served(folder, url):
    """``orientbridge simulate imu URL --pty-link`` in a subprocess; yields an MSCL node on it."""
    link = folder / "gx5"
    argv = [sys.executable, "-m", "orientbridge", "simulate", "imu", url, "--pty-link", str(link)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [*argv, "--duration", "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout.readline().strip() == str(link)
        connection = mscl.Connection.Serial(str(link), 115200)
        inertial = mscl.InertialNode(connection)
        # its replies come within 2 ms; a loaded CI box may not schedule the simulator in the
        # driver's default 250 ms
        inertial.timeout(2000)
        yield inertial
        connection.disconnect()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    with _served(tmp_path_factory.mktemp("mscl"), URL) as inertial:
        yield inertial


def test_ping_and_device_information_are_answered(node):
    assert node.ping()
    assert node.modelName().strip() == "3DM-GX5-25"
    assert node.serialNumber().strip() and str(node.firmwareVersion())


def _filter_quaternions(node, count):
    """(reference time ns, quaternion w first) of the first ``count`` filter-set packets."""
    out = []
    deadline = time.monotonic() + 10
    while len(out) < count and time.monotonic() < deadline:
        for packet in node.getDataPackets(200):
            points = {p.channelName(): p for p in packet.data()}
            if packet.descriptorSet() == 0x82 and "estOrientQuaternion" in points:
                v = points["estOrientQuaternion"].as_Vector()
                ref = int(points["timeInfo_referenceTime_estFilter"].as_string())
                out.append((ref, tuple(v.as_floatAt(i) for i in range(v.size()))))
    return out


def test_filter_quaternion_is_what_orientbridge_decodes_and_the_motion(node):
    theirs = _filter_quaternions(node, 20)
    assert len(theirs) >= 20
    # the same simulator's bytes, decoded by orientbridge (the stream is a function of time)
    until = max(ref for ref, _ in theirs) * 1e-9 + 0.1
    with SampleReader(f"{URL}&speed=max&duration={until:.3f}", "mip", source="filter") as r:
        ours = {s.extra["reference_time_ns"]: s for s in r}
    motion = get_motion("sweep", period=6, amplitude_deg=40)
    for ref, q in theirs:
        sample = ours[ref]
        assert sample.q == pytest.approx(q, abs=1e-7)  # the same float32 values, w first
        truth = motion.q(ref * 1e-9)
        assert math.degrees(quat_angle(to_ros_enu_flu(sample).q, truth)) < 1e-3


def test_mscl_sets_the_unit_up_with_its_own_commands(tmp_path):
    """MSCL's set-up, as its examples do it: the unit's features (Get Device Descriptors), idle,
    the filter's quaternion at 100 Hz (Message Format), its stream on (Datastream Control, by
    the legacy id of a 3DM-GX5), resume."""
    with _served(tmp_path, "imusim://mip?rate=50") as unit:
        filter_class = mscl.MipTypes.CLASS_ESTFILTER
        quaternion = mscl.MipTypes.CH_FIELD_ESTFILTER_ESTIMATED_ORIENT_QUATERNION
        features = unit.features()
        assert features.supportsCategory(filter_class)
        assert quaternion in list(features.supportedChannelFields(filter_class))
        unit.setToIdle()
        assert unit.getDataRateBase(filter_class) == 1000
        channels = mscl.MipChannels()
        channels.append(mscl.MipChannel(quaternion, mscl.SampleRate.Hertz(100)))
        unit.setActiveChannelFields(filter_class, channels)
        (active,) = unit.getActiveChannelFields(filter_class)
        assert active.channelField() == quaternion and str(active.sampleRate()) == "100-hertz"
        unit.enableDataStream(filter_class)
        unit.resume()
        formats = []  # the channels of each filter packet, those sent before the idle first
        deadline = time.monotonic() + 10
        while formats.count({"estOrientQuaternion"}) < 10 and time.monotonic() < deadline:
            formats += [
                {p.channelName() for p in packet.data()}
                for packet in unit.getDataPackets(200)
                if packet.descriptorSet() == 0x82
            ]
        assert formats.count({"estOrientQuaternion"}) >= 10
        assert formats[-1] == {"estOrientQuaternion"}  # from the set-up on, what MSCL asked for
