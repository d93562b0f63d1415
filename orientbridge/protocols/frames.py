"""Re-express samples in ROS REP-103 conventions: world ENU (x east, y north, z up), body FLU.

A device frame is named by three axis letters: the direction each of its x, y, z axes points.
World letters are E/W, N/S, U/D (so ``"NED"`` is x north, y east, z down); body letters are
F/B (forward/back), L/R (left/right), U/D (up/down), so ``"FRD"`` is x forward, y right, z down.
Both must be right-handed. A sample's ``q`` maps body vectors to world vectors
(v_world = q v_body q*), so in ROS terms q_ros = q_world->ENU * q * q_FLU->body.
"""

from __future__ import annotations

import dataclasses
import math

from orientbridge.protocols.base import Quat, Sample, Vec3
from orientbridge.protocols.conversions import matrix_to_quat
from orientbridge.rotation import quat_conj, quat_mul
from orientbridge.rotation.quaternion import mul_scalar

_WORLD_AXES = {
    "E": (1, 0, 0),
    "W": (-1, 0, 0),
    "N": (0, 1, 0),
    "S": (0, -1, 0),
    "U": (0, 0, 1),
    "D": (0, 0, -1),
}
_BODY_AXES = {
    "F": (1, 0, 0),
    "B": (-1, 0, 0),
    "L": (0, 1, 0),
    "R": (0, -1, 0),
    "U": (0, 0, 1),
    "D": (0, 0, -1),
}


def axes_matrix(name: str, *, world: bool) -> tuple[tuple[int, int, int], ...]:
    """Rows of M with v_ref = M v_frame (ref = ENU for a world frame, FLU for a body frame)."""
    table = _WORLD_AXES if world else _BODY_AXES
    kind = "world" if world else "body"
    letters = "".join(sorted(table))
    if len(name) != 3 or any(c not in table for c in name.upper()):
        raise ValueError(
            f"unknown {kind} frame {name!r}: give three axis letters from {letters}, "
            f"e.g. {'ENU or NED' if world else 'FLU or FRD'}"
        )
    cols = [table[c] for c in name.upper()]
    m = tuple(tuple(cols[j][i] for j in range(3)) for i in range(3))
    det = (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )
    if det != 1:
        raise ValueError(f"{kind} frame {name!r} is not a right-handed set of axes")
    return m


def frame_quat(name: str, *, world: bool) -> Quat:
    """Unit quaternion of `axes_matrix` (ENU <- world frame, or FLU <- body frame)."""
    w, x, y, z = matrix_to_quat(axes_matrix(name, world=world))
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / n, x / n, y / n, z / n)


def _apply(m, v: Vec3 | None) -> Vec3 | None:
    if v is None:
        return None
    return tuple(float(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2]) for i in range(3))


def to_ros_enu_flu(sample: Sample) -> Sample:
    """``sample`` re-expressed in REP-103 ENU/FLU: q, accel, gyro and mag are rotated.

    The device's own Euler angles no longer apply and are dropped (``euler=None``); compute
    angles in the new frame from ``q`` instead. Everything else is carried over unchanged.
    """
    if sample.frame.upper() == "ENU" and sample.body.upper() == "FLU":
        return sample
    world = frame_quat(sample.frame, world=True)
    body_m = axes_matrix(sample.body, world=False)
    body = frame_quat(sample.body, world=False)
    body_conj = (body[0], -body[1], -body[2], -body[3])
    w, x, y, z = mul_scalar(*mul_scalar(*world, *sample.q), *body_conj)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    return dataclasses.replace(
        sample,
        q=(w / n, x / n, y / n, z / n),
        frame="ENU",
        body="FLU",
        euler=None,
        euler_seq=None,
        accel=_apply(body_m, sample.accel),
        gyro=_apply(body_m, sample.gyro),
        mag=_apply(body_m, sample.mag),
    )


def to_device_frame(sample, world: str, body: str):
    """``sample`` re-expressed in a device's ``world``/``body`` frames (the inverse of
    `orientbridge.protocols.frames.to_ros_enu_flu`), for encoders fed ENU/FLU samples.

    q, accel, gyro and mag are rotated; Euler angles, which belong to the old frame, are dropped.
    A sample already in those frames is returned as is.
    """
    if sample.frame.upper() == world.upper() and sample.body.upper() == body.upper():
        return sample
    # q_ros = W_dev * q_dev * conj(B_dev)  =>  q_dev = conj(W_dev) * W_src * q * conj(B_src) * B_dev
    w_src = frame_quat(sample.frame, world=True)
    b_src = frame_quat(sample.body, world=False)
    w_dev = frame_quat(world, world=True)
    b_dev = frame_quat(body, world=False)
    q = quat_mul(
        quat_mul(quat_conj(w_dev), w_src), quat_mul(sample.q, quat_mul(quat_conj(b_src), b_dev))
    )
    m_src = axes_matrix(sample.body, world=False)  # v_FLU = M_src v_src
    m_dev = axes_matrix(body, world=False)  # v_FLU = M_dev v_dev

    def move(v):
        if v is None:
            return None
        flu = [sum(m_src[i][j] * v[j] for j in range(3)) for i in range(3)]
        return tuple(float(sum(m_dev[j][i] * flu[j] for j in range(3))) for i in range(3))

    return dataclasses.replace(
        sample,
        q=tuple(float(c) for c in q),
        frame=world,
        body=body,
        euler=None,
        euler_seq=None,
        accel=move(sample.accel),
        gyro=move(sample.gyro),
        mag=move(sample.mag),
    )
