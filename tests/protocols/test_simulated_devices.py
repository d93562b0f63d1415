"""Each family's simulated device lives in its family's ``sim`` module and is what ``imusim://``
hosts (the parser class's ``simulator``): a `SimulatedDevice` whose `encode` is the family's
factory output (the function the parser class also keeps as ``encode_sample``), whose stream is
what the port sends, and whose bytes its own parser reads back as the samples meant, within the
wire format's rounding."""

import importlib

import numpy as np
import pytest

from orientbridge import protocols
from orientbridge.imusim import SimulatedImu
from orientbridge.ports import open_port
from orientbridge.protocols.simulated import SimulatedDevice

#: protocol -> its family's simulated device, "package.sim:Class" under orientbridge.protocols
FAMILY_DEVICES = {
    "bno08x-rvc": "bno08x.sim:SimulatedBno08xRvc",
    "bno08x-shtp": "bno08x.sim:SimulatedBno08xShtp",
    "mavlink": "mavlink.sim:SimulatedMavlink",
    "mip": "mip.sim:SimulatedMip",
    "mpu6050-dmp": "mpu6050_dmp.sim:SimulatedMpu6050Dmp",
    "text": "text.sim:SimulatedTextFirmware",
    "um7": "um7.sim:SimulatedUM7",
    "vectornav": "vectornav.sim:SimulatedVectorNav",
    "witmotion": "witmotion.sim:SimulatedWitMotion",
    "xsens": "xsens.sim:SimulatedXsens",
}


def _device_class(name: str) -> type:
    module, cls = FAMILY_DEVICES[name].split(":")
    return getattr(importlib.import_module(f"orientbridge.protocols.{module}"), cls)


def _angle_deg(q1, q2) -> float:
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q1, q2)))))))


@pytest.mark.parametrize("name", sorted(FAMILY_DEVICES))
def test_the_device_is_in_its_family_package_and_sends_the_factory_output(name):
    parser_cls = protocols.get_protocol(name)
    device_cls = _device_class(name)
    assert issubclass(device_cls, SimulatedDevice) and device_cls.name == name
    assert parser_cls.simulator is device_cls
    family = parser_cls.__module__.rsplit(".", 1)[0]
    assert device_cls.__module__ == f"{family}.sim"
    imu = SimulatedImu(name, rate=50, motion="tumble", seed=3)
    device = device_cls(imu.samples_at)
    samples = imu.samples(0, 20)
    data = b"".join(device.encode(s) for s in samples)
    assert data == b"".join(parser_cls.encode_sample(s) for s in samples)
    back = protocols.get_parser(name).feed(data, t_ns=0)
    assert len(back) == len(samples)
    worst = max(_angle_deg(a.q, b.q) for a, b in zip(samples, back, strict=True))
    assert worst < 0.05, f"{name}: {worst:.4f} deg off after the wire"


#: devices that stream only their samples from power-on (a BNO08x starts with every sensor off,
#: the autopilot adds a HEARTBEAT: their answering devices have tests of their own)
STREAMING = sorted(set(FAMILY_DEVICES) - {"bno08x-shtp", "mavlink"})


@pytest.mark.parametrize("name", STREAMING)
def test_the_port_hosts_the_device_and_sends_its_stream(name):
    # the port's defaults (100 Hz, spin_z, seed 0); a WitMotion streams at its factory 10 Hz
    rate = 10.0 if name == "witmotion" else 100.0
    expected = SimulatedImu(name, rate=rate).samples(0, round(0.2 * rate) + 1)
    baud = protocols.get_protocol(name).default_baud  # a WitMotion is heard at 9600 only
    port = open_port(f"imusim://{name}?speed=max&duration=0.2", baudrate=baud)
    try:
        assert type(port.device) is _device_class(name)
        data = b"".join(port.device.encode(s) for s in expected)
        assert port.read(len(data)) == data
    finally:
        port.close()
