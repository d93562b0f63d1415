"""The scalar helpers of the VectorNav, UM7, MIP and text parsers, against scipy and definitions."""

import math
from functools import reduce

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from orientbridge.protocols.base import Sample
from orientbridge.protocols.checksums import xor8
from orientbridge.protocols.conversions import ypr_from_quat, zyx_to_quat
from orientbridge.protocols.frames import to_device_frame, to_ros_enu_flu

angle = st.floats(-math.pi, math.pi)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300))
def test_xor8_is_the_xor_of_all_bytes(data):
    assert xor8(data) == reduce(lambda a, b: a ^ b, data, 0)


@settings(max_examples=60, deadline=None)
@given(angle, st.floats(-math.pi / 2, math.pi / 2), angle)
def test_ypr_from_quat_inverts_the_scipy_intrinsic_zyx(yaw, pitch, roll):
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    q = zyx_to_quat(yaw, pitch, roll)
    assert abs(abs(q[0] * w + q[1] * x + q[2] * y + q[3] * z) - 1.0) < 1e-12
    back = zyx_to_quat(*ypr_from_quat(*q))
    assert abs(abs(sum(a * b for a, b in zip(q, back, strict=True))) - 1.0) < 1e-9


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(c * c for c in v) > 0.1)
)
def test_to_device_frame_is_undone_by_to_ros_enu_flu(v):
    n = math.sqrt(sum(c * c for c in v))
    q = tuple(c / n for c in v)
    enu = Sample("x", q, 0, accel=(1.0, 2.0, 3.0), gyro=(0.1, -0.2, 0.3))
    ned = to_device_frame(enu, "NED", "FRD")
    assert (ned.frame, ned.body) == ("NED", "FRD") and ned.accel == (1.0, -2.0, -3.0)
    back = to_ros_enu_flu(ned)
    assert abs(abs(sum(a * b for a, b in zip(back.q, q, strict=True))) - 1) < 1e-12
    assert back.accel == enu.accel and back.gyro == enu.gyro
    # x forward pointing east in ENU/FLU is a yaw of +90 degrees in NED/FRD
    east = to_device_frame(Sample("x", (1.0, 0.0, 0.0, 0.0), 0), "NED", "FRD")
    assert math.degrees(ypr_from_quat(*east.q)[0]) == pytest.approx(90.0)
