"""Setting an autopilot's attitude stream up over MAVLink, as a ground station does (MAVLink
common message set and developer guide; sources in ``firmware_protocols/mavlink/SPEC.md``,
"Set-up").

The conversation: our HEARTBEAT (MAV_TYPE_GCS: some autopilots stay quiet on a link until a
ground station shows up) and the autopilot's first message, which names its system and
component; then COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL per message (ATTITUDE_QUATERNION for
``quaternion``, ATTITUDE for ``euler``, HIGHRES_IMU for ``accel``/``mag``/``temp``; the
attitude messages carry the body rates and the boot time), each acknowledged by COMMAND_ACK
(resent with the confirmation count increased when no ack comes). An autopilot that answers
UNSUPPORTED or not at all (ArduPilot before 4.0, some serial links) gets the superseded
REQUEST_DATA_STREAM for MAV_DATA_STREAM_EXTRA1 (ATTITUDE), which has no reply: the set-up then
watches the stream until ATTITUDE comes at the new rate. Rates set this way hold on this link
until the autopilot reboots: nothing is stored (ArduPilot's SRn_/MAVn_ and PX4's MAV_n_RATE
parameters are the persistent ones), and the baud rate is a parameter too.
"""

from __future__ import annotations

from orientbridge.protocols.base import Sample
from orientbridge.protocols.mavlink.commands import (
    AUTOPILOTS,
    COMMAND_ACK,
    COMMAND_LONG,
    HEARTBEAT,
    HIGHRES_IMU,
    MAV_CMD_GET_MESSAGE_INTERVAL,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_DATA_STREAM_EXTRA1,
    MAV_RESULT,
    MAV_TYPE_GCS,
    MESSAGE_INTERVAL,
    REQUEST_DATA_STREAM,
    command_long,
    decode_command_ack,
    decode_heartbeat,
    decode_message_interval,
    frame,
    heartbeat,
    request_data_stream,
    split_messages,
)
from orientbridge.protocols.mavlink.parser import MSG_ATTITUDE, MSG_ATTITUDE_QUATERNION
from orientbridge.protocols.setups import (
    OUTPUTS,
    DeviceConfig,
    DeviceRefused,
    DeviceSetup,
    NoAnswer,
    SetupReport,
    SetupRequest,
    format_rate,
)

__all__ = ["MESSAGES_OF", "MavlinkSetup"]

#: message -> the outputs it carries
OUTPUTS_OF = {
    MSG_ATTITUDE_QUATERNION: ("quaternion", "gyro", "time"),
    MSG_ATTITUDE: ("euler", "gyro", "time"),
    HIGHRES_IMU: ("accel", "gyro", "mag", "temp", "time"),
}
#: output -> the message that carries it (gyro and time ride on the attitude messages)
MESSAGES_OF = {
    "quaternion": MSG_ATTITUDE_QUATERNION,
    "euler": MSG_ATTITUDE,
    "accel": HIGHRES_IMU,
    "mag": HIGHRES_IMU,
    "temp": HIGHRES_IMU,
}
_NAMES = {
    MSG_ATTITUDE_QUATERNION: "ATTITUDE_QUATERNION",
    MSG_ATTITUDE: "ATTITUDE",
    HIGHRES_IMU: "HIGHRES_IMU",
}
ACCEPTED, IN_PROGRESS = 0, 5


def _interval_us(hz: float) -> int:
    return max(1, round(1e6 / hz))


def _outputs(messages) -> tuple[str, ...]:
    names = {o for m in messages for o in OUTPUTS_OF.get(m, ())}
    return tuple(o for o in OUTPUTS if o in names)


