"""The Xsens Xbus wire format, both ways: frame layout and checksum, message and data ids, and the
MTData2 items (``DataID u16 | size u8 | value``) with their decoders.

Frame: ``FA | BID | MID | LEN | DATA[LEN] | CHK``; LEN = 0xFF announces an extended frame whose
length follows as a big-endian u16 (at most 2048). Every byte after the 0xFA preamble, CHK
included, sums to 0 mod 256. MTData2 (MID 0x36) DATA is a list of ``DataID u16 | size u8 | value``
items, all big-endian. Values of a floating item are float32, fp12.20 (i32 / 2^20), fp16.32
(4-byte fraction, then 2-byte signed integer) or float64: the width comes from the size byte (real
firmware mislabels the precision bits); the precision bits only tell float32 from fp12.20.
"""

from __future__ import annotations

import operator
import struct

PREAMBLE = 0xFA
MASTER_BID = 0xFF
MTDATA2 = 0x36
MAX_EXT_LEN = 2048

#: message ids of the frames a device sends besides MTData2 (counted in `XsensParser.messages`)
MESSAGE_NAMES = {
    0x01: "DeviceID",
    0x03: "InitMTResults",
    0x0D: "Configuration",
    0x11: "GoToMeasurementAck",
    0x13: "FirmwareRev",
    0x31: "GoToConfigAck",
    0x3E: "WakeUp",
    0x42: "Error",
    0x8F: "StringOutputTypeAck",
    0xC1: "OutputConfigurationAck",
}

# Data identifiers (group | type; the low nibble holds the coordinate frame and precision bits)
TEMPERATURE = 0x0810
PACKET_COUNTER = 0x1020
SAMPLE_TIME_FINE = 0x1060
SAMPLE_TIME_COARSE = 0x1070
QUATERNION = 0x2010
ROTATION_MATRIX = 0x2020
EULER_ANGLES = 0x2030
BARO_PRESSURE = 0x3010
DELTA_V = 0x4010
ACCELERATION = 0x4020
FREE_ACCELERATION = 0x4030
RATE_OF_TURN = 0x8020
DELTA_Q = 0x8030
MAGNETIC_FIELD = 0xC020
STATUS_BYTE = 0xE010
STATUS_WORD = 0xE020

#: (world, body) by coordinate bits: NED/NWU change only the local (world) frame; the sensor
#: frame S (x, y, z of the housing, z up when it lies flat) stays, so the body is "FLU" in all
FRAMES = {0x0: ("ENU", "FLU"), 0x4: ("NED", "FLU"), 0x8: ("NWU", "FLU")}
FRAME_BITS = {"ENU": 0x0, "NED": 0x4, "NWU": 0x8}

#: floating items and their component counts
_COMPONENTS = {
    TEMPERATURE: 1,
    QUATERNION: 4,
    ROTATION_MATRIX: 9,
    EULER_ANGLES: 3,
    DELTA_V: 3,
    ACCELERATION: 3,
    FREE_ACCELERATION: 3,
    RATE_OF_TURN: 3,
    DELTA_Q: 4,
    MAGNETIC_FIELD: 3,
}
#: StatusWord clipping flags, bit -> name
CLIP_FLAGS = {8: "acc_x", 9: "acc_y", 10: "acc_z", 11: "gyr_x", 12: "gyr_y", 13: "gyr_z", 14: "mag"}

_F32 = {n: struct.Struct(f">{n}f") for n in set(_COMPONENTS.values())}
_I32 = {n: struct.Struct(f">{n}i") for n in set(_COMPONENTS.values())}
_F64 = {n: struct.Struct(f">{n}d") for n in set(_COMPONENTS.values())}
_FP1632 = struct.Struct(">Ih")
_HEAD = struct.Struct(">HB")
_EXT = struct.Struct(">H")


def floats(
    data_id: int, raw: bytes | bytearray | memoryview, count: int
) -> tuple[float, ...] | None:
    """Decode ``count`` floating values of one item by its size; None if the size does not fit."""
    size = len(raw)
    if count == 0 or size % count:
        return None
    width = size // count
    if width == 4:
        if data_id & 0x3 == 1:
            return tuple(v / 1048576.0 for v in _I32[count].unpack(raw))
        return _F32[count].unpack(raw)
    if width == 8:
        return _F64[count].unpack(raw)
    if width == 6:
        out = []
        for k in range(0, size, 6):
            frac, whole = _FP1632.unpack_from(raw, k)
            out.append(whole + frac / 4294967296.0)
        return tuple(out)
    return None


#: MTData2 item types decoded into a sample, by the key `build_sample` reads them under
FLOAT_KEYS = {
    QUATERNION: "q",
    ROTATION_MATRIX: "matrix",
    EULER_ANGLES: "euler",
    ACCELERATION: "accel",
    RATE_OF_TURN: "gyro",
    MAGNETIC_FIELD: "mag",
    TEMPERATURE: "temp",
    FREE_ACCELERATION: "free_accel",
    DELTA_V: "delta_v",
    DELTA_Q: "delta_q",
}
UINT_KEYS = {
    PACKET_COUNTER: "seq",
    SAMPLE_TIME_FINE: "stf",
    STATUS_WORD: "status",
    STATUS_BYTE: "status_byte",
    BARO_PRESSURE: "pressure",
}


