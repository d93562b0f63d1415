"""Lines of text from numeric columns: one encoder call per block of rows, glue put in place.

A line is laid out as constant text ("glue") and numeric cells, ``glue[0] cell[0] glue[1]
cell[1] ... glue[K]``: JSON Lines keys and brackets, CSV commas and text cells. The numbers
of a block of rows are written by one call of a JSON encoder (orjson, or the standard
library: the same text) over one float matrix: "[[a,b,null,c],[d,e,null,f]]", the commas
between numbers already in place. Where a glue is not a single comma the matrix holds NaN
sentinels, so the encoder leaves room ("null" text) where the glue goes; the glue is written
over that room in place (numpy, on the text's bytes) with NUL bytes after it, and the NULs
are dropped in one pass at the end. No Python object is made per row or per cell.

Cells: float columns are written as Python's ``repr`` writes them; a value that is not
finite is ``null`` (JSON) or an empty cell (``empty_nan``, CSV). Integer columns come as
float columns of whole numbers (NaN where empty) and lose the encoder's ``.0``. orjson
writes numbers below 1e-4 otherwise than ``repr`` does (1e-07 as 1e-7, 2.5e-05 as 0.000025):
the rows that hold one are written again, their text rewritten (`as_repr`), and put back in
their place.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass

import numpy as np

try:  # the fast path; the standard library gives the same bytes, slower
    import orjson
except ImportError:  # pragma: no cover - exercised by the fallback tests' monkeypatch
    orjson = None

_STD = json.JSONEncoder(separators=(",", ":"), allow_nan=True).encode
_NOT_FINITE = re.compile(rb"-?Infinity|NaN")
_BELOW_1E4 = re.compile(rb"0\.0000([1-9])([0-9]*)")
_N = ord("n")  # the only "n" in the text of numbers is null's
_NONE = np.zeros(0, dtype=np.intp)
_ROOM = 5  # bytes of room each sentinel gives: "null,"

#: The largest whole number an integer cell holds on this path (its float text is "N.0").
INT_LIMIT = 1e15


def std_dumps(matrix: np.ndarray) -> bytes:
    """The standard library's JSON text of a float matrix, not-finite values as null."""
    return _NOT_FINITE.sub(b"null", _STD(matrix.tolist()).encode())


def orjson_dumps(matrix: np.ndarray) -> bytes:
    """orjson's JSON text of a numeric array (numbers below 1e-4 not as ``repr``: `as_repr`)."""
    return orjson.dumps(matrix, option=orjson.OPT_SERIALIZE_NUMPY)


def exact_dumps(matrix: np.ndarray) -> bytes:
    """orjson's JSON text of a numeric array, every number as ``repr`` writes it."""
    return as_repr(orjson_dumps(matrix))


def as_repr(text: bytes) -> bytes:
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


@dataclass(frozen=True)
class Cell:
    """A numeric cell group of a line: ``values`` (N,) or (N, k) floats; ``integer``: whole
    numbers written without the ``.0`` (only a 1-D column)."""

    values: np.ndarray
    integer: bool = False

    @property
    def width(self) -> int:
        return 1 if self.values.ndim == 1 else self.values.shape[1]


def fits(glue: list[bytes], cells: list[Cell], empty_nan: bool) -> bool:
    """True when `lines` can write this layout: its glue holds no NUL and no newline but at
    the end of the line, which it must be; integer cells hold whole numbers below
    `INT_LIMIT`, and NaN only where not-finite values are empty (``empty_nan``)."""
    if not glue[-1].endswith(b"\n") or len(glue) != len(cells) + 1 or not cells:
        return False
    text = b"".join(glue)
    if b"\x00" in text or text.count(b"\n") != 1:
        return False
    for cell in cells:
        if not cell.integer:
            continue
        if cell.values.ndim != 1:
            return False
        values = cell.values[~np.isnan(cell.values)] if empty_nan else cell.values
        if not (np.abs(values) < INT_LIMIT).all() or (values != np.round(values)).any():
            return False
    return True


