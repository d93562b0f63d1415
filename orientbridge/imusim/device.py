"""A simulated IMU: samples along a known motion, and the protocol's bytes for each.

The motion is defined in world ENU / body FLU; each sample is re-expressed in the frames the
protocol's device reports in (its parser class's ``frame`` / ``body``, e.g. NED / FRD for
MAVLink), so its family's simulated device (``protocols/<family>/sim.py``, built with
`orientbridge.protocols.simulated.device_for`) encodes it as the device would. Sample k is at
``t = k / rate`` seconds; ``seq = k``, ``device_t = t``; accel is the specific force of a still
device (gravity 9.80665 m/s^2, pointing up in ENU) in the body frame, gyro the motion's body rate
(rad/s), mag a mid-latitude field (uT) in the body frame, temp_c 25.
"""

from __future__ import annotations

import numpy as np

from orientbridge.imusim.motions import Motion, get_motion
from orientbridge.protocols import Sample, get_protocol, names
from orientbridge.protocols.frames import axes_matrix, frame_quat
from orientbridge.protocols.simulated import device_for
from orientbridge.rotation import quat_conj, quat_exp, quat_mul, quat_rotate

GRAVITY = 9.80665
#: Earth field used by the simulator, world ENU, microtesla (north +Y, dipping down).
MAG_ENU_UT = np.array([0.0, 20.0, -44.0])


def simulable_protocols() -> list[str]:
    """Registered protocols with a simulated device or at least an encoder of samples."""
    return [n for n in names() if _simulable(get_protocol(n))]


def _simulable(cls) -> bool:
    return cls.encode_sample is not None or getattr(cls, "simulator", None) is not None


def _world_to_body(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (world) expressed in the body frame of the body-to-world quaternions q (..., 4)."""
    return quat_rotate(q * np.array([1.0, -1.0, -1.0, -1.0]), v)


class SimulatedImu:
    """Samples and device bytes of protocol ``protocol`` moving along ``motion``.

    ``noise_deg`` adds a seeded random orientation error (degrees, per axis, 1 sigma);
    ``garbage`` is the probability that 1 to 8 random bytes precede a frame (resync tests).
    """

    def __init__(
        self,
        protocol: str,
        rate: float = 100.0,
        motion: str | Motion = "spin_z",
        seed: int = 0,
        period: float | None = None,
        amplitude_deg: float | None = None,
        noise_deg: float = 0.0,
        garbage: float = 0.0,
    ):
        cls = get_protocol(protocol)
        if not _simulable(cls):
            simulable = ", ".join(simulable_protocols()) or "none yet"
            raise ValueError(f"protocol {protocol!r} cannot be simulated; simulable: {simulable}")
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, not {rate}")
        if not 0 <= garbage <= 1:
            raise ValueError(f"garbage is a probability in [0, 1], not {garbage}")
        self.protocol = cls.name
        self.parser_class = cls
        self.device_frame, self.device_body = cls.frame, cls.body
        # device q = W^-1 q_enu_flu B; device body vectors = Mb^T v_flu (see protocols.frames)
        self._w_inv = quat_conj(frame_quat(cls.frame, world=True))
        self._b = np.asarray(frame_quat(cls.body, world=False))
        self._mb_t = np.asarray(axes_matrix(cls.body, world=False), dtype=float).T
        #: the protocol family's simulated device (encoding only): it turns a sample into bytes
        self.device = device_for(cls)
        self.rate = float(rate)
        self.motion = (
            motion
            if isinstance(motion, Motion)
            else get_motion(motion, period=period, amplitude_deg=amplitude_deg, seed=seed)
        )
        self.noise = np.radians(noise_deg)
        self.garbage = garbage
        self._rng = np.random.default_rng(seed)

    def samples(self, k0: int, n: int) -> list[Sample]:
        """Samples k0 .. k0 + n - 1 (sample k at k / rate seconds, ``seq`` = k)."""
        k = np.arange(k0, k0 + n)
        return self.samples_at(k / self.rate, k)

    def samples_at(self, t, seq=None) -> list[Sample]:
        """Samples at the times ``t`` (seconds, any spacing), with sequence numbers ``seq``
        (default none): the truth a simulated device encodes (`protocols.simulated`)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        n = len(t)
        k = [None] * n if seq is None else [int(v) for v in seq]
        t_ns = np.rint(t * 1e9).astype(np.int64)
        q = self.motion.q(t)
        gyro = self.motion.angular_velocity(t)
        if self.noise:
            q = quat_mul(q, quat_exp(self._rng.normal(scale=self.noise / 2, size=(n, 3))))
            gyro = gyro + self._rng.normal(scale=self.noise, size=(n, 3))
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        accel = _world_to_body(q, np.array([0.0, 0.0, GRAVITY]))
        mag = _world_to_body(q, MAG_ENU_UT)
        if (self.device_frame, self.device_body) != ("ENU", "FLU"):
            q = quat_mul(quat_mul(self._w_inv, q), self._b)
            accel, gyro, mag = accel @ self._mb_t.T, gyro @ self._mb_t.T, mag @ self._mb_t.T
        return [
            Sample(
                self.protocol,
                tuple(map(float, q[i])),
                int(t_ns[i]),
                device_t=float(t[i]),
                seq=k[i],
                accel=tuple(map(float, accel[i])),
                gyro=tuple(map(float, gyro[i])),
                mag=tuple(map(float, mag[i])),
                temp_c=25.0,
                frame=self.device_frame,
                body=self.device_body,
            )
            for i in range(n)
        ]

    def frame(self, sample: Sample) -> bytes:
        """The device's bytes for ``sample``, preceded by random garbage if asked for."""
        data = self.device.encode(sample)
        if self.garbage and self._rng.random() < self.garbage:
            junk = self._rng.integers(0, 256, size=int(self._rng.integers(1, 9)), dtype=np.uint8)
            data = junk.tobytes() + data
        return data
