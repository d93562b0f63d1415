"""Export to Parquet for data people (pandas, polars, DuckDB, Spark): the CSV's columns, typed.

The columns, their names and units are `orientbridge.output.csv_columns` (the CSV header);
numbers are float64, ``seq`` and ``status`` int64, the texts (``device_euler_seq``,
``protocol``) dictionary-encoded strings; an absent value is null. A row group gathers whole
chunks of the log up to `GROUP_ROWS` rows, then is written. The file's key-value metadata
holds the protocol, the log's start (``start_wall``, ``start_wall_ns``), whether it is timed,
its baud rate, the source file and the orientbridge version. Needs the ``parquet`` extra
(pyarrow).
"""

from __future__ import annotations

import numpy as np

from orientbridge import __version__
from orientbridge.export.chunks import Chunk, LogChunks, samples_to_batch
from orientbridge.export.writer import ChunkWriter, WriteOptions
from orientbridge.extras import require
from orientbridge.output.records import csv_columns
from orientbridge.rotation import gimbal_margin, quat_to_euler

_VECTORS = ("accel", "gyro", "mag")
_TEXTS = ("device_euler_seq", "protocol")  #: the dictionary-encoded string columns
#: rows of a row group (whole chunks are gathered until it is reached: ~2.7 min at 400 Hz,
#: ~14 MB of columns held). A row group per 1 MB chunk of the log made the peak memory grow
#: with the log (+8 to +10 % from a 1 h to a 3 h xsens log; +2 to +3 % gathered)
GROUP_ROWS = 65536


