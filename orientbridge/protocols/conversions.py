"""Scalar conversions the parsers share (radians, w-first Hamilton quaternions, active rotations).

These are the parsers' own per-frame conversions, kept in plain `math` so a parser decodes a frame
without numpy overhead. The vectorised twins live in `orientbridge.protocols.batch`.
"""

from __future__ import annotations

import math

G = 9.80665  #: standard gravity, m/s^2 (the factor the vendors' g and mg units use)
DEG = math.pi / 180.0
#: 1 gauss = 100 microtesla: the simulator's field (uT) in the unit VectorNav and MIP send.
GAUSS_PER_UT = 0.01


def zyx_to_quat(yaw: float, pitch: float, roll: float) -> tuple[float, float, float, float]:
    """q = Rz(yaw) Ry(pitch) Rx(roll) (intrinsic Z-Y'-X'', aerospace order), angles in radians."""
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def quat_to_zyx(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in radians of a unit q (inverse of `zyx_to_quat`; |pitch| <= pi/2)."""
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return yaw, pitch, roll


def matrix_to_quat(m: tuple[tuple[float, ...], ...]) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z; not normalised) of a rotation matrix given as rows (Shepperd)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        s = math.sqrt(max(trace + 1.0, 0.0)) * 2.0
        if s == 0.0:
            return (0.0, 0.0, 0.0, 0.0)
        return (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    if m00 >= m11 and m00 >= m22:
        s = math.sqrt(max(1.0 + m00 - m11 - m22, 0.0)) * 2.0
        return ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    if m11 >= m22:
        s = math.sqrt(max(1.0 + m11 - m00 - m22, 0.0)) * 2.0
        return ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    s = math.sqrt(max(1.0 + m22 - m00 - m11, 0.0)) * 2.0
    return ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)


def clamp_i16(v: float) -> int:
    """Round to the nearest int16, saturating (encoders of full-scale fields)."""
    return max(-32768, min(32767, round(v)))


def ypr_from_quat(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in radians of a unit (w, x, y, z): the inverse of
    `orientbridge.protocols.conversions.zyx_to_quat` (3-2-1 sequence), exact at gimbal lock too
    (|pitch| = pi/2, roll = 0 there). Used by the encoders of simulated devices.
    """
    s = 2.0 * (w * y - z * x)
    if abs(s) > 1.0 - 1e-12:  # gimbal lock: only yaw - roll (or yaw + roll) is defined; roll = 0
        if s > 0:
            return math.remainder(2.0 * math.atan2(-x, w), math.tau), math.pi / 2, 0.0
        return math.remainder(2.0 * math.atan2(x, w), math.tau), -math.pi / 2, 0.0
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return yaw, pitch, roll