def lines(glue: list[bytes], cells: list[Cell], empty_nan: bool, fast: bool = True) -> bytes:
    """The text of N lines laid out as ``glue[0] cells[0] glue[1] ... glue[K]`` (see the
    module docstring; check the layout with `fits` first). ``fast``: written by orjson when
    it is installed (else, and when False, by the standard library: the same text)."""
    return b"".join(line_pieces(glue, cells, empty_nan, fast))


def line_pieces(glue: list[bytes], cells: list[Cell], empty_nan: bool, fast=True) -> list:
    """`lines` as pieces (bytes-like) to be joined: a caller that joins more saves a copy."""
    n = len(cells[0].values)
    if n == 0:
        return []
    layout = _Layout(glue, cells)
    data = np.empty((n, layout.columns))
    for cell, at in zip(cells, layout.cell_at, strict=True):
        if cell.values.ndim == 1:
            data[:, at] = cell.values
        else:
            data[:, at : at + cell.width] = cell.values
    for a, b in layout.sentinel_runs:
        data[:, a:b] = np.nan
    if not fast or orjson is None:
        return layout.pieces(data, std_dumps, empty_nan)
    with np.errstate(invalid="ignore"):  # numbers in (0, 1e-4): few rows, then not zero
        dirty = np.flatnonzero((np.abs(data) < 1e-4).any(axis=1))
        if len(dirty):
            dirty = dirty[((data[dirty] != 0) & (np.abs(data[dirty]) < 1e-4)).any(axis=1)]
    if not len(dirty):
        return layout.pieces(data, orjson_dumps, empty_nan)
    if len(dirty) > n // 8:  # many: the whole text rewritten
        return layout.pieces(data, exact_dumps, empty_nan)
    pieces = layout.pieces(data, orjson_dumps, empty_nan, dirty)
    redone = b"".join(layout.pieces(data[dirty], exact_dumps, empty_nan)).split(b"\n")[:-1]
    out = [pieces[0]]
    for line, piece in zip(redone, pieces[1:], strict=True):
        out += (line, b"\n", piece)
    return out


