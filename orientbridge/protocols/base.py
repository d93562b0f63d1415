"""The parser contract every IMU protocol implements: bytes in, samples out, no I/O.

A `Sample` holds one orientation with what the device sent beside it. Its quaternion ``q`` is
(w, x, y, z), unit norm, and rotates the device's body frame into the world frame named by
``frame`` (for example ``"ENU"`` or ``"NED"``; each protocol documents which one its device uses).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


#: Baud rates any USB-UART (and most IMUs) offer; `with_common_bauds` adds a device's own.
COMMON_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)


def with_common_bauds(*extra: int) -> tuple[int, ...]:
    """`COMMON_BAUDS` plus a device's ``extra`` rates, ascending (a parser's ``baud_rates``)."""
    return tuple(sorted({*COMMON_BAUDS, *extra}))


@dataclass(slots=True)
class Sample:
    """One decoded orientation.

    Units: ``t_ns`` host monotonic nanoseconds at arrival (or the log's recorded time), ``device_t``
    seconds on the device's own clock, ``euler`` radians in the sequence ``euler_seq`` (scipy-style
    letters: uppercase intrinsic), ``accel`` m/s^2, ``gyro`` rad/s, ``mag`` as the protocol's SPEC
    says, ``temp_c`` degrees Celsius. Vectors are in the body frame ``body`` (e.g. ``"FLU"``).
    """

    protocol: str
    q: Quat
    t_ns: int
    q_norm: float = 1.0
    frame: str = "ENU"
    body: str = "FLU"
    device_t: float | None = None
    seq: int | None = None
    euler: Vec3 | None = None
    euler_seq: str | None = None
    accel: Vec3 | None = None
    gyro: Vec3 | None = None
    mag: Vec3 | None = None
    temp_c: float | None = None
    status: int | None = None
    extra: dict[str, Any] | None = None


@dataclass(slots=True)
class ParserStats:
    """Counters every parser keeps; malformed input is counted here, never raised.

    ``frames`` counts frames that passed their checksum (auto-detection scores by it),
    ``checksum_errors`` candidate frames that failed it, ``skipped_bytes`` bytes passed over as
    garbage, ``resyncs`` runs of garbage, ``bad_quaternions`` zero/NaN/infinite quaternions.
    """

    bytes: int = 0
    frames: int = 0
    samples: int = 0
    checksum_errors: int = 0
    resyncs: int = 0
    skipped_bytes: int = 0
    unknown_frames: int = 0
    bad_quaternions: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass
class Parser:
    """Base of the streaming parsers.

    Subclasses set the class attributes (``name``, the ``frame``/``body`` their device reports in,
    baud rates) and implement `_scan`, which walks the internal buffer,
    appends samples to ``out`` and returns how many leading bytes it has consumed (kept bytes are
    an incomplete frame at the end). `feed` takes bytes split at any point.
    """

    name: ClassVar[str] = ""
    #: the devices that speak it, for people choosing a --protocol ("Xsens MTi (Xbus, MTData2)")
    devices: ClassVar[str] = ""
    #: what each option's value means, for ``--option help`` (a driver class may have its own)
    option_help: ClassVar[dict[str, str]] = {}
    frame: ClassVar[str] = "ENU"
    body: ClassVar[str] = "FLU"
    default_baud: ClassVar[int] = 115200
    baud_rates: ClassVar[tuple[int, ...]] = (115200,)
    max_buffer: ClassVar[int] = 1 << 16
    #: Optional: the device's bytes for a sample (used by ``imusim://``); None if not simulable.
    encode_sample: ClassVar[Callable[[Sample], bytes] | None] = None
    #: Optional: the family's simulated device (a `protocols.simulated.SimulatedDevice`
    #: subclass that answers the host), hosted by ``imusim://``; None: ``imusim://`` streams
    #: ``encode_sample`` frames and ignores what the host writes.
    simulator: ClassVar[type | None] = None
    #: Optional: the family's set-up conversation (a `protocols.setups.DeviceSetup` subclass:
    #: output rate and content, baud, save, query), run by `orientbridge.setup`; None: nothing
    #: to set up from the host (``setup_note`` may say why).
    setup_class: ClassVar[type | None] = None
    setup_note: ClassVar[str] = ""

    stats: ParserStats = field(default_factory=ParserStats, init=False)
    _buf: bytearray = field(default_factory=bytearray, init=False, repr=False)

    def feed(self, data: bytes, t_ns: int | None = None) -> list[Sample]:
        """Decode ``data`` (any split of the stream); ``t_ns`` is the arrival time, default now."""
        if t_ns is None:
            t_ns = time.monotonic_ns()
        self.stats.bytes += len(data)
        buf = self._buf
        buf += data
        out: list[Sample] = []
        consumed = self._scan(buf, t_ns, out)
        if consumed:
            del buf[:consumed]
        if len(buf) > self.max_buffer:
            drop = len(buf) - self.max_buffer
            self.stats.skipped_bytes += drop
            self.stats.resyncs += 1
            del buf[:drop]
        self.stats.samples += len(out)
        return out

    def reset(self) -> None:
        """Forget buffered bytes (counters are kept)."""
        self._buf.clear()

    def advice(self) -> list[str]:
        """What this parser's own counters point to, one line each, for the command line to
        print in place of its generic "wrong --protocol or --baud?" (e.g. MAVLink frames that
        pass their checksum but fail their signature: the key is wrong, not the protocol)."""
        return []

    def _scan(self, buf: bytearray, t_ns: int, out: list[Sample]) -> int:
        raise NotImplementedError

    def unit_quaternion(self, w: float, x: float, y: float, z: float) -> tuple[Quat, float] | None:
        """Normalise a decoded quaternion; count and refuse a zero, NaN or infinite one."""
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if not (n > 1e-9 and math.isfinite(n)):
            self.stats.bad_quaternions += 1
            return None
        return (w / n, x / n, y / n, z / n), n
