"""JSON Lines and CSV text of a whole `SampleBatch` at once, a few thousand rows at a time.

The rows are laid out for `orientbridge.output.rowtext`: the numbers of a block of rows are
written by one call (orjson when it is installed, else the standard library) and the keys,
brackets and text cells put in place around them. Layouts it cannot write (a text cell that
differs from row to row, a sequence number beyond 1e15) are written column by column instead
(`rows` + `weave`). The text is byte for byte what `sample_record` + the standard library's
JSON encoder (JSONL) and `csv_row` + the csv module (CSV) write for the same samples: floats
are written as Python's ``repr`` writes them (orjson's few differences, the exponent forms
of numbers below 1e-4, are rewritten), values that are not finite become ``null`` (JSONL) or
empty cells (CSV), absent values are left out (JSONL) or empty (CSV).
"""

from __future__ import annotations

import json

import numpy as np

from orientbridge.output import rowtext

try:  # the fast path; the standard library gives the same bytes, slower
    import orjson
except ImportError:  # pragma: no cover - exercised by the fallback test's monkeypatch
    orjson = None


_fix = rowtext.as_repr  # orjson's text of numbers as repr writes them
_std = rowtext.std_dumps  # the standard library's text of numbers, not-finite ones as null


def rows(values: np.ndarray, null: bytes = b"null") -> list[bytes]:
    """The JSON text of each row of ``values``: "a,b,c" for a row of a 2-D array, "a" for a
    value of a 1-D array; a value that is not finite is written as ``null``."""
    if len(values) == 0:
        return []
    arr = np.ascontiguousarray(values)
    if orjson is None:
        text = _std(arr)
    else:  # orjson writes numbers under 1e-4 otherwise than repr: those rows are redone
        text = rowtext.orjson_dumps(arr)
    if null != b"null" and arr.dtype.kind == "f" and b"null" in text:
        text = text.replace(b"null", null)
    if arr.ndim == 2:  # "[[a,b],[c,d]]": split, then the brackets off the ends
        out = text.split(b"],[")
        out[0] = out[0][2:]
        out[-1] = out[-1][:-2]
    else:
        out = text.split(b",")
        out[0] = out[0][1:]
        out[-1] = out[-1][:-1]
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


def weave(n: int, parts: list) -> list[bytes]:
    """The pieces of ``n`` rows in order, ready for ``b"".join``: ``parts`` alternate constant
    bytes (written in every row) and columns (a list of ``n`` pieces each), constants first
    and last. One list built with slice assignments: no Python code runs per row."""
    consts = [b"" if c is None else c for c in parts[0::2]]
    cols = parts[1::2]
    k = len(cols)
    if k == 0:
        return [consts[0]] * n
    between = consts[-1] + consts[0]  # the end of a row and the start of the next, at once
    out: list[bytes] = [between] * (2 * k * n + 1)
    out[0] = consts[0]
    for j, col in enumerate(cols):
        out[1 + 2 * j :: 2 * k] = col
        if 0 < j + 1 < k and consts[j + 1] != between:
            out[2 + 2 * j :: 2 * k] = [consts[j + 1]] * n
    out[-1] = consts[-1]
    return out


def _merge(n: int, groups) -> list:
    """The lines of row groups ((row indices, pieces of text), ...) in row order, as pieces."""
    if len(groups) == 1:
        return groups[0][1]
    out = np.empty(n, dtype=object)
    for index, pieces in groups:  # JSON text holds no raw newline: split at the line ends
        out[index] = b"".join(pieces).split(b"\n")[:-1]
    return [b"\n".join(out.tolist()), b"\n"]


def _jsonl_layout(head: bytes, q, times, fields) -> tuple | None:
    """(glue, cells) of JSON Lines for `rowtext.lines`, or None when it cannot write them;
    ``fields``: (text before, values, text after) of the optional fields present."""
    glue, cells = [head], [rowtext.Cell(q)]
    pending = b'],"t":'
    if times is None:
        pending += b"null"
    else:
        glue.append(pending)
        cells.append(rowtext.Cell(times))
        pending = b""
    for before, values, after in fields:
        glue.append(pending + before)
        integer = values.dtype.kind in "iu"
        cells.append(rowtext.Cell(values.astype(np.float64) if integer else values, integer))
        pending = after
    glue.append(pending + b"}\n")
    return (glue, cells) if rowtext.fits(glue, cells, False) else None


