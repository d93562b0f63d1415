"""JSON Lines and CSV text of a whole `SampleBatch` at once, column by column.

Each column is turned into text in one call (orjson when it is installed, the fast path of the
``fast`` extra; else the standard library), then split into one piece per sample, and the
lines are joined from the pieces. The text is byte for byte what `sample_record` + the
standard library's JSON encoder (JSONL) and `csv_row` + the csv module (CSV) write for the
same samples: floats are written as Python's ``repr`` writes them (orjson's few differences,
the exponent forms of numbers below 1e-4, are rewritten), values that are not finite become
``null`` (JSONL) or empty cells (CSV), absent values are left out (JSONL) or empty (CSV).
"""

from __future__ import annotations

import json
import re

import numpy as np

try:  # the fast path; the standard library gives the same bytes, slower
    import orjson
except ImportError:  # pragma: no cover - exercised by the fallback test's monkeypatch
    orjson = None

_STD = json.JSONEncoder(separators=(",", ":"), allow_nan=True).encode
_NAN = re.compile(rb"-?Infinity|NaN")
_BELOW_1E4 = re.compile(rb"0\.0000([1-9])([0-9]*)")
_SEP = b"\x00"  # never in JSON text of numbers, nor in a protocol name we write this way


def use_orjson() -> bool:
    """True when columns are written by orjson (installed and not switched off)."""
    return orjson is not None


def _fix(text: bytes) -> bytes:
    """orjson's text of numbers as ``repr`` writes them: 1e-7 -> 1e-07, and 0.000025 (a number
    in [1e-5, 1e-4)) -> 2.5e-05. Such numbers are rare: they are found with bytes.find (one
    fast scan each) and only their neighbourhood is looked at."""
    edits: list[tuple[int, int, bytes]] = []  # (start, end, replacement)
    i = text.find(b"e-")
    while i >= 0:
        if i + 3 >= len(text) or not 0x30 <= text[i + 3] <= 0x39:
            edits.append((i, i + 3, b"e-0" + text[i + 2 : i + 3]))
        i = text.find(b"e-", i + 3)
    i = text.find(b"0.0000")
    while i >= 0:
        match = _BELOW_1E4.match(text, i)
        if match is not None and not (i and 0x30 <= text[i - 1] <= 0x39):
            rest = match.group(2)
            digits = match.group(1) + (b"." + rest if rest else b"") + b"e-05"
            edits.append((i, match.end(), digits))
        i = text.find(b"0.0000", i + 6)
    if not edits:
        return text
    edits.sort()
    out, last = [], 0
    for start, end, new in edits:
        out += (text[last:start], new)
        last = end
    out.append(text[last:])
    return b"".join(out)


def dump(values: np.ndarray) -> bytes:
    """JSON text of a numeric array (1-D or 2-D), floats as ``repr``, NaN/inf as null."""
    arr = np.ascontiguousarray(values)
    if orjson is not None:
        return _fix(orjson.dumps(arr, option=orjson.OPT_SERIALIZE_NUMPY))
    return _std(arr)


def _std(arr: np.ndarray) -> bytes:
    text = _STD(arr.tolist()).encode()
    return _NAN.sub(b"null", text) if arr.dtype.kind == "f" else text


def rows(values: np.ndarray, null: bytes = b"null") -> list[bytes]:
    """The JSON text of each row of ``values``: "a,b,c" for a row of a 2-D array, "a" for a
    value of a 1-D array; a value that is not finite is written as ``null``."""
    if len(values) == 0:
        return []
    arr = np.ascontiguousarray(values)
    if orjson is None:
        text = _std(arr)
    else:  # orjson writes numbers under 1e-4 otherwise than repr: those rows are redone
        text = orjson.dumps(arr, option=orjson.OPT_SERIALIZE_NUMPY)
    if null != b"null" and b"null" in text:
        text = text.replace(b"null", null)
    out = text[2:-2].split(b"],[") if arr.ndim == 2 else text[1:-1].split(b",")
    if orjson is not None and arr.dtype.kind == "f":
        with np.errstate(invalid="ignore"):
            small = (np.abs(arr) < 1e-4) & (arr != 0)
        if arr.ndim == 2:
            small = small.any(axis=1)
        for i in np.flatnonzero(small).tolist():
            piece = _std(arr[i : i + 1])[1:-1]  # "[a,b]" of the row, or "a"
            if arr.ndim == 2:
                piece = piece[1:-1]
            out[i] = piece.replace(b"null", null) if null != b"null" else piece
    return out


def _assemble(template: bytes, cols: list[list[bytes]]) -> list[bytes]:
    """``template % row`` for each row of the columns."""
    return list(map(template.__mod__, zip(*cols, strict=True)))


def _merge(n: int, groups) -> bytes:
    """The lines of row groups ((row indices, lines), ...) joined in row order."""
    if len(groups) == 1:
        return b"".join(groups[0][1])
    out = np.empty(n, dtype=object)
    for index, lines in groups:
        out[index] = lines
    return b"".join(out.tolist())


# ----------------------------------------------------------------------------- JSON Lines


def _json(value) -> bytes:
    return json.dumps(value).encode().replace(b"%", b"%%")


