"""``orientbridge record``: record a port's bytes (both directions, timed) to a log file."""

from __future__ import annotations

import contextlib
import sys
import time

from orientbridge.cli import _contract
from orientbridge.cli._io import (
    add_port_arguments,
    cannot_record,
    check_baud,
    check_positive,
    check_protocol,
    check_record_path,
    counters_line,
    disk_full_line,
    imu_port_error,
    no_frame_hints,
    number_argument,
    open_imu,
    say,
)
from orientbridge.cli._options import add_option_argument, help_requested, print_options_help
from orientbridge.cli.common import CliError
from orientbridge.cli.setup import add_setup_argument, check_setup, say_setup, setup_request
from orientbridge.protocols.drivers import DeviceNotResponding
from orientbridge.streaming import FULL_ERRNOS, PortGone, RecordingFull

#: Baud rate of a raw recording when neither --baud nor a detected protocol gives one.
RAW_BAUD = 115200


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "record",
        help="record a serial port to a log file",
        description="Record every byte from a port with its arrival time (ns) to FILE.oblog "
        "(native, crash-safe) or FILE.bin (raw bytes). The log knows its protocol: from "
        "--protocol, from an imusim://NAME or replay:// port, or detected from the first bytes "
        "(which are recorded too); only when nothing is recognised does it record raw bytes, "
        "and replay then needs --protocol. The bytes are decoded as they come (counters shown) "
        "and a polled device is driven. An existing FILE is never overwritten unless --force. "
        "Ctrl-C stops; the log keeps every record up to that moment.",
    )
    add_port_arguments(p, protocol_required=False)
    add_option_argument(p)
    add_setup_argument(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="log file to write")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.add_argument(
        "--duration",
        type=number_argument(float, "--duration", "10"),
        metavar="S",
        help="stop after S seconds",
    )
    p.add_argument(
        "--split-size",
        metavar="SIZE",
        help="split the recording into FILE_000.oblog, FILE_001.oblog, ... of at most SIZE each "
        "(e.g. 100M; K, M, G are powers of 1024), cut between records",
    )
    p.add_argument(
        "--split-duration",
        metavar="S",
        help="split the recording into files of at most S seconds each (e.g. 3600); "
        "existing parts FILE_NNN.oblog are never overwritten unless --force (which replaces "
        "all of them)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    protocol = check_protocol(args.protocol)
    if help_requested(args.option):
        return print_options_help(protocol)
    check_baud(args.baud)
    check_positive(args.duration, "--duration", "10")
    args.split = check_split(args, args.output)
    # a split recording writes FILE_000.oblog, ...: its parts are checked, not FILE itself
    path = check_record_path(args.output, args.force or args.split is not None)
    if args.option and protocol is None:
        raise CliError("--option needs a protocol: type --protocol NAME (or auto) as well")
    args.setup = setup_request(args.setup)
    if args.setup is not None and protocol is None:
        protocol = protocol_of_port(args.port)
        if protocol is None:
            raise CliError(
                "--setup needs the device's protocol: type --protocol NAME (or auto) as well"
            )
    check_setup(protocol, args.setup)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    if protocol is None:
        protocol = protocol_of_port(args.port)
    if protocol is not None:  # named, known from the port, or auto (a refusal ends here)
        reader = open_imu(
            args.port,
            protocol,
            args.baud,
            record=path,
            option_texts=args.option,
            setup=args.setup,
            split=args.split,
        )
        return _record_decoded(reader, path, deadline, args)
    return _detect_or_raw(args, path, deadline)


def protocol_of_port(port: str) -> str | None:
    """The protocol a port names itself: ``imusim://NAME``, or a ``replay://`` log's header."""
    from urllib.parse import urlsplit

    from orientbridge.protocols import names

    if port.startswith("imusim://"):
        name = urlsplit(port).netloc
        return name if name in names() else None
    if port.startswith("replay://"):
        from orientbridge.logs import open_log

        parts = urlsplit(port)
        try:
            log = open_log(parts.netloc + parts.path)
        except (OSError, ValueError):
            return None  # the port's own opening says what is wrong with the file
        try:
            known = log.header.protocol
        finally:
            log.close()
        return known if known in names() else None
    return None


def _detect_or_raw(args, path: str, deadline: float | None) -> int:
    """No protocol given or named by the port: detect it, keeping the sniffed bytes; if nothing
    is recognised, say so in one line and record raw bytes (the sniffed ones first)."""
    from orientbridge.protocols.detect import DetectionError, detect_open

    rate = args.baud if isinstance(args.baud, int) else None
    say(f"sniffing {args.port} for the protocol ...")
    try:
        found, sniffed = detect_open(args.port, rate)
    except DetectionError as exc:
        baud = rate or RAW_BAUD
        say(
            f"no protocol recognised ({exc}); recording raw bytes at {baud} baud: replay "
            "will need --protocol NAME"
        )
        sniffed = getattr(exc, "sniffed", {}).get(baud)
        return _record_raw(args.port, baud, path, deadline, sniffed, args)
    except (OSError, ValueError) as exc:
        raise imu_port_error(args.port, exc) from None
    say(found.reason)
    reader = open_imu(
        args.port, found.resolved, found.baudrate, record=path, sniffed=sniffed, split=args.split
    )
    return _record_decoded(reader, path, deadline, args)


def _status(text: str) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r{text}\x1b[K")
        sys.stderr.flush()


def _record_decoded(reader, path: str, deadline: float | None, args) -> int:
    say_setup(reader)
    replace_parts(args, reader.recorder)
    status = _contract.OK
    next_status = 0.0
    protocol = reader.protocol
    try:
        while deadline is None or time.monotonic() < deadline:
            reader.read(0.2)
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + 0.5
                done = f"{reader.bytes_read} bytes, {reader.stats.samples} samples"
                _status(f"recording {path}: {done}")
            if reader.finished:
                break
    except RecordingFull as full:
        _status("")
        say(disk_full_line(path, full))
        status = _contract.FAILURE
    except PortGone as exc:
        _status("")
        say(f"the port vanished: {exc}; the recording {path} is intact up to that moment")
        status = _contract.IMU_SOURCE
    except DeviceNotResponding as exc:
        _status("")
        say(f"the device stopped answering: {exc}; the recording {path} is intact")
        status = _contract.IMU_SOURCE
    except _contract.INTERRUPTS as exc:
        status = _contract.interrupted_status(exc)
    finally:
        with _contract.signals_held():  # a second Ctrl-C must not cut the summary
            reader.close()
            _status("")
            say(counters_line(protocol, reader.stats))
            say(f"recorded {reader.bytes_read} bytes to {_written(reader.recorder, path)}")
    if status == _contract.OK and reader.bytes_read and reader.stats.samples == 0:
        hints = no_frame_hints(
            protocol, reader.stats, reader.parser, "recorded", "wrong --protocol or --baud?"
        )
        for line in ["no sample decoded (the bytes are recorded all the same)", *hints]:
            say(line)
        status = _contract.FAILURE
    return status


def _record_raw(port_url: str, baud: int, path: str, deadline: float | None, sniffed, args) -> int:
    from orientbridge.logs import RX, create_log
    from orientbridge.ports import open_port

    try:
        port = open_port(port_url, baudrate=baud, timeout=0.05)
    except (OSError, ValueError) as exc:
        raise imu_port_error(port_url, exc) from None
    timed = hasattr(port, "read_chunk")
    sniffed = sniffed or []
    t0 = sniffed[0][0] if sniffed and not timed else time.monotonic_ns()
    total = 0
    records = 0
    last_t = 0
    status = _contract.OK
    next_status = 0.0
    try:
        log = create_log(path, **(args.split or {}), baud=baud, port=port_url)
    except OSError as exc:
        port.close()
        raise cannot_record(path, exc) from None
    replace_parts(args, log)

    def keep(data: bytes, t_ns: int | None) -> None:
        nonlocal total, records, last_t
        log.write(RX, data, t_ns)
        total += len(data)
        records += 1
        last_t = t_ns or last_t

    try:
        for t_ns, data in [] if timed else sniffed:  # a virtual port starts over on reopening
            keep(data, t_ns - t0)
        while deadline is None or time.monotonic() < deadline:
            if timed:
                chunk = port.read_chunk(0.05)
                t_ns, data = chunk if chunk else (None, b"")
            else:
                data = port.read(port.in_waiting or 1)
                t_ns = time.monotonic_ns() - t0
            if data:
                keep(data, t_ns)
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + 0.5
                _status(f"recording {path}: {total} bytes")
            if getattr(port, "exhausted", False):
                break
    except OSError as exc:
        _status("")
        if exc.errno in FULL_ERRNOS:
            full = RecordingFull(path, records, last_t / 1e9, exc)
            say(disk_full_line(path, full))
            status = _contract.FAILURE
        else:
            with contextlib.suppress(OSError, ValueError):
                log.note(f"port gone: {exc}")
            say(f"the port vanished: {exc}; the recording {path} is intact up to that moment")
            status = _contract.IMU_SOURCE
    except _contract.INTERRUPTS as exc:
        status = _contract.interrupted_status(exc)
    finally:
        with _contract.signals_held():
            port.close()
            with contextlib.suppress(OSError):
                log.close()
            _status("")
    say(f"recorded {total} bytes to {_written(log, path)}")
    return status


def check_split(args, path: str) -> dict | None:
    """``--split-size`` / ``--split-duration`` as `create_log` takes them, or None; refuses bad
    values with what to type, and a split recording over the parts of an earlier one."""
    from orientbridge.logs.split import existing_parts, parse_size

    split = {}
    if args.split_size is not None:
        try:
            split["split_bytes"] = parse_size(args.split_size)
        except ValueError:
            raise CliError(
                f"bad --split-size {args.split_size!r}: type a size above 0 with an optional "
                "K, M or G (powers of 1024), e.g. --split-size 100M"
            ) from None
    if args.split_duration is not None:
        try:
            seconds = float(args.split_duration)
        except ValueError:
            seconds = float("nan")
        if not 0 < seconds < float("inf"):
            raise CliError(
                f"bad --split-duration {args.split_duration!r}: type a number of seconds above "
                "0, e.g. --split-duration 3600"
            )
        split["split_seconds"] = seconds
    args.replaced_parts = []
    if not split:
        return None
    taken = existing_parts(path)
    if taken and not args.force:
        more = f" and {len(taken) - 1} more" if len(taken) > 1 else ""
        raise CliError(
            f"{taken[0]}{more} exist already (parts of an earlier split recording); they are "
            "left untouched: name another -o FILE, or add --force to replace them"
        )
    args.replaced_parts = taken
    return split


def replace_parts(args, log) -> None:
    """``--force`` over an earlier split recording: once the new one has started (its port is
    open, its ``log`` created), the earlier parts go, all of them but those the new one has
    already written (a set-up conversation), so that no part of the old recording is left to
    be read as part of the new one (``run_*.oblog``)."""
    import os

    written = set(getattr(log, "paths", ()))
    taken, args.replaced_parts = [p for p in args.replaced_parts if p not in written], []
    for part in taken:
        with contextlib.suppress(FileNotFoundError):
            os.remove(part)
    if taken:
        more = f" .. {taken[-1]}" if len(taken) > 1 else ""
        say(f"--force: removed {len(taken)} parts of an earlier recording ({taken[0]}{more})")


def _written(log, path: str) -> str:
    """Where a recording went: its file, or the files of a split recording."""
    parts = getattr(log, "paths", None)
    if parts is None:
        return path
    if not parts:
        return f"no file ({path} split: nothing was recorded, so no part was written)"
    if len(parts) == 1:
        return parts[0]
    return f"{parts[0]} .. {parts[-1]} ({len(parts)} files)"
