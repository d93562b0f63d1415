"""What the io subcommands (stream, record, replay) share: arguments, checks, the print loop."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from orientbridge.cli._contract import FAILURE, IMU_SOURCE, USAGE, stdout_gone
from orientbridge.cli.common import AUTO, CliError
from orientbridge.output import FORMATS, make_output
from orientbridge.protocols import ParserStats, get_protocol, names
from orientbridge.protocols.frames import to_ros_enu_flu

_EULER = re.compile(r"^([xyz]{3}|[XYZ]{3})$")


def add_port_arguments(p: argparse.ArgumentParser, protocol_required: bool = True) -> None:
    p.add_argument(
        "--port",
        required=True,
        help="device path (/dev/ttyUSB0, COM3) or URL (replay://FILE, imusim://PROTOCOL, ...)",
    )
    p.add_argument("--protocol", required=protocol_required, help=PROTOCOL_HELP)
    add_protocol_epilog(p)
    p.add_argument(
        "--baud",
        type=baud_argument,
        help="baud rate (default: the protocol's default), or auto to try the common rates",
    )


def baud_argument(text: str) -> int | str:
    if text.lower() == "auto":
        return "auto"
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"bad baud rate {text!r}: type a number (--baud 115200) or --baud auto"
        ) from None


def number_argument(kind: type, flag: str, example: str):
    """An argparse ``type=`` for ``flag`` that says what to type when the text is no number."""
    what = "a whole number" if kind is int else "a number"

    def convert(text: str):
        try:
            return kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {what}: type e.g. {flag} {example}"
            ) from None

    return convert


def add_output_arguments(p: argparse.ArgumentParser, formats=FORMATS) -> None:
    p.add_argument(
        "--format",
        choices=formats,
        help="output: live table (default on a terminal), jsonl (default otherwise) or csv",
    )
    p.add_argument(
        "--euler",
        default="ZYX",
        metavar="SEQ",
        help="Euler sequence for the table: 3 axes, uppercase intrinsic (default ZYX)",
    )
    p.add_argument(
        "--frame",
        choices=("device", "enu"),
        default="device",
        help="device: q, accel, gyro, mag as the protocol reports them (default); enu: "
        "re-expressed in ROS REP-103 world ENU / body FLU (the device's own Euler angles, which "
        "belong to its frame, are dropped)",
    )


PROTOCOL_HELP = "IMU protocol: a name listed below, or auto to detect it from the first bytes"


def protocols_epilog() -> str:
    """The --help paragraph listing every protocol name with the devices that speak it."""
    rows = [(name, getattr(get_protocol(name), "devices", "") or "") for name in names()]
    rows.append((AUTO, "detect it from the first bytes (polled devices such as bno055 excepted)"))
    width = max(len(name) for name, _ in rows)
    return "protocols (--protocol NAME):\n" + "\n".join(
        f"  {name:<{width}}  {devices}".rstrip() for name, devices in rows
    )


def add_protocol_epilog(p) -> None:
    """List the protocols in ``p``'s --help (built only when help is asked for)."""
    p.lazy_epilog = protocols_epilog


def check_protocol(name: str | None) -> str | None:
    if name is None or name == AUTO:
        return name
    try:
        get_protocol(name)  # imports its family only
    except ValueError:
        known = names()
        listed = "; ".join(f"{n} ({getattr(get_protocol(n), 'devices', '') or n})" for n in known)
        raise CliError(
            f"unknown protocol {name!r}; type --protocol auto to detect it, or one of: "
            f"{listed or 'none'}"
        ) from None
    return name


def check_euler(seq: str) -> str:
    if not _EULER.match(seq) or seq[0] == seq[1] or seq[1] == seq[2]:
        raise CliError(
            f"bad Euler sequence {seq!r}; type three axis letters without repeats next to each "
            "other, uppercase intrinsic or lowercase extrinsic, e.g. --euler ZYX or --euler xyz"
        )
    return seq


def check_baud(baud: int | str | None) -> int | str | None:
    if isinstance(baud, int) and baud <= 0:
        raise CliError(f"bad baud rate {baud}; type a positive rate, e.g. --baud 115200")
    return baud


def check_positive(value: float | None, flag: str, example: str) -> float | None:
    """``None`` or a positive ``value`` of option ``flag``; refused otherwise."""
    if value is not None and not value > 0:
        raise CliError(f"bad {flag} {value:g}; type a positive value, e.g. {flag} {example}")
    return value


