"""What is wrong with a log file that cannot be decoded as it is, named before any advice.

An empty file, a header cut short or corrupted, a ``.gz`` that is not gzip: each has its own
sentence, so that "which protocol?" is asked only of a log that is readable but does not say.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from orientbridge.logs.base import LogReader

__all__ = ["LogProblem", "diagnose", "missing_protocol"]

GZIP_MAGIC = b"\x1f\x8b"


@dataclass(frozen=True)
class LogProblem:
    """``text`` says what is wrong; ``fatal``: nothing in the file can be decoded at all."""

    text: str
    fatal: bool


def diagnose(path: str | os.PathLike, reader: LogReader | None = None) -> LogProblem | None:
    """The first thing wrong with log ``path`` (opened as ``reader``, if it could be)."""
    path = Path(path)
    if not path.is_file():
        return None  # a folder, a device, nothing: opening it says why
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError:
        return None  # opening it says why
    if size == 0:
        return LogProblem(f"{path} is empty (0 bytes): nothing was recorded in it", True)
    if path.suffix.lower() == ".gz" and head != GZIP_MAGIC and not _is_oblog(path):
        return LogProblem(
            f"{path} is not gzip data (it ends in .gz but does not start with the gzip magic "
            "1f 8b); if it is a plain log, rename it without .gz",
            True,
        )
    if reader is None:
        return None
    damage = reader.header_damage
    if damage == "header cut short" and not _has_records(reader):
        return LogProblem(
            f"{path} is cut short inside its header ({size} bytes): the recording stopped as "
            "it began; there is nothing to decode",
            True,
        )
    if damage is not None:
        return LogProblem(
            f"{path}: its header is damaged ({damage}), so the protocol and baud rate it named "
            "are lost (the records after it still decode)",
            False,
        )
    if reader.size == 0:
        return LogProblem(f"{path} decompresses to nothing: no byte to decode", True)
    return None


def missing_protocol(path: str | os.PathLike, reader: LogReader) -> str:
    """Why ``reader`` names no protocol, for the "type --protocol NAME" refusal."""
    problem = diagnose(path, reader)
    if problem is not None:
        return problem.text
    from orientbridge.logs.oblog import OblogReader

    if isinstance(reader, OblogReader):
        return (
            f"{path} was recorded without a protocol (none was recognised while recording), "
            "so it does not say which protocol it holds"
        )
    return f"{path} is a raw capture: no header says which protocol it holds"


def _is_oblog(path: Path) -> bool:
    from orientbridge.logs.oblog import is_oblog

    return is_oblog(path)


def _has_records(reader: LogReader) -> bool:
    try:
        for _ in reader:
            return True
    finally:
        reader.damage.clear()  # reported once, by the pass that decodes
    return False