def jsonl_text(batch, t: np.ndarray | None) -> bytes:
    """JSON Lines of ``batch`` (one `sample_record` per line); ``t`` s per sample or None."""
    n = len(batch)
    if n == 0:
        return b""
    fields: list[tuple[bytes, np.ndarray, np.ndarray | None]] = []  # (template, values, present)
    if batch.seq is not None:
        fields.append((b',"seq":%s', batch.seq, batch.seq != -1))
    if batch.device_t is not None:
        fields.append((b',"device_t":%s', batch.device_t, ~np.isnan(batch.device_t)))
    if batch.euler is not None:
        piece = b',"euler_deg":[%s],"euler_seq":' + _json(batch.euler_seq)
        with np.errstate(over="ignore"):  # a huge angle: inf, written as null
            degrees = batch.euler * (180.0 / np.pi)
        fields.append((piece, degrees, ~np.isnan(batch.euler[:, 0])))
    for key in ("accel", "gyro", "mag"):
        value = getattr(batch, key)
        if value is not None:
            fields.append((b',"' + key.encode() + b'":[%s]', value, ~np.isnan(value[:, 0])))
    if batch.temp_c is not None:
        fields.append((b',"temp_c":%s', batch.temp_c, ~np.isnan(batch.temp_c)))
    if batch.status is not None:
        fields.append((b',"status":%s', batch.status, batch.status != -1))
    head = b'{"protocol":' + _json(batch.protocol) + b',"q":[%s],"t":'
    base = [rows(batch.q)]
    if t is None:
        head += b"null"
    else:
        head += b"%s"
        base.append(rows(np.asarray(t, dtype=np.float64)))
    # rows are grouped by which optional fields they have (all of them, nearly always)
    present = np.column_stack([p for _, _, p in fields]) if fields else np.ones((n, 0), bool)
    if present.all():
        patterns, index = [np.ones(len(fields), bool)], [np.arange(n)]
    else:
        patterns, inverse = np.unique(present, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        index = [np.flatnonzero(inverse == k) for k in range(len(patterns))]
    groups = []
    for pattern, rows_at in zip(patterns, index, strict=True):
        whole = len(rows_at) == n
        template = head + b"".join(f[0] for f, on in zip(fields, pattern, strict=True) if on)
        cols = base if whole else [[c[i] for i in rows_at.tolist()] for c in base]
        for (_, values, _), on in zip(fields, pattern, strict=True):
            if on:
                cols.append(rows(values if whole else values[rows_at]))
        groups.append((rows_at, _assemble(template + b"}\n", cols)))
    return _merge(n, groups)


# ----------------------------------------------------------------------------- CSV


def csv_text(batch, t: np.ndarray | None, euler_deg: np.ndarray, margin_deg: np.ndarray) -> bytes:
    """CSV rows (no header) of ``batch`` in `orientbridge.output.csv_columns` order, given q's
    Euler angles (N, 3) and gimbal-lock margins (N,) in degrees."""
    n = len(batch)
    if n == 0:
        return b""
    nan = np.full(n, np.nan)

    def vec(value):
        """A vector column; one whose first component is NaN is absent: all its cells empty."""
        if value is None:
            return np.full((n, 3), np.nan)
        absent = np.isnan(value[:, 0])
        if absent.any() and not np.isnan(value[absent]).all():
            value = value.copy()
            value[absent] = np.nan
        return value

    first = np.column_stack((nan if t is None else np.asarray(t, dtype=np.float64),
                             nan if batch.device_t is None else batch.device_t))  # fmt: skip
    middle = np.column_stack((batch.q, euler_deg, margin_deg))
    with np.errstate(over="ignore"):  # a huge angle: inf, an empty cell
        device = None if batch.euler is None else batch.euler * (180.0 / np.pi)
    sensors = np.column_stack(
        (vec(device), vec(batch.accel), vec(batch.gyro), vec(batch.mag),
         nan if batch.temp_c is None else batch.temp_c)
    )  # fmt: skip
    cols = [rows(first, b""), _ints(batch.seq, n), rows(middle, b"")]
    if batch.euler is None:
        seq_cell = b""
    elif np.isnan(batch.euler[:, 0]).any():
        seq_cell = b"%s"
        cols.append(_blank([batch.euler_seq.encode()] * n, np.isnan(batch.euler[:, 0])))
    else:
        seq_cell = batch.euler_seq.encode().replace(b"%", b"%%")
    cols += [rows(sensors, b""), _ints(batch.status, n)]
    tail = batch.protocol.encode().replace(b"%", b"%%")
    template = b"%s,%s,%s," + seq_cell + b",%s,%s," + tail + b"\n"
    return b"".join(_assemble(template, cols))


def _ints(values: np.ndarray | None, n: int) -> list[bytes]:
    """Cells of an integer column (-1: absent, an empty cell)."""
    if values is None:
        return [b""] * n
    return _blank(rows(values), values == -1)


def _blank(column: list[bytes], absent: np.ndarray, fill: bytes = b"") -> list[bytes]:
    for i in np.flatnonzero(absent).tolist():
        column[i] = fill
    return column


def csv_safe(protocol: str, euler_seq: str | None) -> bool:
    """True when the text cells need no CSV quoting (else the csv module writes the rows)."""
    text = protocol + (euler_seq or "")
    return not any(c in text for c in ',"\r\n') and text == text.strip()


def records_text(records: list[dict]) -> bytes:
    """JSON Lines of `sample_record` objects (values already finite), as the standard
    library's compact encoder writes them."""
    if not records:
        return b""
    if orjson is None:
        return "".join(_STD_STRICT(r) + "\n" for r in records).encode()
    text = _fix(orjson.dumps(records))
    return text[1:-1].replace(b'},{"protocol":', b'}\n{"protocol":') + b"\n"


_STD_STRICT = json.JSONEncoder(separators=(",", ":"), allow_nan=False).encode
