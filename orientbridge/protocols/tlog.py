"""Moved to `orientbridge.protocols.mavlink.tlog`; this path keeps working for existing imports."""

from orientbridge.protocols.mavlink.tlog import (
    LOG_READERS,
    TlogReader,
    TlogStats,
    is_tlog,
    iter_tlog,
    read_tlog,
)

__all__ = [
    "LOG_READERS",
    "TlogReader",
    "TlogStats",
    "is_tlog",
    "iter_tlog",
    "read_tlog",
]
