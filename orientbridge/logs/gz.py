"""Gzip-compressed logs (``.oblog.gz``, ``.bin.gz``), decompressed as they are read.

`GunzipStream` is a read-only file object over the decompressed bytes: a few hundred KiB in
memory whatever the archive's size. It reads every member of the archive (gzip allows several,
as ``cat a.gz b.gz`` makes) and ends quietly where the archive is cut short or damaged
(``cut`` then tells); seeking forward decompresses and throws away, seeking back starts over.
The readers measure the decompressed size with one pass of their own (decompressing costs
about a tenth of decoding), so progress, damage offsets and "damaged tail" work as for a plain
file; a time window on a ``.oblog.gz`` is read forward from the start, not bisected.
"""

from __future__ import annotations

import gzip
import io
import os
import zlib

from orientbridge.logs.base import LogDamage
from orientbridge.logs.oblog import MAGIC, OblogReader
from orientbridge.logs.raw import CHUNK, RawReader

__all__ = ["GunzipStream", "GzipOblogReader", "GzipRawReader", "gunzip_size", "is_gzip_oblog"]

#: Compressed bytes read from the archive at a time.
PACKED_BLOCK = 1 << 16


class GunzipStream(io.RawIOBase):
    """The decompressed bytes of the gzip file at ``path``, read in bounded memory."""

    def __init__(self, path: str | os.PathLike):
        super().__init__()
        self.path = path
        self.cut = False  #: the archive ended early or was damaged: reading stopped there
        self._file = open(path, "rb")  # noqa: SIM115 (closed in close)
        self._restart()

    def _restart(self) -> None:
        self._file.seek(0)
        self._inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
        self._pending = b""  # decompressed, not yet handed out
        self._pos = 0
        self._done = False
        self._started = False  # the current member has had input

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self._pos

    def _more(self) -> bytes:
        """The next decompressed piece (b"" at the end of the archive or at a cut)."""
        while not self._done:
            inflater = self._inflater
            if inflater.eof:  # a member ended: another may follow
                rest = inflater.unused_data
                self._inflater = inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
                self._started = False
                if not rest:
                    rest = self._file.read(PACKED_BLOCK)
                    if not rest:
                        self._done = True
                        return b""
            else:
                rest = inflater.unconsumed_tail or self._file.read(PACKED_BLOCK)
                if not rest:  # the file ended inside a member
                    self._done = True
                    self.cut = self._started
                    return b""
            try:
                out = inflater.decompress(rest, PACKED_BLOCK * 4)
            except zlib.error:
                self._done, self.cut = True, True
                return b""
            self._started = True
            if out:
                return out
        return b""

    def read(self, size: int = -1) -> bytes:
        parts, have = [self._pending], len(self._pending)
        while size < 0 or have < size:
            piece = self._more()
            if not piece:
                break
            parts.append(piece)
            have += len(piece)
        data = b"".join(parts)
        if 0 <= size < len(data):
            data, self._pending = data[:size], data[size:]
        else:
            self._pending = b""
        self._pos += len(data)
        return data

    def readinto(self, b) -> int:
        data = self.read(len(b))
        b[: len(data)] = data
        return len(data)

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        if whence == io.SEEK_CUR:
            offset += self._pos
        elif whence != io.SEEK_SET:
            raise io.UnsupportedOperation("a gzip stream seeks from its start or where it is")
        if offset < self._pos:
            self._restart()
        while self._pos < offset:
            if not self.read(min(offset - self._pos, 1 << 20)):
                break
        return self._pos

    def close(self) -> None:
        if not self.closed:
            self._file.close()
        super().close()


def gunzip_size(path: str | os.PathLike) -> tuple[int, bool]:
    """(decompressed bytes, True if the archive is cut short or damaged), in one streaming
    pass."""
    with GunzipStream(path) as stream:
        size = 0
        while piece := stream.read(PACKED_BLOCK * 4):
            size += len(piece)
        return size, stream.cut


def is_gzip_oblog(path: str | os.PathLike) -> bool:
    """True when ``path`` is gzip whose content starts with the ``.oblog`` magic."""
    try:
        with gzip.open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except (OSError, EOFError):
        return False


def _cut_damage(size: int) -> LogDamage:
    return LogDamage(size, 0, "damaged tail: gzip stream cut short or damaged")


class GzipOblogReader(OblogReader):
    """A gzip-compressed ``.oblog`` (``.oblog.gz``); a cut-short archive reads up to the cut."""

    def __init__(self, path: str | os.PathLike):
        self._size, cut = gunzip_size(path)
        super().__init__(path)
        if cut:
            self.damage.append(_cut_damage(self.size))

    def _measure(self) -> int:
        return self._size

    def _open(self):
        return GunzipStream(self.path)

    def seek_time(self, t_ns: int) -> int:
        """No bisection in a compressed file (each probe would decompress from the start):
        reading starts at the beginning and the window is found on the way."""
        return self._data_start


class GzipRawReader(RawReader):
    """A gzip-compressed raw capture (``.bin.gz``), decompressed as far as it goes."""

    def __init__(self, path: str | os.PathLike, chunk: int = CHUNK):
        self._size, cut = gunzip_size(path)
        super().__init__(path, chunk)
        if cut:
            self.damage.append(_cut_damage(self.size))

    def _measure(self) -> int:
        return self._size

    def _open(self):
        # a GunzipStream's read(n) returns n bytes until the end: the same records as a file
        return GunzipStream(self.path)