class ParquetWriter(ChunkWriter):
    """A Parquet file, row groups of whole chunks (see the module docstring)."""

    extra, extra_module = "parquet", "pyarrow.parquet"

    def __init__(self, out: str, log: LogChunks, options: WriteOptions):
        super().__init__(out, log, options)
        self.pa = require("pyarrow", "parquet", "Parquet export")
        pq = require("pyarrow.parquet", "parquet", "Parquet export")
        self.names = csv_columns(options.euler_seq)
        self.schema = self._schema()
        self._out = out
        self._pq = pq
        self._writer = None
        self._pending: list = []  # tables of the row group being gathered
        self._pending_rows = 0

    def _schema(self):
        pa = self.pa
        text = self._text_type = pa.dictionary(pa.int32(), pa.string())
        types = {"seq": pa.int64(), "status": pa.int64(), "device_euler_seq": text,
                 "protocol": text}  # fmt: skip
        fields = [pa.field(n, types.get(n, pa.float64())) for n in self.names]
        header = self.log.header
        meta = {
            "orientbridge_version": __version__,
            "protocol": self.log.protocol,
            "source": self.log.path,
            "timed": str(self.log.timed).lower(),
            "baud": str(self.log.baud),
            "start_wall": header.start_wall or "",
            "start_wall_ns": "" if header.start_wall_ns is None else str(header.start_wall_ns),
            "euler_seq": self.options.euler_seq,
            "units": "t, device_t s; angles and gimbal_margin_deg degrees; accel m/s^2; "
            "gyro rad/s; temp_c deg C; q unitless (w, x, y, z)",
        }
        return pa.schema(fields, metadata=meta)

    def write(self, chunk: Chunk) -> None:
        n = len(chunk)
        if not n:
            return
        self._pending.append(self._table(chunk))
        self._pending_rows += n
        self.rows += n
        if self._pending_rows >= GROUP_ROWS:
            self._flush()

    def _flush(self) -> None:
        """The gathered chunks as one row group (their text columns' dictionaries unified)."""
        if self._writer is None:
            self._writer = self._open()
        if self._pending:
            table = self.pa.concat_tables(self._pending).unify_dictionaries()
            self._writer.write_table(table, row_group_size=max(self._pending_rows, 1))
        self._pending, self._pending_rows = [], 0

    def _open(self):
        # dictionary pages for the texts only: tried on every float column (pyarrow's
        # default), they cost 60 % of the writing time and make the file larger. The floats
        # are stored byte-stream-split (their bytes regrouped by significance before zstd:
        # a 10 min log's file 18 % smaller, written ~40 % faster; floats only: readers
        # such as DuckDB refuse the encoding on integers)
        floats = [f.name for f in self.schema if f.type == self.pa.float64()]
        return self._pq.ParquetWriter(
            self._out, self.schema, compression="zstd", compression_level=1,
            use_dictionary=list(_TEXTS), use_byte_stream_split=floats,
        )  # fmt: skip

    def _table(self, chunk: Chunk):
        pa = self.pa
        n = len(chunk)
        batch = chunk.as_batch(self.log.protocol)
        if batch is None:  # NaN where a value is present: null in Parquet as well
            batch = samples_to_batch(self.log.protocol, chunk.as_samples(), exact=False)
        seq = self.options.euler_seq
        angles = quat_to_euler(batch.q, seq, degrees=True)[0]
        margin = np.degrees(gimbal_margin(batch.q, seq))
        t = chunk.seconds()
        floats = self._floats

        cols = [floats(t, n), floats(batch.device_t, n), self._ints(batch.seq, n)]
        cols += [floats(batch.q[:, k], n) for k in range(4)]
        cols += [floats(angles[:, k], n) for k in range(3)]
        cols.append(floats(margin, n))
        if batch.euler is None:
            cols.append(pa.nulls(n, type=self._text_type))
            cols += [floats(None, n)] * 3
        else:
            if batch.euler_seq is None:  # several Euler sequences in one chunk
                names = [s.euler_seq if s.euler is not None else None for s in chunk.samples]
                cols.append(self._texts(names))
            else:
                cols.append(self._text(batch.euler_seq, ~np.isnan(batch.euler[:, 0])))
            device = batch.euler * (180.0 / np.pi)
            cols += [floats(device[:, k], n) for k in range(3)]
        for key in _VECTORS:
            value = getattr(batch, key)
            cols += [floats(None if value is None else value[:, k], n) for k in range(3)]
        cols.append(floats(batch.temp_c, n))
        cols.append(self._ints(batch.status, n))
        cols.append(self._text(batch.protocol, np.ones(n, dtype=bool)))
        return pa.Table.from_arrays(cols, schema=self.schema)

    # Arrays are built from their buffers: `pa.array` of a numpy array imports pandas when it
    # is installed (half a second of a process's start) and inspects every value on the way.

    def _array(self, kind, present: np.ndarray, data: np.ndarray, *more, dictionary=None):
        """An array of ``kind`` over numpy buffers (``data``, then ``more``), null where not
        ``present``; a dictionary array when ``dictionary`` is given (``data``: its codes)."""
        pa = self.pa
        n = len(present)
        nulls = n - int(np.count_nonzero(present))
        valid = pa.py_buffer(np.packbits(present, bitorder="little")) if nulls else None
        buffers = [valid, *(pa.py_buffer(b) for b in (data, *more))]
        if dictionary is not None:
            return pa.DictionaryArray.from_buffers(kind, n, buffers, dictionary, null_count=nulls)
        return pa.Array.from_buffers(kind, n, buffers, null_count=nulls)

    def _floats(self, values: np.ndarray | None, n: int):
        """float64, NaN -> null."""
        if values is None:
            return self.pa.nulls(n, type=self.pa.float64())
        values = np.ascontiguousarray(values, dtype=np.float64)
        return self._array(self.pa.float64(), ~np.isnan(values), values)

    def _ints(self, values: np.ndarray | None, n: int):
        """int64, -1 -> null."""
        if values is None:
            return self.pa.nulls(n, type=self.pa.int64())
        values = np.ascontiguousarray(values, dtype=np.int64)
        return self._array(self.pa.int64(), values != -1, values)

    def _text(self, value: str, present: np.ndarray):
        """``value`` where ``present``, else null; dictionary-encoded."""
        codes = np.zeros(len(present), dtype=np.int32)
        return self._array(self._text_type, present, codes, dictionary=self._strings([value]))

    def _texts(self, values: list[str | None]):
        """Strings or None, dictionary-encoded (codes in order of first appearance)."""
        seen: dict[str, int] = {}
        codes = [-1 if v is None else seen.setdefault(v, len(seen)) for v in values]
        codes = np.array(codes, dtype=np.int32)
        present = codes >= 0
        codes[~present] = 0
        return self._array(self._text_type, present, codes, dictionary=self._strings(list(seen)))

    def _strings(self, texts: list[str]):
        """A string array of ``texts`` (no nulls)."""
        data = [t.encode() for t in texts]
        offsets = np.zeros(len(data) + 1, dtype=np.int32)
        np.cumsum([len(d) for d in data], out=offsets[1:])
        joined = np.frombuffer(b"".join(data), dtype=np.uint8)
        return self._array(self.pa.string(), np.ones(len(data), dtype=bool), offsets, joined)

    def close(self) -> dict[str, int]:
        try:  # the last row group; or, with no samples, an empty file with the columns
            self._flush()
        finally:  # the file is closed even when that write fails (a full disk)
            if self._writer is not None:
                self._writer.close()
        return super().close()