def extract_fields(data) -> dict[str, tuple] | None:
    """Decode an MTData2 payload into ``{key: (value, frame bits)}``; None if items overrun it.

    The first item of each type counts; unknown items and values whose size does not fit are
    skipped.
    """
    fields: dict[str, tuple] = {}
    k, n = 0, len(data)
    while k < n:
        if k + 3 > n:
            return None
        data_id, size = _HEAD.unpack_from(data, k)
        k += 3
        if k + size > n:
            return None
        base = data_id & 0xFFF0
        key = FLOAT_KEYS.get(base)
        if key is not None:
            if key not in fields:
                values = floats(data_id, data[k : k + size], _COMPONENTS[base])
                if values is not None:
                    fields[key] = (values, data_id & 0xC)
        else:
            key = UINT_KEYS.get(base)
            if key is not None and key not in fields and 0 < size <= 8:
                fields[key] = (int.from_bytes(data[k : k + size], "big"), 0)
        k += size
    return fields


class Layout:
    """A compiled MTData2 output configuration: one struct for a whole payload of known items.

    `fields` returns the same mapping as `extract_fields` for a payload with exactly this item
    sequence, or None when the payload's item headers differ (another configuration).
    """

    def __init__(self, data) -> None:
        fmt, header_at, header_values, plan = [">"], [], [], []
        index, k, seen = 0, 0, set()
        while k < len(data):
            data_id, size = _HEAD.unpack_from(data, k)
            fmt.append("HB")
            header_at += [index, index + 1]
            header_values += [data_id, size]
            index += 2
            base = data_id & 0xFFF0
            key = FLOAT_KEYS.get(base) or UINT_KEYS.get(base)
            count = _COMPONENTS.get(base, 0)
            width = size // count if count and size % count == 0 else 0
            if key in seen:
                key = None
            if key in FLOAT_KEYS.values() and width in (4, 6, 8):
                if width == 6:
                    fmt.append("Ih" * count)
                    plan.append((key, index, 2 * count, _fp1632, data_id & 0xC))
                    index += 2 * count
                else:
                    fixed = width == 4 and data_id & 0x3 == 1
                    fmt.append(f"{count}{'i' if fixed else ('f' if width == 4 else 'd')}")
                    plan.append((key, index, count, _fp1220 if fixed else None, data_id & 0xC))
                    index += count
            elif key in UINT_KEYS.values() and size in (1, 2, 4, 8):
                fmt.append({1: "B", 2: "H", 4: "I", 8: "Q"}[size])
                plan.append((key, index, 0, None, 0))
                index += 1
            else:
                fmt.append(f"{size}s")
                index += 1
                key = None
            if key is not None:
                seen.add(key)
            k += 3 + size
        self.size = k
        self._struct = struct.Struct("".join(fmt))
        self._headers = operator.itemgetter(*header_at)
        self._header_values = tuple(header_values)
        self._plan = tuple(plan)

    def fields(self, buf, offset: int = 0) -> dict[str, tuple] | None:
        values = self._struct.unpack_from(buf, offset)
        if self._headers(values) != self._header_values:
            return None
        out = {}
        for key, at, count, convert, bits in self._plan:
            if count == 0:
                out[key] = (values[at], 0)
            elif convert is None:
                out[key] = (values[at : at + count], bits)
            else:
                out[key] = (convert(values[at : at + count]), bits)
        return out


def _fp1220(raw) -> tuple[float, ...]:
    return tuple(v / 1048576.0 for v in raw)


def _fp1632(raw) -> tuple[float, ...]:
    return tuple(raw[k + 1] + raw[k] / 4294967296.0 for k in range(0, len(raw), 2))


def compile_layout(data) -> Layout | None:
    """The `Layout` of an MTData2 payload, or None if its items overrun it."""
    if extract_fields(data) is None:
        return None
    layout = Layout(data)
    return layout if layout.size == len(data) else None


def checksum(body: bytes) -> int:
    """The CHK byte that makes ``sum(body) + CHK`` = 0 mod 256 (body: BID..DATA)."""
    return -sum(body) & 0xFF


def xbus_frame(mid: int, data: bytes = b"", bid: int = MASTER_BID) -> bytes:
    """A complete Xbus frame; payloads over 254 bytes use the extended length."""
    if len(data) > MAX_EXT_LEN:
        raise ValueError(f"Xbus payload of {len(data)} bytes exceeds {MAX_EXT_LEN}")
    if len(data) < 0xFF:
        body = bytes((bid, mid, len(data))) + data
    else:
        body = bytes((bid, mid, 0xFF)) + _EXT.pack(len(data)) + data
    return bytes((PREAMBLE,)) + body + bytes((checksum(body),))


def item(data_id: int, value: bytes) -> bytes:
    """One MTData2 item."""
    return _HEAD.pack(data_id, len(value)) + value
