"""``orientbridge stream``: show (or print) an IMU's orientation live."""

from __future__ import annotations

import time
from pathlib import Path

from orientbridge.cli import _net
from orientbridge.cli._io import (
    AUTO,
    add_output_arguments,
    add_port_arguments,
    cannot_record,
    check_baud,
    check_euler,
    check_positive,
    check_protocol,
    check_record_path,
    close_output,
    counters_line,
    no_frame_hints,
    number_argument,
    open_output,
    port_hint,
    quiet_stdout,
    resolve_port_protocol,
    say,
)
from orientbridge.cli._options import (
    add_option_argument,
    help_requested,
    print_options_help,
    recorded_options,
    split_options,
)
from orientbridge.cli.common import CliError
from orientbridge.cli.setup import add_setup_argument, check_setup, say_setup, setup_request
from orientbridge.protocols import get_protocol
from orientbridge.protocols.drivers import DeviceNotResponding
from orientbridge.streaming import PortGone, SampleReader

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
    p.add_argument(
        "--reconnect",
        action="store_true",
        help="when the port vanishes, wait for it to come back (with back-off) instead of exiting",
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


def protocol_options(args, protocol: str | None) -> tuple[dict, dict]:
    """``--option`` entries of ``args`` as (parser options, driver options) of ``protocol``."""
    if args.option and protocol is None:
        raise CliError("--option needs a protocol: type --protocol NAME (or auto) as well")
    if not args.option:
        return {}, {}
    return split_options(protocol, get_protocol(protocol), args.option)


def open_reader(
    port: str,
    protocol: str,
    baud: int | None,
    record: str | None,
    options: tuple[dict, dict] = ({}, {}),
    option_texts: list[str] = (),
    setup=None,
    split: dict | None = None,
) -> SampleReader:
    """A reader of ``port``; a recording's header keeps the ``--option`` entries (replay uses
    the parser's ones unless told otherwise); ``setup`` (``--setup``) runs before streaming."""
    from orientbridge.protocols.setups import SetupError

    parser_options, driver_options = options
    # a raw .bin keeps received bytes only; some devices' replies mean nothing without requests
    if (
        record
        and Path(record).suffix.lower() == ".bin"
        and hasattr(get_protocol(protocol), "feed_tx")
    ):
        raise CliError(
            f"cannot record {protocol} to {record!r}: a raw file keeps only the received "
            f"bytes, and {protocol} replies cannot be decoded without the requests; "
            f"name it {Path(record).stem}.oblog (both directions)"
        )
    extra = recorded_options(protocol, list(option_texts)) if option_texts else {}
    try:
        return SampleReader(
            port,
            protocol,
            baud,
            record=record,
            driver_options=driver_options,
            header_extra=extra,
            setup=setup,
            **({"record_split": split} if split else {}),
            **parser_options,
        )
    except SetupError as exc:
        from orientbridge.cli.setup import setup_message, setup_status

        message = setup_message(exc, "--baud")
        raise CliError(f"--setup: {message}", status=setup_status(exc)) from None
    except (OSError, ValueError) as exc:
        if record is not None and getattr(exc, "filename", None) == record:
            raise cannot_record(record, exc) from None
        raise CliError(f"cannot open {port}: {exc}; {port_hint(port)}", status=1) from None


def run(args) -> int:
    protocol = check_protocol(args.protocol)
    if help_requested(args.option):
        return print_options_help(protocol)
    check_baud(args.baud)
    check_euler(args.euler)
    check_positive(args.duration, "--duration", "10")
    check_positive(args.count, "--count", "100")
    record = check_record_path(args.record)
    _net.check_publish(args)
    setup = setup_request(args.setup)
    if protocol != AUTO:
        protocol_options(args, protocol)  # refuse bad options before sniffing or opening
        check_setup(protocol, setup)
    protocol, baud = resolve_port_protocol(args.port, protocol, args.baud)
    options = protocol_options(args, protocol)
    check_setup(protocol, setup)
    reader = open_reader(args.port, protocol, baud, record, options, args.option, setup)
    say_setup(reader)
    status = 0
    out = None
    replayed = getattr(reader.port, "log", None)  # replay:// reads a log, which may be damaged
    try:
        title = f"orientbridge stream  {protocol} @ {args.port}"
        out = open_output(args, title, lambda: reader.stats)
        out = _net.publish_to(args, protocol, out)
        status = pump(reader, out, args)
    except KeyboardInterrupt:
        say("interrupted")
    except BrokenPipeError:
        quiet_stdout()
    finally:
        close_output(out)
        reader.close()
        for damage in getattr(replayed, "damage", [])[:5]:
            say(f"{replayed.path}: damaged: {damage}")
        say(counters_line(protocol, reader.stats))
        if record:
            say(f"recording: {record}")
    return status


def pump(reader: SampleReader, out, args) -> int:
    """Samples to ``out`` until Ctrl-C, ``--count``/``--duration``, or the end of the source."""
    deadline = None if args.duration is None else time.monotonic() + args.duration
    n = 0
    hinted = False
    while True:
        try:
            samples = reader.read(0.2)
        except DeviceNotResponding as exc:
            say(f"the device stopped answering: {exc}")
            if reader.url.startswith("replay://"):
                say(_replay_driver_hint(reader))
            if reader.recorder is not None:
                say(f"the recording {reader.recorder.path} is intact up to that moment")
            return 1
        except PortGone as exc:
            if not getattr(args, "reconnect", False):
                say(f"the port vanished: {exc}")
                if reader.recorder is not None:
                    say(f"the recording {reader.recorder.path} is intact up to that moment")
                say("(use --reconnect to wait for the device to come back)")
                return 1
            say(f"the port vanished: {exc}; reconnecting (Ctrl-C to stop)")
            reader.reconnect(on_retry=lambda e, d: say(f"  still away ({e}); next try in {d:g} s"))
            say(f"reconnected to {reader.url}")
            continue
        for sample in samples:
            out.write(sample, reader.seconds(sample))
            n += 1
            if args.count is not None and n >= args.count:
                return 0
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
            return 0
        if reader.finished:
            return 0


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
