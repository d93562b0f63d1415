"""``orientbridge export``: a log as MCAP (Foxglove), CSV (pandas, spreadsheets), JSON Lines or
a rosbag2 folder (ROS 2)."""

from __future__ import annotations

from pathlib import Path

from orientbridge.cli import _contract
from orientbridge.cli._io import (
    add_log_arguments,
    check_euler,
    check_protocol,
    counters_line,
    log_protocol,
    open_source_log,
    say,
)
from orientbridge.cli._log_input import add_window_arguments, take_files, window
from orientbridge.cli.common import CliError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export",
        help="export a log to MCAP (Foxglove), CSV, JSON Lines or Parquet",
        description="Decode FILE (.oblog, .tlog or a raw capture) and write OUT in the format its "
        "suffix names: .mcap (Foxglove: foxglove.FrameTransform on /orientbridge/tf, samples on "
        "/orientbridge/imu, raw bytes on /orientbridge/raw; needs orientbridge[mcap]), .csv "
        "(header row, one row per sample), .jsonl (the stream/replay JSON Lines) or .parquet (the "
        "CSV's columns, typed; needs orientbridge[parquet]); with --format rosbag2, OUT is a new "
        "folder: a ROS 2 bag (sensor_msgs/msg/Imu on /imu/data, /tf; MCAP storage, needs "
        "orientbridge[mcap]) for ros2 bag play and Foxglove. The log is read in bounded chunks, "
        "so any length fits in memory; --from/--to export a window. A damaged log exports what "
        "was valid and says what was not.",
    )
    add_log_arguments(p)
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="OUT.mcap, .csv, .jsonl, .parquet: a derived file, overwritten if it exists; or "
        "a folder to create (rosbag2, never overwritten)",
    )
    p.add_argument(
        "--format",
        metavar="FORMAT",
        help="rosbag2 (OUT is a folder to create), or a suffix's format (mcap, csv, jsonl, ...) "
        "to override the suffix",
    )
    p.add_argument(
        "--euler",
        default="ZYX",
        metavar="SEQ",
        help="Euler sequence of the CSV angle columns: 3 axes, uppercase intrinsic (default ZYX)",
    )
    p.add_argument(
        "--parent-frame", default="world", help="MCAP/rosbag2 tf parent frame (default world)"
    )
    p.add_argument(
        "--frame-id",
        default="imu_link",
        help="MCAP/rosbag2 tf child frame, the Imu's frame id (default imu_link)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_window_arguments(p)
    p.set_defaults(func=run)


def check_paths(source: str, output: str, fmt: str | None = None) -> str:
    """The export format of ``output`` (or ``fmt``); refuses missing files and folders, or
    overwriting FILE or an existing folder."""
    from orientbridge.export import format_for

    try:
        fmt = format_for(output, fmt)
    except ValueError as exc:
        raise CliError(
            f"{exc} (-o run.mcap, -o run.csv, -o run.jsonl, -o run.parquet, or -o run_bag "
            "--format rosbag2)"
        ) from None
    if fmt == "rosbag2" and Path(output).exists():
        raise CliError(
            f"-o {output} exists already; a rosbag2 export creates a new folder: name another"
        )
    parent = Path(output).parent
    if not parent.is_dir():
        raise CliError(f"cannot write {output!r}: folder {str(parent)!r} does not exist")
    if Path(output).resolve() == Path(source).resolve():
        raise CliError(f"-o {output} would overwrite the log itself; name another file")
    return fmt


def check_frames(parent: str, child: str) -> None:
    """Refuse tf frame names Foxglove cannot build a tree from (empty, blank or equal)."""
    example = "e.g. --parent-frame world --frame-id imu_link"
    for flag, name in (("--parent-frame", parent), ("--frame-id", child)):
        if not name.strip() or name != name.strip():
            raise CliError(f"{flag} {name!r} is not a frame name; {example}")
    if parent == child:
        raise CliError(f"--frame-id {child!r} is the parent frame too; {example}")


def many_logs(files, protocol, fmt, start_ns, stop_ns, progress):
    """A `LogChunks` over several files read as one, or None for one file (export_log opens
    it)."""
    if len(files) == 1:
        return None
    from orientbridge.export import LogChunks
    from orientbridge.export.writer import writer_class
    from orientbridge.logs import open_logs

    wants = writer_class(fmt).wants_records
    return LogChunks(
        files[0], protocol, keep_records=wants, start_ns=start_ns, stop_ns=stop_ns,
        progress=progress, reader=open_logs(files),
    )  # fmt: skip


def log_start_wall_ns(path: str) -> int | None:
    """The wall-clock start the log's header knows (for ISO --from/--to), or None."""
    from orientbridge.logs import open_log

    try:
        with open_log(path) as log:
            return log.header.start_wall_ns
    except (OSError, ValueError):
        return None


def resolve_protocol(files: str | list[str], protocol: str | None):
    """The protocol of the log ``files`` (as replay chooses it: given, auto, or the header's),
    resolved once (`orientbridge.protocols.resolve`) to be handed down, with the files' own
    problems named first (see `open_source_log`)."""
    from orientbridge.protocols import resolve

    files = [files] if isinstance(files, str) else files
    log = open_source_log(files)
    try:
        return resolve(log_protocol(log, files[0], protocol))
    finally:
        log.close()


def run(args) -> int:
    from orientbridge.export import export_log
    from orientbridge.export.progress import ProgressBar
    from orientbridge.extras import MissingExtra

    protocol = check_protocol(args.protocol)
    seq = check_euler(args.euler)
    files = take_files(args)
    for source in files[1:]:
        check_paths(source, args.output, args.format)
    fmt = check_paths(args.file, args.output, args.format)
    check_frames(args.parent_frame, args.frame_id)
    protocol = resolve_protocol(files, protocol)
    start_ns, stop_ns = window(args, log_start_wall_ns(args.file))
    bar = ProgressBar(f"export {Path(args.file).name}", enabled=not args.quiet)
    try:
        log = many_logs(files, protocol, fmt, start_ns, stop_ns, bar)
        report = export_log(
            args.file,
            args.output,
            protocol,
            euler_seq=seq,
            parent_frame=args.parent_frame,
            child_frame=args.frame_id,
            start_ns=start_ns,
            stop_ns=stop_ns,
            progress=bar,
            fmt=fmt,
            log=log,
        )
    except MissingExtra as exc:
        raise CliError(str(exc), status=1) from None
    except (OSError, ValueError) as exc:
        raise CliError(f"cannot export {args.label}: {exc}", status=1) from None
    finally:
        bar.close()
    what = f"{report.samples} samples"
    if report.messages:
        what += " (" + ", ".join(f"{n} on {t}" for t, n in report.messages.items()) + ")"
    say(f"wrote {report.path}: {what}")
    if not report.timed:
        say(
            f"{args.file} is a raw capture without timing: t is empty; "
            f"{'bag' if fmt == 'rosbag2' else 'MCAP'} log times are wire-time estimates at the "
            "baud rate"
        )
    for damage in report.damage[:5]:
        say(f"{args.label}: damaged, not exported: {damage}")
    if len(report.damage) > 5:
        say(f"{args.label}: {len(report.damage) - 5} more damaged stretches")
    s = report.stats
    if s.checksum_errors or s.skipped_bytes or s.bad_quaternions:
        say(
            f"skipped as malformed: {s.checksum_errors} checksum errors, {s.skipped_bytes} bytes, "
            f"{s.bad_quaternions} bad quaternions"
        )
    say(counters_line(report.protocol, report.stats))
    if report.samples == 0:
        say(f"no sample decoded from {args.label}: {report.path} holds none")
        if s.frames == 0 and s.bytes > 0:
            say(
                f"{s.bytes} bytes read but no {report.protocol} frame decoded: wrong --protocol? "
                "(--protocol auto finds out)"
            )
        return _contract.FAILURE
    return _contract.OK
