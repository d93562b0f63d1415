"""What the bus knows and counts: servo states, bus counters, and the X-series constants.

Angles in radians of each servo's own shaft; raw values in the servo's counts.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

from orientbridge.dynamixel.models import ServoModel

#: X-series Operating Mode values.
OPERATING_MODES = {
    "current": 0,
    "velocity": 1,
    "position": 3,
    "extended_position": 4,
    "current_based_position": 5,
    "pwm": 16,
}
POSITION_MODE = 3
EXTENDED_POSITION_MODE = 4
#: Extended position modes reach +-256 revolutions (raw +-1,048,575).
EXTENDED_RAW_LIMIT = 1_048_575
#: Drive Mode bits.
DRIVE_MODE_REVERSE = 0x01
DRIVE_MODE_TIME_BASED = 0x04
#: Return Delay Time: 2 us per unit, 0..254.
RETURN_DELAY_UNIT_US = 2
RETURN_DELAY_MAX = 254
#: Bus Watchdog: 20 ms per unit, 1..127; reads back -1 once tripped.
WATCHDOG_UNIT_S = 0.020
WATCHDOG_MAX = 127
#: How long to wait for a rebooted servo to answer a ping again, seconds.
REBOOT_WAIT_S = 2.0
REBOOT_POLL_S = 0.02


@dataclass
class BusStats:
    """Counters of one bus. Every instruction packet sent is one ``tx``.

    Every status packet a request asks for is one of ``replies`` and ends as exactly one of:
    ``rx_ok`` (valid, no error number), ``status_errors`` (valid, refusing the instruction,
    including the servo's own CRC error for a damaged instruction), ``timeouts`` (never came),
    ``crc_errors`` (corrupt or incomplete), ``not_sent`` (the SDK did not send the request:
    port busy, not available in this protocol) or ``interrupted`` (an exception, e.g. Ctrl-C,
    ended the wait). So ``replies == rx_ok + status_errors + timeouts + crc_errors + not_sent +
    interrupted`` (`unaccounted` is 0).

    Packets refused as the reply of no request waiting (`orientbridge.dynamixel.replies`):
    ``stale_replies`` (the late reply to an earlier request), ``wrong_length`` (the right ID, a
    LEN its request does not imply), ``unexpected_id`` (an ID not asked); ``held_replies``:
    group-read replies that came before their turn (kept for it). ``padded_reads``: reads made a
    few bytes longer so that a late reply could not answer them; ``late_waits``: requests held
    back until such a late reply came or could no longer come (``waits_cut_short``: sent
    anyway after a quarter of an armed bus watchdog's timeout); ``drains`` / ``drained_bytes``:
    waits for the line to fall quiet after a failed request, and what they dropped.

    ``retries``: repeated attempts; ``failures``: operations that gave up after the retries;
    ``read_misses``: IDs left out of a group read result; ``alerts``: replies carrying the
    alert bit; ``unconfirmed_hardware_errors``: fault reports not acted on because the servo's
    own alert bit or a second read did not confirm them; ``refused_goals``: goal writes refused
    for leaving the limits (nothing sent); ``sync_writes``, ``sync_reads``, ``bulk_reads``;
    ``reboots``; ``watchdog_rearms``; ``stuffed_packets``: instructions the port had to
    byte-stuff (SDK 4.1.0 does not).
    """

    tx: int = 0
    replies: int = 0
    rx_ok: int = 0
    status_errors: int = 0
    timeouts: int = 0
    crc_errors: int = 0
    not_sent: int = 0
    interrupted: int = 0
    stale_replies: int = 0
    wrong_length: int = 0
    unexpected_id: int = 0
    held_replies: int = 0
    padded_reads: int = 0
    late_waits: int = 0
    waits_cut_short: int = 0
    drains: int = 0
    drained_bytes: int = 0
    retries: int = 0
    failures: int = 0
    read_misses: int = 0
    alerts: int = 0
    unconfirmed_hardware_errors: int = 0
    refused_goals: int = 0
    sync_writes: int = 0
    sync_reads: int = 0
    bulk_reads: int = 0
    reboots: int = 0
    watchdog_rearms: int = 0
    stuffed_packets: int = 0

    @property
    def unaccounted(self) -> int:
        """Replies asked for and not counted as any outcome (0 unless a counter is wrong)."""
        return self.replies - (
            self.rx_ok
            + self.status_errors
            + self.timeouts
            + self.crc_errors
            + self.not_sent
            + self.interrupted
        )

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass
class ServoState:
    """What the bus knows about one servo: model, limits in raw counts, RAM settings to restore.

    ``min_raw``/``max_raw``: the limits every goal is checked against (the servo's own position
    limits in position mode, the configured ones otherwise). The ``profile_*``, ``watchdog``,
    ``torque`` and ``goal_raw`` fields, and ``ram_items`` (other RAM items written by role with
    `write_item`, e.g. LED), are the RAM settings a reboot clears.
    """

    dxl_id: int
    model: ServoModel
    firmware: int | None = None
    operating_mode: int = POSITION_MODE
    drive_mode: int = 0
    min_raw: int = 0
    max_raw: int = 0
    return_delay: int | None = None
    status_return_level: int = 2
    max_torque: int | None = None
    torque: bool = False
    profile_velocity: int | None = None
    profile_acceleration: int | None = None
    watchdog: int = 0
    goal_raw: int | None = None
    ram_items: dict[str, int] = field(default_factory=dict)
    alert: bool = False
    min_angle_limit: float | None = None
    max_angle_limit: float | None = None

    @functools.cached_property
    def table_end(self) -> int:
        """The end of the model's control table (its last item's last byte + 1)."""
        return max(it.address + it.size for it in self.model.items.values())

    @property
    def min_angle(self) -> float:
        """Smallest goal accepted, rad: the configured limit, else that of ``min_raw``."""
        if self.min_angle_limit is not None:
            return self.min_angle_limit
        return self.model.raw_to_angle(self.min_raw)

    @property
    def max_angle(self) -> float:
        """Largest goal accepted, rad: the configured limit, else that of ``max_raw``."""
        if self.max_angle_limit is not None:
            return self.max_angle_limit
        return self.model.raw_to_angle(self.max_raw)


def as_ids(ids: int | Iterable[int]) -> list[int]:
    """One ID or several, as a list."""
    if isinstance(ids, int):
        return [ids]
    return list(ids)