# ----------------------------------------------------------------------------- JSON Lines


def _json(value) -> bytes:
    return json.dumps(value).encode()


def _parts() -> list:
    """A row layout being built: constants and columns alternating (see `weave`)."""
    return [b""]


def _const(parts: list, text: bytes) -> None:
    parts[-1] += text


def _column(parts: list, pieces: list[bytes]) -> None:
    parts += [pieces, b""]


#: Rows turned into text at a time: the pieces of a few thousand rows stay in the CPU's caches
#: while they are joined (a whole chunk's are 30 % slower).
TEXT_ROWS = 2048


def _sliced(text_of, batch, *columns) -> bytes:
    """``text_of(batch, *columns)`` (pieces of text) computed `TEXT_ROWS` rows at a time,
    joined once."""
    n = len(batch)
    if n <= TEXT_ROWS:
        return b"".join(text_of(batch, *columns))
    out = []
    for a in range(0, n, TEXT_ROWS):
        part = slice(a, a + TEXT_ROWS)
        out += text_of(batch.take(part), *(c if c is None else c[part] for c in columns))
    return b"".join(out)


def jsonl_text(batch, t: np.ndarray | None) -> bytes:
    """JSON Lines of ``batch`` (one `sample_record` per line); ``t`` s per sample or None."""
    return _sliced(_jsonl_text, batch, t)


def _jsonl_text(batch, t: np.ndarray | None) -> list:
    n = len(batch)
    if n == 0:
        return []
    # (text before, values, present, text after) of the optional fields, in JSONL_KEYS order
    fields: list[tuple[bytes, np.ndarray, np.ndarray, bytes]] = []
    if batch.seq is not None:
        fields.append((b',"seq":', batch.seq, batch.seq != -1, b""))
    if batch.device_t is not None:
        fields.append((b',"device_t":', batch.device_t, ~np.isnan(batch.device_t), b""))
    if batch.euler is not None:
        with np.errstate(over="ignore"):  # a huge angle: inf, written as null
            degrees = batch.euler * (180.0 / np.pi)
        after = b'],"euler_seq":' + _json(batch.euler_seq)
        fields.append((b',"euler_deg":[', degrees, ~np.isnan(batch.euler[:, 0]), after))
    for key in ("accel", "gyro", "mag"):
        value = getattr(batch, key)
        if value is not None:
            fields.append((b',"' + key.encode() + b'":[', value, ~np.isnan(value[:, 0]), b"]"))
    if batch.temp_c is not None:
        fields.append((b',"temp_c":', batch.temp_c, ~np.isnan(batch.temp_c), b""))
    if batch.status is not None:
        fields.append((b',"status":', batch.status, batch.status != -1, b""))
    head = b'{"protocol":' + _json(batch.protocol) + b',"q":['
    times = None if t is None else np.asarray(t, dtype=np.float64)
    # rows are grouped by which optional fields they have (the same in all rows, nearly always)
    fields = [f for f in fields if f[2].any()]  # a field no row has is left out
    mixed = [k for k, f in enumerate(fields) if not f[2].all()]
    if not mixed:
        patterns, index = [np.ones(len(fields), bool)], [None]
    else:
        code = np.zeros(n, dtype=np.int64)  # which of the mixed fields a row has, as bits
        for bit, k in enumerate(mixed):
            code |= fields[k][2].astype(np.int64) << bit
        codes = np.flatnonzero(np.bincount(code, minlength=1 << len(mixed))).tolist()
        patterns, index = [], []
        for c in codes:
            pattern = np.ones(len(fields), bool)
            for bit, k in enumerate(mixed):
                pattern[k] = bool(c >> bit & 1)
            patterns.append(pattern)
            index.append(np.flatnonzero(code == c))
    groups = []
    for pattern, rows_at in zip(patterns, index, strict=True):

        def pick(values, rows_at=rows_at):
            return values if rows_at is None else values[rows_at]

        layout = _jsonl_layout(head, pick(batch.q), None if times is None else pick(times),
                               [(f[0], pick(f[1]), f[3]) for f, on in
                                zip(fields, pattern.tolist(), strict=True) if on])  # fmt: skip
        if layout is not None:
            groups.append((rows_at, rowtext.line_pieces(*layout, False, orjson is not None)))
            continue
        parts = _parts()
        _const(parts, head)
        _column(parts, rows(pick(batch.q)))
        _const(parts, b'],"t":')
        if times is None:
            _const(parts, b"null")
        else:
            _column(parts, rows(pick(times)))
        for (before, values, _, after), on in zip(fields, pattern.tolist(), strict=True):
            if on:
                _const(parts, before)
                _column(parts, rows(pick(values)))
                _const(parts, after)
        _const(parts, b"}\n")
        count = n if rows_at is None else len(rows_at)
        groups.append((rows_at, weave(count, parts)))
    return _merge(n, groups)