class MavlinkSetup(DeviceSetup):
    """An autopilot's message rates, set as a ground station (see the module docstring)."""

    protocol = "mavlink"
    outputs = OUTPUTS
    save_note = (
        "rates set by command hold on this link until the autopilot reboots; the stored ones are "
        "parameters (ArduPilot SRn_ / MAVn_, PX4 MAV_n_RATE): set those with your ground station"
    )
    baud_note = (
        "it is the autopilot's serial-port parameter (ArduPilot SERIALn_BAUD): set it with your "
        "ground station and reboot"
    )
    timeout = 0.5
    retries = 2
    #: seconds to wait for the autopilot's first message (it sends a HEARTBEAT at 1 Hz)
    listen_s = 1.2

    def __init__(self, link) -> None:
        super().__init__(link)
        self.target: tuple[int, int] | None = None
        self.version = 1
        self.autopilot: int | None = None
        self.seen: set[int] = set()
        self._seq = 0
        self._main: int | None = None

    @classmethod
    def nearest_rate(cls, hz: float) -> float:
        return 1e6 / _interval_us(hz)  # the interval is whole microseconds

    def _send(self, msgid: int, payload: bytes) -> bytes:
        self._seq = (self._seq + 1) & 0xFF
        return frame(msgid, payload, version=self.version, seq=self._seq)

    # -- the autopilot ------------------------------------------------------------------------
    def _listen(self, heartbeat_needed: bool = False) -> None:
        """Our HEARTBEAT, then the autopilot's first message (a HEARTBEAT, if needed)."""

        def first(buf):
            for m in split_messages(buf):
                self.seen.add(m.msgid)
                if m.msgid == HEARTBEAT:
                    kind, autopilot = decode_heartbeat(m.payload)
                    if kind == MAV_TYPE_GCS:
                        continue
                    self.autopilot = autopilot
                elif heartbeat_needed or m.msgid not in OUTPUTS_OF:
                    continue
                return m
            return None

        m = self.request(
            frame(HEARTBEAT, heartbeat(), version=1), first, "our HEARTBEAT", timeout=self.listen_s
        )
        self.target, self.version = (m.sysid, m.compid), m.version

    def _command(self, command: int, params, what: str) -> int | None:
        """COMMAND_LONG to the autopilot, resent with the confirmation count increased when no
        COMMAND_ACK comes: its MAV_RESULT, or None when it never came."""

        def ack(buf):
            for m in split_messages(buf):
                if m.msgid == COMMAND_ACK and (m.sysid, m.compid) == self.target:
                    acked, result = decode_command_ack(m.payload)
                    if acked == command:
                        return result
            return None

        for confirmation in range(1 + self.link.retries):
            payload = command_long(command, params, self.target, confirmation)
            try:
                result = self.request(self._send(COMMAND_LONG, payload), ack, what, retries=0)
            except NoAnswer:
                continue
            while result == IN_PROGRESS:  # the autopilot works on it: its final ack follows
                self.link.discard()
                result = self.link.expect(ack, 4 * self.link.timeout)
            return result
        return None

    # -- the hooks ------------------------------------------------------------------------------
    def apply(self, request: SetupRequest, report: SetupReport) -> None:
        self._listen()
        if request.rate is None and request.outputs is None:
            return
        if request.outputs is not None:
            wanted = sorted({MESSAGES_OF[o] for o in request.outputs if o in MESSAGES_OF})
        else:
            wanted = sorted(self.seen & set(OUTPUTS_OF)) or [MSG_ATTITUDE_QUATERNION]
        rate = request.rate if request.rate is not None else self._present_rate(wanted)
        self._main = MSG_ATTITUDE_QUATERNION if MSG_ATTITUDE_QUATERNION in wanted else MSG_ATTITUDE
        results = {}
        for msgid in wanted:
            results[msgid] = self._command(
                MAV_CMD_SET_MESSAGE_INTERVAL,
                [msgid, _interval_us(rate)],
                f"MAV_CMD_SET_MESSAGE_INTERVAL for {_NAMES[msgid]}",
            )
            if results[msgid] != ACCEPTED:
                break
        if all(r == ACCEPTED for r in results.values()) and len(results) == len(wanted):
            if request.outputs is not None:
                for msgid in sorted(set(OUTPUTS_OF) - set(wanted)):
                    self._command(
                        MAV_CMD_SET_MESSAGE_INTERVAL, [msgid, -1], f"stopping {_NAMES[msgid]}"
                    )
            report.rate, report.outputs = rate, _outputs(wanted)
            return
        self._fallback(rate, results, report)

    def _present_rate(self, wanted) -> float:
        for msgid in wanted:
            interval = self._interval(msgid)
            if interval and interval > 0:
                return 1e6 / interval
        raise DeviceRefused("mavlink: the autopilot did not tell its present rate: give --rate")

    def _fallback(self, rate: float, results: dict, report: SetupReport) -> None:
        said = ", ".join(
            f"{_NAMES[m]}: {'no COMMAND_ACK' if r is None else MAV_RESULT.get(r, r)}"
            for m, r in results.items()
        )
        hz = max(1, round(rate))
        self.link.send(
            self._send(
                REQUEST_DATA_STREAM,
                request_data_stream(MAV_DATA_STREAM_EXTRA1, hz, self.target, start=True),
            )
        )
        self.link.round_trips += 1  # answered by the stream itself
        self._main = MSG_ATTITUDE
        since = self.link.now()
        seen = self.link.confirm_rate(hz, since, timeout=3.0, select=self.stream_filter())
        if seen is None:
            raise DeviceRefused(
                f"mavlink: the autopilot took no rate: MAV_CMD_SET_MESSAGE_INTERVAL ({said}), "
                f"and ATTITUDE did not come at {hz} Hz after REQUEST_DATA_STREAM either"
            )
        report.rate, report.outputs = float(hz), _outputs([MSG_ATTITUDE])
        why = (
            "firmware older than ArduPilot 4.0?"
            if 3 in results.values()
            else "some autopilots do not acknowledge it on serial links"
        )
        report.notes.append(
            f"mavlink: MAV_CMD_SET_MESSAGE_INTERVAL was not taken ({said}; {why}): ATTITUDE "
            f"set to {format_rate(hz)} with REQUEST_DATA_STREAM (EXTRA1), seen in the stream; "
            "ATTITUDE_QUATERNION is not in its streams"
        )

    def stream_filter(self):
        if self._main is None:
            return None
        if self._main == MSG_ATTITUDE:
            return _is_attitude
        return _is_attitude_quaternion

    def _interval(self, msgid: int) -> int | None:
        """MAV_CMD_GET_MESSAGE_INTERVAL: the interval (µs; -1 off, 0 not available), or None."""

        def reply(buf):
            for m in split_messages(buf):
                if m.msgid == MESSAGE_INTERVAL and (m.sysid, m.compid) == self.target:
                    message_id, interval = decode_message_interval(m.payload)
                    if message_id == msgid:
                        return interval
                if m.msgid == COMMAND_ACK and (m.sysid, m.compid) == self.target:
                    command, result = decode_command_ack(m.payload)
                    if command == MAV_CMD_GET_MESSAGE_INTERVAL and result != ACCEPTED:
                        return False
            return None

        payload = command_long(MAV_CMD_GET_MESSAGE_INTERVAL, [msgid], self.target)
        try:
            got = self.request(self._send(COMMAND_LONG, payload), reply, "GET_MESSAGE_INTERVAL")
        except NoAnswer:
            return None
        return None if got is False else got

    def query(self) -> DeviceConfig:
        if self.target is None or self.autopilot is None:
            self._listen(heartbeat_needed=True)
        intervals = {m: self._interval(m) for m in OUTPUTS_OF}
        on = [m for m, i in intervals.items() if i is not None and i > 0]
        rate = next((1e6 / intervals[m] for m in (31, 30) if m in on), None)
        listed = ", ".join(
            f"{_NAMES[m]} {'unknown' if i is None else 'off' if i < 0 else f'{i} us'}"
            for m, i in intervals.items()
        )
        return DeviceConfig(
            rate=rate,
            outputs=_outputs(on),
            model=AUTOPILOTS.get(self.autopilot, f"autopilot {self.autopilot}"),
            details={"system/component": f"{self.target[0]}/{self.target[1]}", "intervals": listed},
        )


def _is_attitude(sample: Sample) -> bool:
    return sample.euler is not None


def _is_attitude_quaternion(sample: Sample) -> bool:
    return sample.euler is None