def port_hint(port: str) -> str:
    """What to check when ``port`` does not open: a device path, or a URL's own options."""
    if "://" in port:
        return "check the URL (see docs/streaming.md: replay://FILE, imusim://PROTOCOL, ...)"
    return (
        "check the name (`orientbridge ports` lists serial ports) and your permission to use "
        "it (on Linux: the dialout group)"
    )


def parse_speed(text: str) -> float:
    """``max`` -> infinity; a positive factor otherwise."""
    if text.lower() == "max":
        return float("inf")
    try:
        speed = float(text)
    except ValueError:
        speed = float("nan")
    if not speed > 0:
        raise CliError(f"bad speed {text!r}; type a positive factor (--speed 2) or --speed max")
    return speed


class EnuOutput:
    """An output that writes every sample re-expressed in ROS REP-103 ENU/FLU (``--frame enu``)."""

    def __init__(self, out):
        self._out = out

    def write(self, sample, t: float | None) -> None:
        self._out.write(to_ros_enu_flu(sample), t)

    def __getattr__(self, name):
        return getattr(self._out, name)


def open_output(args, title: str, stats, flush_every: int = 1):
    fmt = args.format or ("table" if sys.stdout.isatty() else "jsonl")
    seq = check_euler(args.euler)
    if fmt == "table":
        out = make_output(fmt, sys.stdout, euler_seq=seq, title=title, stats=stats)
    else:
        out = make_output(fmt, sys.stdout, flush_every, euler_seq=seq)
    return EnuOutput(out) if getattr(args, "frame", "device") == "enu" else out


def counters_line(protocol: str, stats: ParserStats) -> str:
    s = stats
    return (
        f"{protocol}: {s.samples} samples from {s.frames} frames ({s.bytes} bytes); "
        f"{s.checksum_errors} checksum errors, {s.resyncs} resyncs, {s.skipped_bytes} bytes "
        f"skipped, {s.unknown_frames} unknown frames, {s.bad_quaternions} bad quaternions"
    )


def no_frame_hints(protocol: str, stats: ParserStats, parser, read: str, wrong: str) -> list[str]:
    """What to print when bytes came but no ``protocol`` frame decoded: the parser's own
    reading of its counters when it has one (a MAVLink key that does not match), else the
    generic ``wrong`` advice (e.g. "wrong --protocol or --baud?")."""
    advice = parser.advice() if parser is not None else []
    if advice:
        return advice
    return [
        f"{stats.bytes} bytes {read} but no {protocol} frame decoded: {wrong} "
        "(--protocol auto finds out)"
    ]


def say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def close_output(out) -> None:
    """Close ``out`` (None: nothing opened yet) without raising: the command's clean-up (the
    port, the recording, the counters) must go on. The contract still ends the command as the
    failure says: BROKEN_PIPE for a reader gone, one line and status 1 for a full disk."""
    if out is None:
        return
    try:
        out.close()
    except BrokenPipeError:
        stdout_gone()
    except OSError:
        pass  # remembered by the guarded stdout, reported once at the end


def imu_port_error(port: str, exc: Exception, flag: str = "--port") -> CliError:
    """The refusal for an IMU port that did not open (exit status IMU_SOURCE)."""
    from orientbridge.ports.locks import PortInUse

    if isinstance(exc, PortInUse):
        return CliError(f"{exc}; stop it first, or give another {flag}", status=IMU_SOURCE)
    return CliError(f"cannot open {port}: {exc}; {port_hint(port)}", status=IMU_SOURCE)


def check_record_path(path: str | None, force: bool = False) -> str | None:
    """A recording path that may be created: a known suffix, an existing folder, and no
    existing file unless ``force`` (a log is never overwritten silently)."""
    from orientbridge.logs import WRITERS

    if path is None:
        return None
    suffix = Path(path).suffix.lower()
    if suffix not in WRITERS:
        raise CliError(
            f"cannot record to {path!r}: unknown suffix {suffix or '(none)'}; "
            f"name it FILE.oblog (native log) or FILE.bin (raw bytes)"
        )
    parent = Path(path).parent
    if not parent.is_dir():
        raise CliError(f"cannot record to {path!r}: folder {str(parent)!r} does not exist")
    if Path(path).is_dir():
        raise CliError(f"cannot record to {path!r}: it is a folder; name a file in it")
    if Path(path).exists() and not force:
        raise CliError(
            f"{path} exists; it is left untouched: name a new file, or add --force to overwrite it"
        )
    return path


def _disk_full(exc: Exception) -> bool:
    from orientbridge.streaming import FULL_ERRNOS

    return isinstance(exc, OSError) and exc.errno in FULL_ERRNOS


