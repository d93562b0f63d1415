"""`TransactionBus`: one Dynamixel bus's transactions on dynamixel-sdk, with retries.

The bottom layer of `orientbridge.dynamixel.bus.DynamixelBus`: the port's life cycle, one
instruction and its reply with bounded retries (timeouts and corrupt replies retried, the ERR
byte decoded into alert and error number, every outcome counted in `stats`), reads and writes of
single items, and the group transactions: Sync/Bulk Write, Sync/Bulk Read (keeping each reply's
ERR byte, which `GroupSyncRead` throws away).
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Mapping

from dynamixel_sdk import (
    COMM_NOT_AVAILABLE,
    COMM_PORT_BUSY,
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkWrite,
    GroupSyncWrite,
)

from orientbridge.dynamixel.errors import (
    BusError,
    CommunicationError,
    NotConfiguredError,
    ServoStatusError,
    StatusByte,
)
from orientbridge.dynamixel.models import ControlItem
from orientbridge.dynamixel.packets import StatusError as P2ErrorNumber
from orientbridge.dynamixel.port import UrlPortHandler
from orientbridge.dynamixel.replies import (
    DEFAULT_LATE_REPLY_S,
    MIN_STATUS_LEN,
    ReplyGuard,
    guarded_packet_handler,
)
from orientbridge.dynamixel.servo_state import WATCHDOG_UNIT_S, BusStats, ServoState

#: Most bytes a read is lengthened by so that a late reply cannot answer it.
MAX_PADDING = 16


class TransactionBus:
    """Transactions on one port through dynamixel-sdk's PacketHandler and group classes.

    ``port``: a device path or pyserial URL (``/dev/ttyUSB0``, ``dxlsim://?ids=1,2``).
    ``baudrate``: bits/s; ``protocol``: 1.0 or 2.0. ``retries``: extra attempts after a timeout
    or corrupt reply (bounded: an operation makes at most ``1 + retries`` attempts per ID).
    ``latency_ms``: the adapter latency for the SDK's reply timeout (None: the USB latency
    timer of the adapter; 1 ms for pyserial URLs; else 16 ms as the SDK). ``late_reply_s``: how
    long after its timeout a reply may still come (a reply is never taken for another request's
    meanwhile; see `orientbridge.dynamixel.replies`). ``port_handler``: use this PortHandler
    instead of opening a `UrlPortHandler` (for tests).
    """

    def __init__(
        self,
        port: str,
        baudrate: int = 1_000_000,
        protocol: float = 2.0,
        *,
        retries: int = 2,
        latency_ms: float | None = None,
        late_reply_s: float = DEFAULT_LATE_REPLY_S,
        port_handler=None,
    ):
        if float(protocol) not in (1.0, 2.0):
            raise ValueError(f"protocol must be 1.0 or 2.0, not {protocol!r}")
        if retries < 0:
            raise ValueError("retries must be >= 0")
        self.port_name = port
        self.baudrate = int(baudrate)
        self.protocol = float(protocol)
        self.retries = int(retries)
        self.latency_ms = latency_ms
        self.stats = BusStats()
        self.servos: dict[int, ServoState] = {}
        self.guard = ReplyGuard(self.protocol, late_reply_s)
        self._port = port_handler
        self._packet = guarded_packet_handler(self.protocol, self.guard)
        self._lock = threading.RLock()
        self._resync = False
        self._depth = 0  # operations nested in the one under way
        self._status_ok = StatusByte.decode(0, self.protocol)
        self._min_len = MIN_STATUS_LEN[2 if self.protocol >= 2.0 else 1]

    # --- lifecycle -------------------------------------------------------------------------------

    def open(self) -> TransactionBus:
        """Open the port at the bus baud rate. Raises PortOpenError with what went wrong."""
        if self._port is None:
            self._port = UrlPortHandler(self.port_name, latency_ms=self.latency_ms)
        if hasattr(self._port, "on_discard"):
            self._port.on_discard = self.guard.discarded
        if not self._port.is_open:
            self._port.baudrate = self.baudrate
            if not self._port.openPort():
                raise BusError(f"cannot open {self.port_name} at {self.baudrate} baud")
        return self

    def close(self) -> None:
        """Close the port. Torque is left as it is: call ``set_torque(ids, False)`` first."""
        if self._port is not None and self._port.is_open:
            self._port.closePort()

    def __enter__(self) -> TransactionBus:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._port is not None and self._port.is_open

    @property
    def port_handler(self):
        """The dynamixel-sdk PortHandler in use (a `UrlPortHandler` unless one was given)."""
        return self._port

    @property
    def packet_handler(self):
        """dynamixel-sdk's packet handler for the protocol, watched by `guard`."""
        return self._packet

    def _require_open(self) -> None:
        if not self.is_open:
            raise BusError(f"the bus on {self.port_name} is not open: call open() first")

    def _sync_counters(self) -> None:
        self.stats.stuffed_packets = getattr(self._port, "stuffed_packets", 0)
        c = self.guard.counters
        stats = self.stats
        stats.stale_replies, stats.wrong_length = c.stale, c.wrong_length
        stats.unexpected_id, stats.held_replies = c.unexpected_id, c.held

    # --- operations: one question, its retries, and a clean line around them ---------------------

    @contextlib.contextmanager
    def _operation(self, replies: Mapping[int, int] | None = None):
        """One operation: a request and its retries, or a group read and the single reads that
        make up for its misses (nested operations join the outer one).

        Before it starts, after a failed request, the line is drained until quiet (`_drain`).
        Before each request: if a reply that an earlier operation may still get late has the
        ``{ID: LEN}`` of one the request asks for, it waits until that reply came or can no
        longer come.
        """
        with self._lock:
            outer = self._depth == 0
            if outer:
                self._require_open()
                self.guard.begin_operation()
                if self._resync:
                    self._drain()
            if replies:
                self._wait_for_late(replies)
            self._depth += 1
            try:
                yield outer
            finally:
                self._depth -= 1
                self._sync_counters()

    def _longest_wait(self) -> float:
        """How long the bus may stay silent for a late reply: ``late_reply_s``, but while a
        servo's bus watchdog watches (torque on) at most a quarter of its timeout, so that
        waiting never stops the servos."""
        armed = [s.watchdog for s in self.servos.values() if s.watchdog and s.torque]
        longest = self.guard.late_reply_s
        if armed:
            longest = min(longest, 0.25 * WATCHDOG_UNIT_S * min(armed))
        return longest

    def _drain(self) -> None:
        """Read and drop bytes until none arrive for the adapter latency + 1 ms (at most
        `_longest_wait`); the late replies found are no longer outstanding."""
        port = self._port
        quiet_s = (getattr(port, "latency_ms", 16.0) + 1.0) / 1000.0
        now = time.monotonic()
        deadline = now + max(self._longest_wait(), quiet_s)
        last = now
        self.stats.drains += 1
        try:
            while now < deadline and now - last < quiet_s:
                data = port.readPort(256)
                if data:
                    self._discard(bytes(data))
                    last = now
                now = time.monotonic()
        finally:
            port.is_using = False
        self._resync = False

    def _wait_for_late(self, replies: Mapping[int, int]) -> None:
        """Hold the request back while a late reply of an earlier one could answer it (at most
        `_longest_wait`; cut short, ``stats.waits_cut_short`` counts it)."""
        port = self._port
        if self.guard.collides(replies) is None:
            return
        self.stats.late_waits += 1
        deadline = time.monotonic() + self._longest_wait()
        try:
            while self.guard.collides(replies) is not None:
                if time.monotonic() >= deadline:
                    self.stats.waits_cut_short += 1
                    return
                data = port.readPort(256)
                if data:
                    self._discard(bytes(data))
        finally:
            port.is_using = False

    def _discard(self, data: bytes) -> None:
        self.stats.drained_bytes += len(data)
        self.guard.discarded(data)

    def _attempt(self, call):
        """Run one SDK call; release the port's busy flag even if the call is interrupted.

        After an interrupted call (Ctrl-C, an exception inside the SDK) its reply may still be
        on the wire; the next operation first drains the line (and the reply guard refuses
        what comes later), so that stale reply is not taken for the next one's.
        """
        try:
            return call()
        except BaseException:
            self._resync = True
            raise
        finally:
            self._port.is_using = False

    def _transact(
        self,
        operation: str,
        dxl_id: int | None,
        call,
        *,
        check: bool = True,
        replies: Mapping[int, int] | None = None,
        attempts: int | None = None,
    ):
        """Run an SDK call returning ``(..., comm_result, error)`` with bounded retries, as one
        operation; ``replies`` is the ``{ID: LEN}`` of the status packet it asks for.

        Returns the call's result tuple. Raises CommunicationError after the last attempt and
        ServoStatusError (``check``) when the servo refuses the instruction. A CRC error reported
        by the servo (it saw a damaged instruction) is retried like a corrupt reply.
        """
        with self._operation(replies):
            result, status, out = COMM_RX_TIMEOUT, None, None
            for attempt in range(self.retries + 1 if attempts is None else attempts):
                if attempt:
                    self.stats.retries += 1
                self.stats.tx += 1
                self.stats.replies += 1
                try:
                    out = self._attempt(call)
                except BaseException:
                    self.stats.interrupted += 1
                    raise
                result, err = out[-2], out[-1]
                status = None
                if result == COMM_SUCCESS:
                    status = self._note_status(dxl_id, err)
                    if status.ok:
                        self.stats.rx_ok += 1
                        return out
                    self.stats.status_errors += 1
                    if self.protocol >= 2.0 and status.error == P2ErrorNumber.CRC:
                        continue
                    break
                self._count_failure(result)
                if result in (COMM_NOT_AVAILABLE, COMM_PORT_BUSY):
                    break
            if status is not None:  # the servo answered, refusing the instruction
                if check:
                    raise ServoStatusError(operation, dxl_id, status)
                return out
            self.stats.failures += 1
            raise CommunicationError(operation, dxl_id, result, attempt + 1)

    def _count_failure(self, result: int) -> None:
        """Count a reply that did not come right; the line is drained before the next
        operation."""
        if result == COMM_RX_TIMEOUT:
            self.stats.timeouts += 1
            self._resync = True
        elif result == COMM_RX_CORRUPT:
            self.stats.crc_errors += 1
            self._resync = True
        else:
            self.stats.not_sent += 1

    def _note_status(self, dxl_id: int | None, err: int) -> StatusByte:
        if err == 0:  # the common case, without building a StatusByte
            if dxl_id is not None and dxl_id in self.servos:
                self.servos[dxl_id].alert = False
            return self._status_ok
        status = StatusByte.decode(err, self.protocol)
        if status.alert:
            self.stats.alerts += 1
        if dxl_id is not None and dxl_id in self.servos:
            self.servos[dxl_id].alert = status.alert
        return status

    def _padding(self, reads: Mapping[int, tuple[int, int]]) -> tuple[int, int]:
        """``(extra, before)``: read ``extra`` more bytes, ``before`` of them in front of the
        address, so that no reply that an earlier operation may still get late answers the
        reads ``{ID: (address, length)}`` (one length for all: a Sync Read's). Within each
        servo's control table, at most `MAX_PADDING`; when no length avoids them all, it waits
        for them instead (`_wait_for_late`) and reads as asked."""
        lengths = {i: n for i, (_, n) in reads.items()}
        if self.guard.padding(lengths, 0) == 0:  # nothing in the way (the common case)
            return 0, 0
        after = before = MAX_PADDING
        for dxl_id, (address, length) in reads.items():
            state = self.servos.get(dxl_id)
            end = state.table_end if state is not None else address + length
            after = min(after, max(0, end - address - length))
            before = min(before, address)
        extra = self.guard.padding(lengths, min(MAX_PADDING, after + before))
        if extra is None:
            self._wait_for_late({i: n + self._min_len for i, n in lengths.items()})
            return 0, 0
        if extra:
            self.stats.padded_reads += 1
        return extra, max(0, extra - after)

    def _read_block(self, dxl_id: int, address: int, length: int, operation: str) -> bytes:
        """``length`` bytes from ``address``, by one read (a few bytes longer when a late reply
        to an earlier request could otherwise answer it)."""
        with self._operation():
            extra, before = self._padding({dxl_id: (address, length)})
            start, n = address - before, length + extra
            out = self._transact(
                operation,
                dxl_id,
                lambda: self._packet.readTxRx(self._port, dxl_id, start, n),
                replies={dxl_id: n + self._min_len},
            )
            data = bytes(out[0])
            if len(data) < n:  # the guard lets no shorter reply through; never trust one
                raise CommunicationError(operation, dxl_id, COMM_RX_CORRUPT, 1)
            return data[before : before + length]

    def _read(self, dxl_id: int, item: ControlItem, operation: str) -> int:
        data = self._read_block(dxl_id, item.address, item.size, operation)
        return item.decode(int.from_bytes(data, "little"))

    def _write(self, dxl_id: int, item: ControlItem, value: int, operation: str) -> None:
        data = list(item.encode(int(value)))
        state = self.servos.get(dxl_id)
        if state is not None and state.status_return_level < 2:
            # Status Return Level 0/1: writes get no reply.
            with self._operation():
                self.stats.tx += 1
                self._attempt(
                    lambda: self._packet.writeTxOnly(
                        self._port, dxl_id, item.address, item.size, data
                    )
                )
            return
        self._transact(
            operation,
            dxl_id,
            lambda: self._packet.writeTxRx(self._port, dxl_id, item.address, item.size, data),
            replies={dxl_id: self._min_len},
        )

    # --- servos and items ------------------------------------------------------------------------

    def ping(self, dxl_id: int) -> int:
        """Ping ``dxl_id``; returns its model number. CommunicationError if it never answers."""
        # P2: model number and firmware; P1 pings, then reads the model number (2 bytes)
        replies = {dxl_id: 7} if self.protocol >= 2.0 else {dxl_id: self._min_len}
        out = self._transact(
            "ping",
            dxl_id,
            lambda: self._packet.ping(self._port, dxl_id),
            check=False,
            replies=replies,
        )
        return int(out[0])

    def servo(self, dxl_id: int) -> ServoState:
        """The state of an added servo; NotConfiguredError if ``add_servo`` was not called."""
        try:
            return self.servos[dxl_id]
        except KeyError:
            raise NotConfiguredError(
                f"ID {dxl_id} was not added to the bus: call add_servo({dxl_id}) first"
            ) from None

    def read_item(self, dxl_id: int, role: str) -> int:
        """Read one control-table item by role (``"present_temperature"``...), signed if so."""
        state = self.servo(dxl_id)
        return self._read(dxl_id, state.model.item(role), f"read {role}")

    def _write_role(self, state: ServoState, role: str, value: int) -> None:
        if role != "status_return_level":
            self._write(state.dxl_id, state.model.item(role), value, f"write {role}")
            return
        # The servo answers this write according to the level it sets.
        before, state.status_return_level = state.status_return_level, int(value)
        try:
            self._write(state.dxl_id, state.model.item(role), value, f"write {role}")
        except BaseException:
            state.status_return_level = before
            raise

    # --- group transactions ----------------------------------------------------------------------

    def _sync_write_raw(self, values: Mapping[int, int], item_of, operation: str) -> None:
        """One Sync Write per distinct (address, size); P2 Bulk Write when they differ."""
        self._require_open()
        groups: dict[tuple[int, int], dict[int, tuple[ControlItem, int]]] = {}
        for dxl_id, value in values.items():
            item = item_of(self.servo(dxl_id).model)
            groups.setdefault((item.address, item.size), {})[dxl_id] = (item, value)
        with self._lock:  # no reply to wait for: no drain first
            if len(groups) > 1 and self.protocol >= 2.0:
                writer = GroupBulkWrite(self._port, self._packet)
                for members in groups.values():
                    for dxl_id, (item, value) in members.items():
                        writer.addParam(dxl_id, item.address, item.size, list(item.encode(value)))
                self._send_group(writer, operation)
                return
            for (address, size), members in groups.items():
                writer = GroupSyncWrite(self._port, self._packet, address, size)
                for dxl_id, (item, value) in members.items():
                    writer.addParam(dxl_id, list(item.encode(value)))
                self._send_group(writer, operation)

    def _send_group(self, writer, operation: str) -> None:
        self.stats.tx += 1
        self.stats.sync_writes += 1
        result = self._attempt(writer.txPacket)
        self._sync_counters()
        if result != COMM_SUCCESS:
            self.stats.failures += 1
            raise CommunicationError(operation, None, result, 1)

    def read_items(self, requests: Mapping[int, str]) -> dict[int, int]:
        """One item per servo, e.g. ``{1: "present_position", 2: "present_temperature"}``, as
        signed raw values in one transaction: Sync Read when every servo is the same model and
        every item has the same address and size (P2), Bulk Read when models or items differ
        (P2, or a P1 bus of MX servos), one read per servo otherwise (P1 AX). Missing IDs are
        retried one by one (bounded), then left out and counted in ``stats.read_misses``."""
        ids = list(requests)
        items = {i: self.servo(i).model.item(requests[i]) for i in ids}
        values: dict[int, int] = {}
        if not ids:
            return values
        distinct = {(it.address, it.size) for it in items.values()}
        models = {self.servos[i].model.number for i in ids}
        with self._operation():  # the single reads ask what the group read asked
            if self.protocol >= 2.0 and len(ids) > 1:
                values = self._group_read(ids, items, bulk=len(distinct) > 1 or len(models) > 1)
            elif (
                self.protocol < 2.0
                and len(ids) > 1
                and all(self.servos[i].model.name.startswith("MX") for i in ids)
            ):
                values = self._group_read(ids, items, bulk=True)
            # Singles, and the retries of the IDs the group read missed.
            for dxl_id in ids:
                if dxl_id in values:
                    continue
                try:
                    values[dxl_id] = self._read(dxl_id, items[dxl_id], f"read {requests[dxl_id]}")
                except (CommunicationError, ServoStatusError):
                    self.stats.read_misses += 1
        return {i: values[i] for i in ids if i in values}

    def _group_read(self, ids, items, *, bulk: bool) -> dict[int, int]:
        """One Sync/Bulk Read through the SDK's packet handler, keeping each reply's ERR byte.

        (``GroupSyncRead`` runs exactly these calls but throws the ERR byte away, and with it the
        alert bit.) Every item is read a few bytes longer when a late reply to an earlier
        request could otherwise answer it. Returns the values of the IDs that answered right.
        """
        ph, port = self._packet, self._port
        extra, before = self._padding({i: (items[i].address, items[i].size) for i in ids})
        sizes = {i: items[i].size + extra for i in ids}
        starts = {i: items[i].address - before for i in ids}
        if bulk and self.protocol >= 2.0:
            param = []
            for i in ids:
                address, n = starts[i], sizes[i]
                param += [i, address & 0xFF, address >> 8, n & 0xFF, n >> 8]
            tx = lambda: ph.bulkReadTx(port, param, len(param), False)  # noqa: E731
        elif bulk:
            param = []
            for i in ids:
                param += [sizes[i], i, starts[i]]
            tx = lambda: ph.bulkReadTx(port, param, len(param))  # noqa: E731
        else:
            address, n = starts[ids[0]], sizes[ids[0]]
            tx = lambda: ph.syncReadTx(port, address, n, list(ids), len(ids), False)  # noqa: E731
        values: dict[int, int] = {}
        stats = self.stats
        stats.tx += 1
        stats.replies += len(ids)
        if bulk:
            stats.bulk_reads += 1
        else:
            stats.sync_reads += 1
        counted = 0
        try:
            result = tx()
            if result != COMM_SUCCESS:
                for _ in ids:
                    self._count_failure(result)
                counted = len(ids)
                return values
            for i in ids:
                size = items[i].size
                self.guard.expect_from(i)
                data, result, err = ph.readRx(port, i, sizes[i])
                counted += 1
                if result != COMM_SUCCESS:
                    self._count_failure(result)
                    continue
                status = self._note_status(i, err)
                if not status.ok:
                    stats.status_errors += 1
                    continue
                if len(data) < sizes[i]:  # the guard lets no shorter reply through
                    stats.crc_errors += 1
                    continue
                stats.rx_ok += 1
                raw = bytes(data[before : before + size])
                values[i] = items[i].decode(int.from_bytes(raw, "little"))
        except BaseException:
            stats.interrupted += len(ids) - counted
            self._resync = True
            raise
        finally:
            port.is_using = False
        if len(values) < len(ids):
            stats.retries += 1  # the missing ones are retried one by one
        return values
