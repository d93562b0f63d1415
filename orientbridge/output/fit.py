"""Lines that fit a terminal's width: a line that wraps moves everything below it down a row,
so a table redrawn in place leaves stale lines behind, and a log of rows turns ragged.

`terminal_width` reads the width of a stream's terminal (None when it is not one); `fit` picks
the fullest of a line's variants that fits, else cuts the shortest with ``...``.
"""

from __future__ import annotations

import os

__all__ = ["cut", "fit", "terminal_width"]


def terminal_width(stream, default: int | None = None) -> int | None:
    """Columns of the terminal ``stream`` writes to (read now: it may be resized), or
    ``default`` when it is not a terminal or cannot be asked."""
    try:
        if not stream.isatty():
            return default
        return os.get_terminal_size(stream.fileno()).columns or default
    except (AttributeError, OSError, ValueError):
        return default


def cut(line: str, room: int) -> str:
    """``line`` cut to ``room`` characters, ending in ``...`` when cut."""
    return line if len(line) <= room else line[: max(room - 3, 0)] + "..."[: max(room, 0)]


def fit(room: int, *variants: str) -> str:
    """The first of ``variants`` (fullest first) that fits in ``room`` columns, else the
    shortest one cut to fit."""
    for line in variants:
        if len(line) <= room:
            return line
    return cut(variants[-1], room)
