"""``orientbridge replay``: decode a recorded log (or raw capture) at its timing or at once."""

from __future__ import annotations

import math
import sys
import time

from orientbridge.cli import _contract
from orientbridge.cli._io import (
    add_log_arguments,
    add_output_arguments,
    baud_argument,
    check_baud,
    check_euler,
    check_protocol,
    close_output,
    counters_line,
    log_protocol,
    no_frame_hints,
    open_output,
    open_source_log,
    parse_speed,
    say,
)
from orientbridge.cli._log_input import add_window_arguments, take_files, window
from orientbridge.cli._options import (
    add_option_argument,
    help_requested,
    print_options_help,
    split_options,
)
from orientbridge.cli.common import CliError
from orientbridge.export.chunks import LogChunks
from orientbridge.logs import RX, TX
from orientbridge.protocols import resolve

#: Files at least this big get a progress bar (when stderr is a terminal).
PROGRESS_MIN_BYTES = 1 << 20


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay",
        help="decode a recorded log or raw capture",
        description="Decode FILE (.oblog, .tlog, or any raw capture) with a protocol's parser. "
        "--speed max (the default for jsonl/csv) decodes at once, through the protocol's batch "
        "decoder when it has one; --speed X plays at X times the recorded timing (default 1 "
        "for the live table).",
    )
    add_log_arguments(p)
    p.add_argument("--speed", help="time factor, or max (as fast as possible)")
    p.add_argument(
        "--baud",
        type=baud_argument,
        help="the wire rate that paces a raw capture (no timing of its own) at --speed X; "
        "auto (default): the log header's, else the protocol's default",
    )
    add_output_arguments(p)
    add_option_argument(p)
    add_window_arguments(p)
    p.set_defaults(func=run)