class _Layout:
    """Where the sentinels of a line layout go and the room they leave for each glue.

    Room for glue ``j`` between two cells: the comma after cell ``j-1``, then ``s`` times
    "null," (and the ``.0`` before the comma after an integer cell). The last glue and the
    first are written in one stretch, from the end of a row to the start of the next:
    ``s_K`` times ",null" then "],[" then ``s_0`` times "null,"; the first row starts with
    "[[" and the last ends with "]]"."""

    def __init__(self, glue: list[bytes], cells: list[Cell]):
        k = len(cells)
        self.glue = glue
        extra = [2 if c.integer else 0 for c in cells]  # the ".0" an integer cell loses
        count = [0] * (k + 1)
        for j in range(1, k):
            if glue[j] != b"," or extra[j - 1]:
                count[j] = max(1, -(-(len(glue[j]) - 1 - extra[j - 1]) // _ROOM))
        head, tail, last_extra = glue[0], glue[k], extra[k - 1]
        count[0] = max(0, -(-(len(head) - 2) // _ROOM))
        count[k] = max(0, -(-(len(tail) - 2 - last_extra) // _ROOM))
        while last_extra + _ROOM * (count[0] + count[k]) + 3 < len(tail) + len(head) or not (
            count[0] or count[k]
        ):
            count[k] += 1
        self.count, self.extra = count, extra
        self.tail_extra = last_extra
        # the matrix: s_0 sentinels, cell 0, s_1 sentinels, cell 1, ..., cell K-1, s_K
        self.cell_at: list[int] = []
        self.first_null: list[int] = []  # per glue: index of its first sentinel in the row
        sentinels: list[int] = []
        col = 0
        for j in range(k + 1):
            self.first_null.append(col)
            sentinels += range(col, col + count[j])
            col += count[j]
            if j < k:
                self.cell_at.append(col)
                col += cells[j].width
        self.columns = col
        self.sentinels = np.array(sentinels, dtype=np.intp)
        runs = zip(self.first_null, count, strict=True)
        self.sentinel_runs = [(at, at + c) for at, c in runs if c]

    def pieces(self, data: np.ndarray, dumps, empty_nan: bool, redo=_NONE) -> list[bytes]:
        """The lines of ``data`` (the matrix, sentinels set), written by ``dumps``, without
        the rows ``redo`` (sorted indices): the text before, between and after them."""
        n = len(data)
        glue, count = self.glue, self.count
        k = len(glue) - 1
        text = bytearray(dumps(data))  # written over in place, through ``buf``
        buf = np.frombuffer(text, dtype=np.uint8)
        size = len(buf)
        nulls = np.flatnonzero(buf == _N)
        if len(nulls) == n * len(self.sentinels):  # only sentinels: as many in every row
            sentinel_null = nulls.reshape(n, -1)
            values_null = None
        else:  # and values that are not finite
            blank = ~np.isfinite(data)
            rank = np.cumsum(blank.ravel()).reshape(n, -1) - 1
            if rank[-1, -1] + 1 != len(nulls):  # pragma: no cover - the text is the encoder's
                raise RuntimeError("the encoder wrote an unexpected number of nulls")
            sentinel_null = nulls[rank[:, self.sentinels]]
            blank[:, self.sentinels] = False
            values_null = nulls[rank[blank]]
        if empty_nan and values_null is not None:  # empty cells: the "null" dropped
            _write(buf, values_null, b"\x00" * 4)
        # the glue between cells
        for j in range(1, k):
            if not count[j]:
                continue
            at = self.first_null[j]
            col = int(np.searchsorted(self.sentinels, at))
            start = sentinel_null[:, col] - 1 - self.extra[j - 1]
            _write(buf, start, _padded(glue[j], 1 + self.extra[j - 1] + _ROOM * count[j]))
        # the end of a row and the start of the next, the start of the first, the end of the last
        room = self.tail_extra + _ROOM * (count[0] + count[k]) + 3
        before = self.tail_extra + _ROOM * count[k]  # from the stretch's start to its "],["
        if count[0]:
            starts = sentinel_null[1:, 0] - 3 - before
        else:
            col = int(np.searchsorted(self.sentinels, self.first_null[k]))
            starts = sentinel_null[:-1, col] - 1 - self.tail_extra
        _write(buf, starts, _padded(glue[k] + glue[0], room))
        first = 2 + _ROOM * count[0]
        buf[:first] = np.frombuffer(_padded(glue[0], first), dtype=np.uint8)
        last = before + 2
        buf[size - last :] = np.frombuffer(_padded(glue[k], last), dtype=np.uint8)
        if not len(redo):
            return [_compact(text)]
        row_start = np.concatenate(([0], starts + len(glue[k]), [size])).tolist()
        out, at = [], 0
        for i in redo.tolist():
            out.append(_compact(text[at : row_start[i]]))
            at = row_start[i + 1]
        out.append(_compact(text[at:]))
        return out


def _compact(text: bytearray) -> bytearray:
    """``text`` without its NULs (the room no glue took)."""
    return text.replace(b"\x00", b"")


def _padded(text: bytes, room: int) -> bytes:
    """``text`` with NULs after it up to ``room`` bytes (dropped with the others later)."""
    if len(text) > room:  # pragma: no cover - the layout leaves room for every glue
        raise ValueError("no room for the glue")
    return text + b"\x00" * (room - len(text))


def _write(buf: np.ndarray, starts: np.ndarray, pattern: bytes) -> None:
    """Write ``pattern`` at each of ``starts`` in ``buf``: one array assignment, through a
    view of ``buf`` whose items are ``len(pattern)`` bytes long and start at every byte."""
    if not len(starts):
        return
    item = np.dtype(f"V{len(pattern)}")
    view = np.ndarray((len(buf) - item.itemsize + 1,), dtype=item, buffer=buf, strides=(1,))
    view[starts] = np.frombuffer(pattern, dtype=item)[0]
