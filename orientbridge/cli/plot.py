"""``orientbridge plot``: a log's orientation, Euler angles and sample intervals as a picture."""

from __future__ import annotations

from pathlib import Path

from orientbridge.cli._contract import FAILURE
from orientbridge.cli._io import add_log_arguments, check_euler, check_protocol, say
from orientbridge.cli._log_input import add_window_arguments, take_files, window
from orientbridge.cli.common import CliError
from orientbridge.cli.export import log_start_wall_ns, many_logs, resolve_protocol

IMAGE_SUFFIXES = (".png", ".svg", ".pdf")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plot",
        help="plot a log: quaternion, Euler angles, gimbal lock, intervals (needs [plot])",
        description="Decode FILE and draw its quaternion components and Euler angles over time, "
        "with the gimbal-lock spans shaded, and a panel of sample intervals showing dropouts "
        "and checksum errors. Needs matplotlib: pip install 'orientbridge[plot]'.",
    )
    add_log_arguments(p)
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="OUT.png (or .svg, .pdf): a derived file, overwritten if it exists",
    )
    p.add_argument(
        "--euler", default="ZYX", metavar="SEQ", help="Euler sequence (default ZYX: yaw pitch roll)"
    )
    add_window_arguments(p)
    p.add_argument(
        "--lock-band",
        type=float,
        default=5.0,
        metavar="DEG",
        help="shade where the gimbal-lock margin is below DEG degrees (default 5)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from orientbridge.extras import MissingExtra
    from orientbridge.plot import plot_file

    protocol = check_protocol(args.protocol)
    seq = check_euler(args.euler)
    out = Path(args.output)
    if out.suffix.lower() not in IMAGE_SUFFIXES:
        raise CliError(f"cannot plot to {args.output!r}; name it OUT.png (or .svg, .pdf)")
    if not out.parent.is_dir():
        raise CliError(f"cannot write {args.output!r}: folder {str(out.parent)!r} does not exist")
    if not 0 <= args.lock_band <= 90:  # the margin from gimbal lock is 0..90 degrees
        raise CliError(
            f"--lock-band must be 0..90 degrees from gimbal lock, got {args.lock_band:g}; "
            "e.g. --lock-band 5"
        )
    files = take_files(args)
    protocol = resolve_protocol(files, protocol)
    start_ns, stop_ns = window(args, log_start_wall_ns(args.file))
    try:
        drawn = plot_file(
            args.file,
            out,
            protocol,
            euler_seq=seq,
            start=None if start_ns is None else start_ns / 1e9,
            stop=None if stop_ns is None else stop_ns / 1e9,
            lock_band_deg=args.lock_band,
            log=many_logs(files, protocol, "jsonl", start_ns, stop_ns, None),
            title=None if len(files) == 1 else args.label,
        )
    except MissingExtra as exc:
        raise CliError(str(exc), status=1) from None
    except (OSError, ValueError) as exc:
        raise CliError(f"cannot plot {args.label}: {exc}", status=FAILURE) from None
    say(
        f"wrote {out}: {drawn['samples']} samples, {len(drawn['dropouts'])} dropouts, "
        f"{len(drawn['lock_spans'])} gimbal-lock spans, {len(drawn['errors'])} error events"
    )
    if drawn["samples"] == 0 and (args.start is not None or args.stop is not None):
        say(f"{args.label}: no samples in the chosen range; the picture is empty")
    elif drawn["samples"] == 0:
        say(f"no sample decoded from {args.label}: the picture is empty")
        return FAILURE
    return 0