def setup_status(exc) -> int:
    """The exit status of a failed set-up (a `SetupError`; docs/cli.md): a refusal before
    anything is done, a device that answered "no" or could not be moved, a port or device that
    will not open or does not answer."""
    from orientbridge.protocols.setups import BadRequest, BaudNotHeard, DeviceRefused

    if isinstance(exc, BadRequest):
        return USAGE
    if isinstance(exc, DeviceRefused | BaudNotHeard):
        return FAILURE
    return IMU_SOURCE


def setup_message(exc, baud_flag: str, auto: bool = False) -> str:
    """The error line of a failed set-up; a device not heard at all (``NoAnswer.unheard``)
    gets the option that names its baud rate (``--port-baud`` on setup, ``--baud`` or
    ``--imu-baud`` on the streaming commands; ``auto``: the option also takes ``auto``)."""
    if not getattr(exc, "unheard", False):
        return str(exc)
    finds = f"; {baud_flag} auto finds it" if auto else ""
    return f"{exc} ({baud_flag} N names the rate it talks at{finds})"


def cannot_record(path: str, exc: OSError) -> CliError:
    """The refusal for a recording file that cannot be created (permissions, read-only disk,
    a full one: then the contract's one line, with nothing kept)."""
    if _disk_full(exc):
        return CliError(f"disk full: {path} keeps 0 records (0.0 s)", status=FAILURE)
    return CliError(
        f"cannot record to {path!r}: {exc.strerror or exc}; name a new file in a folder you "
        "can write to (e.g. ~/run.oblog)",
        status=FAILURE,
    )


def disk_full_line(path: str, full) -> str:
    """The binding one-liner for a recording whose disk filled up (`RecordingFull`)."""
    return f"disk full: {path} keeps {full.records} records ({full.seconds:.1f} s)"


def detect_source(port: str, protocol, baud, *, candidates=None):
    """``--protocol auto`` / ``--baud auto``: detect on the open port, which stays open with
    what it sent (a `Sniffed`, fed to the reader and the recording first: nothing is lost).
    ``protocol``: None or ``auto``, a name, or a resolved protocol (only its rate is detected).

    Returns (protocol, baud, sniffed): the protocol as given, or the detected one resolved;
    sniffed is None when nothing needed detecting.
    """
    if protocol != AUTO and baud != AUTO:
        return protocol, baud, None
    from orientbridge.protocols.detect import DetectionError, detect_open

    if candidates is None and protocol not in (None, AUTO):
        candidates = [protocol]
    rate = None if baud in (None, AUTO) else baud
    say(f"sniffing {port} for {'the protocol' if protocol in (None, AUTO) else protocol} ...")
    try:
        found, sniffed = detect_open(port, rate, protocols=candidates)
    except DetectionError as exc:
        raise CliError(str(exc), status=FAILURE) from None
    except (OSError, ValueError) as exc:
        raise imu_port_error(port, exc) from None
    say(found.reason)
    return found.resolved, found.baudrate, sniffed


def open_imu(
    port: str,
    protocol: str | None,
    baud,
    *,
    record: str | None = None,
    option_texts=(),
    flag: str = "--port",
    sniffed=None,
    setup=None,
    split: dict | None = None,
):
    """A `SampleReader` of ``port``: the protocol (or ``auto``, detected on the open port with
    no byte lost) resolved once and handed down, its ``--option`` entries checked and split,
    the device set up as ``setup`` (``--setup``) asks, the recording created (in parts:
    ``split``); every failure is a `CliError` with the contract's status. The header keeps the
    options typed. ``sniffed``: the port a detection already opened (see `detect_source`)."""
    from orientbridge.cli._options import recorded_options, split_options
    from orientbridge.protocols import resolve
    from orientbridge.streaming import SampleReader

    option_texts = list(option_texts)
    resolved = None if protocol in (None, AUTO) else resolve(protocol)
    if resolved is not None:  # refuse bad options before sniffing or opening
        split_options(resolved, option_texts)
    if sniffed is None:
        protocol, baud, sniffed = detect_source(port, resolved or protocol, baud)
    try:
        if resolved is None:  # detected: resolved now, once
            resolved = resolve(protocol)
        protocol = resolved.name
        setup_errors: tuple[type[Exception], ...] = ()
        if setup is not None:
            from orientbridge.protocols.setups import BadRequest, SetupError
            from orientbridge.setup import check_request

            try:  # a detected protocol: checked once it is known
                check_request(protocol, setup)
            except BadRequest as exc:
                raise CliError(f"--setup: {exc}") from None
            setup_errors = (SetupError,)
        parser_options, driver_options = split_options(resolved, option_texts)
        # a raw .bin keeps received bytes only; some devices' replies mean nothing without requests
        if record and Path(record).suffix.lower() == ".bin" and resolved.polled:
            raise CliError(
                f"cannot record {protocol} to {record!r}: a raw file keeps only the received "
                f"bytes, and {protocol} replies cannot be decoded without the requests; "
                f"name it {Path(record).stem}.oblog (both directions)"
            )
        extra = recorded_options(resolved, option_texts) if option_texts else {}
        try:
            return SampleReader(
                port,
                resolved,
                baud,
                record=record,
                driver_options=driver_options,
                header_extra=extra,
                sniffed=sniffed,
                setup=setup,
                **({"record_split": split} if split else {}),
                **parser_options,
            )
        except setup_errors as exc:
            baud_flag = "--imu-baud" if flag == "--imu-port" else "--baud"
            message = setup_message(exc, baud_flag)
            raise CliError(f"--setup: {message}", status=setup_status(exc)) from None
        except (OSError, ValueError) as exc:
            if record is not None and (
                getattr(exc, "filename", None) == record or _disk_full(exc)
            ):  # a port gives no ENOSPC: the recording could not be created
                raise cannot_record(record, exc) from None
            raise imu_port_error(port, exc, flag) from None
    finally:
        if sniffed is not None:
            sniffed.close()  # handed over to the reader, or not needed after a refusal