# ----------------------------------------------------------------------------- CSV


def csv_text(batch, t: np.ndarray | None, euler_deg: np.ndarray, margin_deg: np.ndarray) -> bytes:
    """CSV rows (no header) of ``batch`` in `orientbridge.output.csv_columns` order, given q's
    Euler angles (N, 3) and gimbal-lock margins (N,) in degrees."""
    return _sliced(_csv_text, batch, t, euler_deg, margin_deg)


def _csv_text(batch, t, euler_deg, margin_deg) -> list:
    n = len(batch)
    if n == 0:
        return []

    def vec(value):
        """A vector column; one whose first component is NaN is absent: all its cells empty."""
        if value is None:
            return None
        absent = np.isnan(value[:, 0])
        if absent.any() and not np.isnan(value[absent]).all():
            value = value.copy()
            value[absent] = np.nan
        return value

    with np.errstate(over="ignore"):  # a huge angle: inf, an empty cell
        device = None if batch.euler is None else batch.euler * (180.0 / np.pi)
    if batch.euler is None:
        euler_seq = b""
    elif np.isnan(batch.euler[:, 0]).any():
        euler_seq = _blank([batch.euler_seq.encode()] * n, np.isnan(batch.euler[:, 0]))
    else:
        euler_seq = batch.euler_seq.encode()
    cells = [  # (kind, values or None, number of cells): "f" floats, "i" integers, "s" text
        ("f", t, 1), ("f", batch.device_t, 1), ("i", batch.seq, 1), ("f", batch.q, 4),
        ("f", euler_deg, 3), ("f", margin_deg, 1), ("s", euler_seq, 1), ("f", vec(device), 3),
        ("f", vec(batch.accel), 3), ("f", vec(batch.gyro), 3), ("f", vec(batch.mag), 3),
        ("f", batch.temp_c, 1), ("i", batch.status, 1), ("s", batch.protocol.encode(), 1),
    ]  # fmt: skip
    if isinstance(euler_seq, bytes):  # the same text cells in every row
        layout = _csv_layout(cells)
        if layout is not None:
            return rowtext.line_pieces(*layout, True, orjson is not None)
    segments: list = []  # bytes (constant cells) or a column of pieces, comma-separated
    run: list[np.ndarray] = []  # adjacent present float cells, written in one call
    for kind, values, count in cells:
        if kind == "f" and values is not None:
            run.append(values)
            continue
        if run:
            block = run[0] if len(run) == 1 else np.column_stack(run)
            segments.append(rows(np.asarray(block, dtype=np.float64), b""))
            run = []
        if values is None:  # absent: empty cells
            segments.append(b"," * (count - 1))
        elif kind == "i":
            segments.append(_ints(values, n))
        else:
            segments.append(values)
    parts = _parts()
    for k, segment in enumerate(segments):
        if k:
            _const(parts, b",")
        if isinstance(segment, bytes):
            _const(parts, segment)
        else:
            _column(parts, segment)
    _const(parts, b"\n")
    return weave(n, parts)


def _csv_layout(cells) -> tuple | None:
    """(glue, cells) of CSV rows for `rowtext.lines` from `_csv_text`'s cells (text cells
    the same in every row), or None when it cannot write them. Columns with no value in any
    row are empty text: they cost nothing."""
    glue: list[bytes] = []
    out: list = []
    pending = b""
    for k, (kind, values, count) in enumerate(cells):
        sep = b"," if k else b""
        if kind == "s" or values is None:
            text = values if kind == "s" else b""
            pending += sep + (b"," * (count - 1) if values is None else text)
            continue
        if kind == "i":
            values = np.where(values == -1, np.nan, values)
        values = np.asarray(values, dtype=np.float64)
        if np.isnan(values).all():
            pending += sep + b"," * (count - 1)
            continue
        glue.append(pending + sep)
        out.append(rowtext.Cell(values, kind == "i"))
        pending = b""
    glue.append(pending + b"\n")
    return (glue, out) if rowtext.fits(glue, out, True) else None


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