class Progress:
    """A one-line progress bar on stderr, drawn only on a terminal for long inputs."""

    def __init__(self, total: int, enabled: bool):
        self.total = max(total, 1)
        self.enabled = enabled and sys.stderr.isatty()
        self._next = 0.0

    def update(self, done: int) -> None:
        if not self.enabled or time.monotonic() < self._next:
            return
        self._next = time.monotonic() + 0.2
        frac = min(done / self.total, 1.0)
        bar = "#" * int(frac * 30)
        sys.stderr.write(f"\r[{bar:<30}] {frac * 100:5.1f}%  {done / 1e6:8.1f} MB\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def run(args) -> int:
    protocol = check_protocol(args.protocol)
    baud = check_baud(args.baud)
    if help_requested(args.option):
        return print_options_help(protocol)
    check_euler(args.euler)
    fmt = args.format or ("table" if sys.stdout.isatty() else "jsonl")
    args.format = fmt
    speed = parse_speed(args.speed or ("1" if fmt == "table" else "max"))
    files = take_files(args)
    log = open_source_log(files)
    try:
        resolved = resolve(log_protocol(log, args.file, protocol))  # once, handed down
        protocol = resolved.name
        given = args.option or _recorded_parser_options(log, protocol)
        options, _ = split_options(resolved, given, drivers=False)
    except CliError:
        log.close()
        raise
    parser = resolved.parser(**options)
    try:
        start_ns, stop_ns = window(args, log.header.start_wall_ns)
    except CliError:
        log.close()
        raise
    progress = Progress(log.size, log.size >= PROGRESS_MIN_BYTES)
    title = f"orientbridge replay  {protocol}  {args.label}"
    flush_every = 4096 if math.isinf(speed) else 1
    status = _contract.OK
    stats = parser.stats  # the chunk decoder's own, once it runs
    chunked = math.isinf(speed) and fmt in ("jsonl", "csv") and args.frame == "device"
    out = None if chunked else open_output(args, title, lambda: stats, flush_every)
    try:
        if chunked:  # at once, in bounded chunks, written from arrays
            chunks = LogChunks(args.file, resolved, options=options, reader=log,
                               start_ns=start_ns, stop_ns=stop_ns,
                               progress=lambda done, _total: progress.update(done))  # fmt: skip
            stats, parser = chunks.stats, chunks.parser  # the counters and advice come from it
            _write_chunks(chunks, fmt, args.euler)
        else:
            _replay_stream(log, parser, out, speed, progress, baud, (start_ns, stop_ns))
    except _contract.INTERRUPTS as exc:
        say("interrupted")
        status = _contract.interrupted_status(exc)
    except BrokenPipeError:  # stdout's reader went away: the counters below still count
        _contract.stdout_gone()
    finally:
        with _contract.signals_held() as caught:  # a second Ctrl-C must not cut the summary
            progress.close()
            close_output(out)
            log.close()
    if caught and status == _contract.OK:
        status = _contract.status_of(caught[0])
    for damage in log.damage[:5]:
        say(f"{args.label}: damaged: {damage}")
    if len(log.damage) > 5:
        say(f"{args.label}: {len(log.damage) - 5} more damaged stretches")
    say(counters_line(protocol, stats))
    if status == _contract.OK and stats.samples == 0:
        say(f"no sample decoded from {args.label}")
        if stats.bytes > 0 and (stats.frames == 0 or parser.advice()):
            # no frame at all, or frames without a sample that the parser can explain
            for line in no_frame_hints(protocol, stats, parser, "read", "wrong --protocol?"):
                say(line)
        status = _contract.FAILURE
    return status


def _recorded_parser_options(log, protocol: str) -> list[str]:
    """The parser ``--option`` entries the log was recorded with (when it was recorded with
    this protocol): a text device's column order or frame must decode the same way again."""
    if log.header.protocol != protocol:
        return []
    entries = log.header.extra.get("parser_options") or []
    if not isinstance(entries, list) or not all(isinstance(e, str) for e in entries):
        return []
    if entries:
        typed = " ".join(f"--option {e}" for e in entries)
        say(f"decoding with the options it was recorded with: {typed} (give --option to override)")
    return entries


def _replay_stream(log, parser, out, speed, progress, baud=None, window=(None, None)) -> None:
    """Feed records to the streaming parser, paced by their times (or the baud rate) / speed;
    only the records of the (start_ns, stop_ns) ``window`` of a timed log."""
    timed = log.timed
    if not isinstance(baud, int):  # None or "auto"
        baud = log.header.baud or type(parser).default_baud
    start_wall = time.monotonic()
    first_t: int | None = None
    raw_clock = 0.0  # seconds of wire time for untimed captures
    feed_tx = getattr(parser, "feed_tx", None)
    paced_raw = math.isfinite(speed) and not timed
    piece = max(16, baud // 1000)  # ~10 ms of wire time: a raw capture plays smoothly
    start_ns, stop_ns = window
    if timed and start_ns and hasattr(log, "seek_time"):
        log.seek_time(start_ns)
    for record in log:
        if timed and start_ns is not None and record.t_ns < start_ns:
            continue
        if timed and stop_ns is not None and record.t_ns > stop_ns:
            break
        if record.direction == TX:
            if feed_tx is not None:
                feed_tx(record.data)
            continue
        if record.direction != RX:
            continue
        pieces = [record.data]
        if paced_raw:
            pieces = [record.data[k : k + piece] for k in range(0, len(record.data), piece)]
        for data in pieces:
            if math.isfinite(speed):
                if timed:
                    first_t = record.t_ns if first_t is None else first_t
                    due = start_wall + (record.t_ns - first_t) / 1e9 / speed
                else:
                    due = start_wall + raw_clock / speed
                    raw_clock += len(data) * 10 / baud
                pause = due - time.monotonic()
                if pause > 0:
                    time.sleep(pause)
            t_ns = record.t_ns if timed else 0
            for sample in parser.feed(data, t_ns):
                out.write(sample, sample.t_ns / 1e9 if timed else None)
        progress.update(log.offset)


def _write_chunks(chunks: LogChunks, fmt: str, euler_seq: str) -> None:
    """Write the log's samples to stdout as JSON Lines or CSV, chunk by chunk."""
    from orientbridge.export.writer import WriteOptions, writer_class

    sys.stdout.flush()
    out = getattr(sys.stdout, "buffer", None) or _TextSink(sys.stdout)
    writer = writer_class(fmt)(out, chunks, WriteOptions(euler_seq=euler_seq))
    try:
        for chunk in chunks:
            writer.write(chunk)
    finally:
        writer.close()


class _TextSink:
    """A binary stream over a text stream without one (a test's StringIO)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, data: bytes) -> None:
        self.stream.write(data.decode("utf-8"))

    def flush(self) -> None:
        self.stream.flush()
