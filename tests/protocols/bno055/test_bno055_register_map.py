"""The simulated BNO055 as the datasheet's register map: pages 0 and 1 with their reset values,
configuration kept in CONFIG mode and ignored in fusion modes, RST_SYS, and the Euler registers
per Table 3-13 (scipy is the oracle for the angles)."""

import math
import struct

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from orientbridge.protocols.bno055.sim import SimulatedBno055

CONFIG, NDOF = 0x00, 0x0C


def read(chip, reg, n, now=1.0):
    reply = chip.handle(bytes((0xAA, 0x01, reg, n)), now)
    assert reply[:2] == bytes((0xBB, n)), reply.hex(" ")
    return reply[2:]


def write(chip, reg, *values, now=1.0):
    return chip.handle(bytes((0xAA, 0x00, reg, len(values), *values)), now)


def at(q_xyzw):
    """An orientation function holding the scipy rotation's quaternion (w first)."""
    x, y, z, w = q_xyzw
    return lambda t: (w, x, y, z)


def euler_deg(chip, units=0x80):
    """(heading, roll, pitch) the chip's Euler registers hold, degrees (16 LSB per degree)."""
    assert write(chip, 0x3B, units, now=0.0) == b"\xee\x01"
    assert write(chip, 0x3D, NDOF, now=0.0) == b"\xee\x01"
    return [v / 16 for v in struct.unpack("<3h", read(chip, 0x1A, 6))]


def test_page_0_and_page_1_hold_the_reset_values():
    chip = SimulatedBno055()
    assert read(chip, 0x00, 7) == bytes((0xA0, 0xFB, 0x32, 0x0F, 0x11, 0x03, 0x15))
    assert read(chip, 0x3B, 1) == b"\x80" and read(chip, 0x41, 2) == b"\x24\x00"
    assert write(chip, 0x07, 1) == b"\xee\x01"
    assert read(chip, 0x07, 1) == b"\x01"  # the page id reads back on page 1
    assert read(chip, 0x08, 4) == bytes((0x0D, 0x6D, 0x38, 0x00))  # ACC, MAG, GYR_0, GYR_1
    assert read(chip, 0x15, 2) == bytes((0x0A, 0x0B))  # ACC_NM_THRES, ACC_NM_SET
    assert read(chip, 0x19, 6) == bytes((0x19, 0x01, 0x19, 0x01, 0x19, 0x04))


def test_page_1_writes_are_kept_in_config_mode_and_ignored_in_fusion_modes():
    chip = SimulatedBno055()
    write(chip, 0x07, 1)
    assert write(chip, 0x08, 0x0E) == b"\xee\x01"  # CONFIG mode after reset: kept
    assert read(chip, 0x08, 1) == b"\x0e"
    write(chip, 0x07, 0)
    write(chip, 0x3D, NDOF)
    write(chip, 0x07, 1)
    # in a fusion mode the chip acknowledges and keeps its configuration (see SPEC.md)
    assert write(chip, 0x09, 0x01) == b"\xee\x01"
    assert read(chip, 0x09, 1) == b"\x6d" and chip.ignored_writes == 1
    assert write(chip, 0x50, 0x00) == b"\xee\x05"  # the unique id is read-only


def test_page_0_configuration_is_ignored_in_fusion_modes_but_the_mode_register_is_not():
    chip = SimulatedBno055()
    write(chip, 0x3D, NDOF)
    assert write(chip, 0x3B, 0x01) == b"\xee\x01"
    assert read(chip, 0x3B, 1) == b"\x80"
    assert write(chip, 0x3D, CONFIG) == b"\xee\x01"
    assert read(chip, 0x3D, 1) == b"\x00"


def test_rst_sys_restores_the_defaults_and_is_silent_for_the_power_on_time():
    chip = SimulatedBno055()
    write(chip, 0x07, 1)
    write(chip, 0x08, 0x0E)
    write(chip, 0x07, 0)
    assert write(chip, 0x3F, 0x20, now=2.0) == b"\xee\x01"
    assert chip.handle(bytes((0xAA, 0x01, 0x00, 1)), 2.5) == b""  # still booting
    write(chip, 0x07, 1, now=2.7)
    assert read(chip, 0x08, 1, now=2.7) == b"\x0d" and chip.resets == 1