#: Received bytes of a log examined by --protocol auto.
SNIFF_BYTES = 1 << 16


def open_source_log(path: str | list[str]):
    """A reader of log ``path`` (several paths: read as one log, `orientbridge.logs.open_logs`),
    or a `CliError` (IMU_SOURCE) that names what is wrong with a file first: missing, empty,
    not gzip, cut inside its header."""
    from orientbridge.logs import open_logs
    from orientbridge.logs.diagnosis import diagnose

    paths = [path] if isinstance(path, str) else list(path)
    for one in paths:
        problem = diagnose(one)
        if problem is not None and problem.fatal:
            raise CliError(problem.text, status=IMU_SOURCE)
    try:
        log = open_logs(paths)
    except FileNotFoundError as exc:
        raise CliError(
            f"no such log file: {exc.filename or paths[0]}; give a recorded .oblog, .tlog or "
            "raw capture",
            status=IMU_SOURCE,
        ) from None
    except (OSError, ValueError) as exc:
        raise CliError(
            f"cannot read {paths[0]}: {exc}; give a log (.oblog, .tlog) or a raw capture file",
            status=IMU_SOURCE,
        ) from None
    problem = diagnose(paths[0], log) if len(paths) == 1 else None
    if problem is not None and problem.fatal:
        log.close()
        raise CliError(problem.text, status=IMU_SOURCE)
    return log


def log_protocol(log, path: str, protocol: str | None):
    """The protocol to decode ``log`` with: ``--protocol`` as given, detected from its first
    received bytes (``auto``, resolved; FAILURE if nothing fits), or the one its header names
    (USAGE, with the real cause, when it names none). A name or a `ResolvedProtocol`: the
    caller resolves it once (`orientbridge.protocols.resolve` returns a resolved one as is)."""
    from orientbridge.logs import RX
    from orientbridge.logs.diagnosis import missing_protocol

    if protocol == AUTO:
        from orientbridge.protocols.detect import DetectionError, detect

        head = bytearray()
        for record in log:
            if record.direction == RX:
                head += record.data
            if len(head) >= SNIFF_BYTES:
                break
        log.damage.clear()  # reported once, by the full pass
        try:
            found = detect(bytes(head[:SNIFF_BYTES]))
        except DetectionError as exc:
            # bare SHTP packets have no checksum to score, so detection does not try them
            hint = (
                "; a BNO08x capture from SPI or I2C: --protocol bno08x-shtp --option transport=spi"
                if "bno08x-shtp" in names()
                else ""
            )
            raise CliError(f"{exc}{hint}", status=FAILURE) from None
        say(found.reason)
        return found.resolved
    if protocol is not None:
        return protocol
    known = log.header.protocol
    if known is None:
        raise CliError(f"{missing_protocol(path, log)}; type --protocol NAME or --protocol auto")
    return check_protocol(known)


def add_log_arguments(p) -> None:
    """FILE and --protocol, for the commands that decode a log (replay, export, plot)."""
    p.add_argument(
        "file",
        metavar="FILE",
        nargs="+",
        help="log or raw capture; several are read as one log in the order given, with time "
        "continuous (the parts of a split recording: run_*.oblog)",
    )
    p.add_argument(
        "--protocol",
        help="IMU protocol: a name listed below, or auto to detect it (default: the one the "
        "log's header names)",
    )
    add_protocol_epilog(p)
