"""Export to Parquet for data people (pandas, polars, DuckDB, Spark): the CSV's columns, typed.

The columns, their names and units are `orientbridge.output.csv_columns` (the CSV header);
numbers are float64, ``seq`` and ``status`` int64, the texts (``device_euler_seq``,
``protocol``) dictionary-encoded strings; an absent value is null. One row group per chunk of
the log, written as it comes. The file's key-value metadata holds the protocol, the log's
start (``start_wall``, ``start_wall_ns``), whether it is timed, its baud rate, the source file
and the orientbridge version. Needs the ``parquet`` extra (pyarrow).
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


class ParquetWriter(ChunkWriter):
    """A Parquet file, one row group per chunk (see the module docstring)."""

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

    def _schema(self):
        pa = self.pa
        text = pa.dictionary(pa.int32(), pa.string())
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
        if self._writer is None:
            self._writer = self._open()
        self._writer.write_table(self._table(chunk))
        self.rows += n

    def _open(self):
        # dictionary pages for the texts only: tried on every float column (pyarrow's
        # default), they cost 60 % of the writing time and make the file larger
        return self._pq.ParquetWriter(
            self._out, self.schema, compression="zstd", compression_level=1,
            use_dictionary=list(_TEXTS),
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
        nan = np.full(n, np.nan)

        def floats(values):
            values = nan if values is None else np.ascontiguousarray(values)
            absent = np.isnan(values)
            if not absent.any():
                return pa.array(values, type=pa.float64())
            return pa.array(values, type=pa.float64(), mask=absent)  # NaN -> null

        def ints(values):
            if values is None:
                return pa.nulls(n, type=pa.int64())
            return pa.array(values, type=pa.int64(), mask=values == -1)

        def text(value, mask=None):
            if value is None:  # several Euler sequences in one chunk
                values = [s.euler_seq if s.euler is not None else None for s in chunk.samples]
                return pa.array(values, type=pa.string()).dictionary_encode()
            return pa.DictionaryArray.from_arrays(
                pa.array(np.zeros(n, dtype=np.int32), mask=mask), pa.array([value])
            )

        cols = [floats(t), floats(batch.device_t), ints(batch.seq)]
        cols += [floats(batch.q[:, k]) for k in range(4)]
        cols += [floats(angles[:, k]) for k in range(3)]
        cols.append(floats(margin))
        if batch.euler is None:
            cols.append(pa.nulls(n, type=pa.dictionary(pa.int32(), pa.string())))
            cols += [floats(None)] * 3
        else:
            absent = np.isnan(batch.euler[:, 0])
            cols.append(text(batch.euler_seq, absent))
            device = batch.euler * (180.0 / np.pi)
            cols += [floats(device[:, k]) for k in range(3)]
        for key in _VECTORS:
            value = getattr(batch, key)
            cols += [floats(None if value is None else value[:, k]) for k in range(3)]
        cols.append(floats(batch.temp_c))
        cols.append(ints(batch.status))
        cols.append(text(batch.protocol))
        return pa.Table.from_arrays(cols, schema=self.schema)

    def close(self) -> dict[str, int]:
        if self._writer is None:  # no samples: an empty file with the columns
            self._writer = self._open()
        self._writer.close()
        return super().close()