def test_a_left_turn_lowers_the_heading_which_increases_clockwise():
    left_30 = Rotation.from_euler("z", 30, degrees=True).as_quat()
    heading, roll, pitch = euler_deg(SimulatedBno055(at(left_30)))
    assert (heading, roll, pitch) == pytest.approx((330.0, 0.0, 0.0), abs=1 / 16)


@pytest.mark.parametrize(("axis", "deg"), [("x", 150.0), ("x", -120.0), ("y", 60.0), ("y", -80)])
def test_roll_is_about_y_within_90_and_pitch_about_x_within_180(axis, deg):
    q = Rotation.from_euler(axis, deg, degrees=True).as_quat()
    _, roll, pitch = euler_deg(SimulatedBno055(at(q)), units=0x00)  # Windows
    assert abs(roll) <= 90 and abs(pitch) <= 180
    expected = (0.0, deg) if axis == "x" else (deg, 0.0)
    assert (roll, pitch) == pytest.approx(expected, abs=1 / 16)


def test_the_android_bit_flips_the_pitch_sign():
    q = Rotation.from_euler("x", 40, degrees=True).as_quat()
    windows = euler_deg(SimulatedBno055(at(q)), units=0x00)
    android = euler_deg(SimulatedBno055(at(q)), units=0x80)
    assert windows[2] == pytest.approx(40, abs=1 / 16)
    assert android[2] == pytest.approx(-40, abs=1 / 16) and android[:2] == windows[:2]


def test_the_three_angles_rebuild_the_quaternion():
    rng = np.random.default_rng(3)
    for q in Rotation.random(20, random_state=rng).as_quat():
        heading, roll, pitch = euler_deg(SimulatedBno055(at(q)), units=0x00)
        rebuilt = Rotation.from_euler("ZYX", [-heading, roll, pitch], degrees=True)
        assert (rebuilt.inv() * Rotation.from_quat(q)).magnitude() < math.radians(0.2)


def test_the_interrupt_registers_are_written_in_any_mode():
    """§3.3.1: CONFIG is the only mode in which the writable registers change, except the
    interrupt registers (INT_MSK 0x0F, INT_EN 0x10 on page 1) and OPR_MODE."""
    chip = SimulatedBno055()
    write(chip, 0x3D, NDOF)
    write(chip, 0x07, 1)
    assert write(chip, 0x0F, 0x04) == b"\xee\x01" and write(chip, 0x10, 0x04) == b"\xee\x01"
    assert read(chip, 0x0F, 2) == b"\x04\x04"  # ACC_NM interrupt masked in and enabled
    write(chip, 0x08, 0x0E)
    assert read(chip, 0x08, 1) == b"\x0d" and chip.ignored_writes == 1  # ACC_Config kept


def test_imusim_gyro_and_magnetometer_registers_follow_the_motion():
    """Hosted by imusim:// the chip's gyroscope reads the motion's body rate and its
    magnetometer the Earth's field turned into chip axes (scipy turns it here), not constants."""
    from orientbridge.imusim import SimulatedImu
    from orientbridge.imusim.device import MAG_ENU_UT
    from orientbridge.protocols.bno055.sim import SimulatedBno055Device

    truth = SimulatedImu("bno055", motion="spin_z", period=8.0)
    device = SimulatedBno055Device(truth.samples_at)

    def ask(request, now):
        device.write(bytes(request), now)
        return device.pop()[1]

    assert ask((0xAA, 0x00, 0x3B, 1, 0x02), 0.0) == b"\xee\x01"  # gyro in rad/s (900 LSB)
    assert ask((0xAA, 0x00, 0x3D, 1, NDOF), 0.0) == b"\xee\x01"
    for t in (0.5, 1.7, 3.1):
        reply = ask((0xAA, 0x01, 0x0E, 12), t)
        mag = np.array(struct.unpack("<3h", reply[2:8])) / 16  # uT
        gyro = np.array(struct.unpack("<3h", reply[8:14])) / 900  # rad/s
        assert gyro == pytest.approx((0.0, 0.0, 2 * math.pi / 8.0), abs=2 / 900)
        chip_axes = Rotation.from_euler("z", 2 * math.pi * t / 8.0).inv()
        assert mag == pytest.approx(chip_axes.apply(MAG_ENU_UT), abs=1 / 16)
