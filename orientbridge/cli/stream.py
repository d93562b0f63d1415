"""``orientbridge stream``: show (or print) an IMU's orientation live."""

from __future__ import annotations

import time

from orientbridge.cli import _contract, _net
from orientbridge.cli._io import (
    add_output_arguments,
    add_port_arguments,
    check_baud,
    check_euler,
    check_positive,
    check_protocol,
    check_record_path,
    close_output,
    counters_line,
    disk_full_line,
    no_frame_hints,
    number_argument,
    open_imu,
    open_output,
    say,
)
from orientbridge.cli._options import add_option_argument, help_requested, print_options_help
from orientbridge.cli.common import CliError
from orientbridge.cli.setup import add_setup_argument, say_setup, setup_request
from orientbridge.protocols.drivers import DeviceNotResponding
from orientbridge.streaming import PortGone, RecordingFull, SampleReader

#: Bytes after which "no frame decoded" suggests a wrong protocol or baud rate.
_NO_FRAMES_HINT_BYTES = 512


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "stream",
        help="show an IMU's orientation live",
        description="Read an IMU on a serial port (or any port URL) and show its orientation: "
        "a live table on a terminal, JSON Lines or CSV otherwise. Ctrl-C stops and prints the "
        "parser's counters.",
    )
    add_port_arguments(p)
    add_output_arguments(p)
    add_option_argument(p)
    add_setup_argument(p)
    p.add_argument("--record", metavar="FILE", help="also record every byte (.oblog; .bin = raw)")
    p.add_argument("--force", action="store_true", help="let --record overwrite an existing FILE")
    p.add_argument(
        "--reconnect",
        action="store_true",
        help="when the port is absent or vanishes, wait for it (with back-off) instead of exiting",
    )
    p.add_argument(
        "--duration",
        type=number_argument(float, "--duration", "10"),
        metavar="S",
        help="stop after S seconds",
    )
    p.add_argument(
        "--count",
        type=number_argument(int, "--count", "100"),
        metavar="N",
        help="stop after N samples",
    )
    _net.add_publish_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    protocol = check_protocol(args.protocol)
    if help_requested(args.option):
        return print_options_help(protocol)
    check_baud(args.baud)
    check_euler(args.euler)
    check_positive(args.duration, "--duration", "10")
    check_positive(args.count, "--count", "100")
    record = check_record_path(args.record, args.force)
    _net.check_publish(args)
    if args.option and protocol is None:
        raise CliError("--option needs a protocol: type --protocol NAME (or auto) as well")
    setup = setup_request(args.setup)
    reader = _open_waiting(args, protocol, record, setup)
    say_setup(reader)
    protocol = reader.protocol
    status = _contract.OK
    out = None
    replayed = getattr(reader.port, "log", None)  # replay:// reads a log, which may be damaged
    try:
        title = f"orientbridge stream  {protocol} @ {args.port}"
        out = open_output(args, title, lambda: reader.stats)
        out = _net.publish_to(args, protocol, out)
        status = pump(reader, out, args)
    except _contract.INTERRUPTS as exc:
        say("interrupted")
        status = _contract.interrupted_status(exc)
    finally:
        with _contract.signals_held() as caught:  # a second Ctrl-C must not cut the summary
            close_output(out)
            reader.close()
            for damage in getattr(replayed, "damage", [])[:5]:
                say(f"{replayed.path}: damaged: {damage}")
            say(counters_line(protocol, reader.stats))
            if record and reader.recorder is not None:
                say(f"recording: {record}")
    if caught and status == _contract.OK:
        status = _contract.status_of(caught[0])
    if status == _contract.OK and reader.stats.samples == 0:
        for line in _no_sample_lines(reader):
            say(line)
        status = _contract.FAILURE
    return status


def _no_sample_lines(reader: SampleReader) -> list[str]:
    """Why a stream that ended decoded nothing, and what to check."""
    if reader.bytes_read == 0:
        return [
            f"no sample decoded: nothing received from {reader.url}; check the wiring, power"
            " and --baud"
        ]
    hints = no_frame_hints(
        reader.protocol, reader.stats, reader.parser, "received", "wrong --protocol or --baud?"
    )
    return ["no sample decoded", *hints] if reader.stats.frames == 0 else ["no sample decoded"]


def _open_waiting(args, protocol: str | None, record: str | None, setup) -> SampleReader:
    """`open_imu`; with --reconnect a port absent at start is waited for, like one that
    vanished (Ctrl-C stops waiting)."""
    from orientbridge.streaming import backoff_delays

    delays = backoff_delays()
    told = False
    while True:
        try:
            return open_imu(
                args.port,
                protocol,
                args.baud,
                record=record,
                option_texts=args.option,
                setup=setup,
            )
        except CliError as exc:
            if not args.reconnect or exc.status != _contract.IMU_SOURCE or "in use" in str(exc):
                raise
            delay = next(delays)
            if not told:
                say(f"{exc}; waiting for it (--reconnect; Ctrl-C to stop)")
                told = True
            else:
                say(f"  still away; next try in {delay:g} s")
            time.sleep(delay)


def pump(reader: SampleReader, out, args) -> int:
    """Samples to ``out`` until Ctrl-C, ``--count``/``--duration``, or the end of the source."""
    deadline = None if args.duration is None else time.monotonic() + args.duration
    n = 0
    hinted = False
    while True:
        try:
            samples = reader.read(0.2)
        except RecordingFull as full:
            say(disk_full_line(full.path, full))
            return _contract.FAILURE
        except DeviceNotResponding as exc:
            say(f"the device stopped answering: {exc}")
            if reader.url.startswith("replay://"):
                say(_replay_driver_hint(reader))
            if reader.recorder is not None:
                say(f"the recording {reader.recorder.path} is intact up to that moment")
            return _contract.IMU_SOURCE
        except PortGone as exc:
            if not getattr(args, "reconnect", False):
                say(f"the port vanished: {exc}")
                if reader.recorder is not None:
                    say(f"the recording {reader.recorder.path} is intact up to that moment")
                say("(use --reconnect to wait for the device to come back)")
                return _contract.IMU_SOURCE
            say(f"the port vanished: {exc}; reconnecting (Ctrl-C to stop)")
            reader.reconnect(on_retry=lambda e, d: say(f"  still away ({e}); next try in {d:g} s"))
            say(f"reconnected to {reader.url}")
            continue
        for sample in samples:
            out.write(sample, reader.seconds(sample))
            n += 1
            if args.count is not None and n >= args.count:
                return _contract.OK
        if (
            not hinted
            and reader.stats.samples == 0
            and reader.bytes_read >= _NO_FRAMES_HINT_BYTES
            and (reader.stats.frames == 0 or reader.parser.advice())
        ):  # no frame at all, or frames without a sample that the parser can explain
            hinted = True
            for line in no_frame_hints(
                reader.protocol,
                reader.stats,
                reader.parser,
                "received",
                "wrong --protocol or --baud?",
            ):
                say(line)
        if deadline is not None and time.monotonic() >= deadline:
            return _contract.OK
        if reader.finished:
            return _contract.OK


def _replay_driver_hint(reader: SampleReader) -> str:
    """What to type when a two-way log cannot answer the driver: its recorded driver options."""
    header = getattr(getattr(reader.port, "log", None), "header", None)
    recorded = header.extra.get("driver_options") if header is not None else None
    advice = (
        "give the driver the same --option values as when it was recorded"
        if not recorded
        else "it was recorded with " + " ".join(f"--option {e}" for e in recorded)
    )
    return f"(a two-way log answers only the requests it holds: {advice})"
