"""Network options shared by stream, follow, view, goto (--publish) and by listen, follow and
view (a zenoh:KEY or ros2:TOPIC source): one code path for both transports."""

from __future__ import annotations

import argparse
import math

from orientbridge.cli._contract import FAILURE, IMU_SOURCE
from orientbridge.cli.common import CliError

_FRAME_EXAMPLE = "e.g. --frame-id imu_link --parent-frame world"


def add_session_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--zenoh-connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint to connect to (a peer or a zenohd router), e.g. tcp/10.0.0.5:7447; "
        "repeatable. With endpoints, multicast scouting is off",
    )
    p.add_argument(
        "--zenoh-listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint to listen on for peers, e.g. tcp/0.0.0.0:7447; repeatable",
    )


def _positive_rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f"--joint-rate must be a positive number of Hz, got {text!r}; e.g. --joint-rate 50"
        )
    return value


def add_publish_arguments(
    p: argparse.ArgumentParser, *, imu: bool = True, joints: bool = False
) -> None:
    """--publish (repeatable) and the message options; ``imu``: the command has an IMU to
    publish, ``joints``: a gimbal whose joint states ROS 2 gets."""
    if imu:
        joint_text = (
            ", and the gimbal's sensor_msgs/msg/JointState on /gimbal/joint_states"
            if joints
            else ""
        )
        p.add_argument(
            "--publish",
            action="append",
            default=[],
            metavar="zenoh[:KEY]|ros2[:TOPIC]",
            help="also publish each sample: zenoh[:KEY] sends its JSONL object on KEY (default "
            "orientbridge/<protocol>/imu), ros2[:TOPIC] a sensor_msgs/msg/Imu on TOPIC (default "
            f"/imu/data){joint_text}; repeatable (zenoh and ros2 together). Needs "
            "orientbridge[zenoh] / orientbridge[ros2]",
        )
        p.add_argument(
            "--tf",
            action="store_true",
            help="with --publish ros2: also the IMU's orientation as tf2_msgs/msg/TFMessage on "
            "/tf (--parent-frame -> --frame-id)",
        )
        p.add_argument(
            "--frame-id",
            default="imu_link",
            help="ROS 2 frame id of the IMU (Imu header, tf child; default imu_link)",
        )
        p.add_argument(
            "--parent-frame", default="world", help="ROS 2 /tf parent frame (default world)"
        )
    else:
        p.add_argument(
            "--publish",
            action="append",
            default=[],
            metavar="ros2",
            help="publish the gimbal's sensor_msgs/msg/JointState on /gimbal/joint_states over "
            "ROS 2 while it moves; needs orientbridge[ros2]",
        )
    if joints:
        p.add_argument(
            "--joint-rate",
            type=_positive_rate,
            default=50.0,
            metavar="HZ",
            help="publish joint states at most HZ times a second (default 50)",
        )
    add_session_arguments(p)


def session_options(args):
    from orientbridge.net.zenoh.session import SessionOptions

    try:
        return SessionOptions(
            tuple(getattr(args, "zenoh_connect", ()) or ()),
            tuple(getattr(args, "zenoh_listen", ()) or ()),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


def check_frame(flag: str, name: str) -> None:
    """Refuse a ROS frame id tf2 would not take (empty, spaces, a leading /)."""
    if not name or name != name.strip() or any(c.isspace() for c in name):
        raise CliError(f"{flag} {name!r} is not a frame name; {_FRAME_EXAMPLE}")
    if name.startswith("/"):
        raise CliError(
            f"{flag} {name!r}: ROS 2 frame ids have no leading / (tf2 refuses them); "
            f"type {flag} {name.lstrip('/') or 'imu_link'}"
        )


def check_publish(args, *, source: str | None = None) -> list[str]:
    """The ``--publish`` specs, each refused before anything opens when it cannot work.

    ``source`` is the command's IMU source: publishing back onto the topic or key it reads
    would feed the stream its own samples.
    """
    from orientbridge.net import check_publish as parse
    from orientbridge.net import scheme_of

    specs = list(getattr(args, "publish", None) or [])
    imu = hasattr(args, "tf")
    schemes = []
    for spec in specs:
        scheme = scheme_of(spec)
        if scheme is None or (not imu and scheme != "ros2"):
            wanted = "zenoh[:KEY] or ros2[:TOPIC]" if imu else "ros2"
            raise CliError(f"cannot publish to {spec!r}; type --publish {wanted}")
        if not imu and spec != "ros2":
            raise CliError(
                f"--publish {spec}: {args.command} publishes joint states only, on "
                "/gimbal/joint_states; type --publish ros2"
            )
        if scheme in schemes:
            raise CliError(f"--publish {scheme} is given twice; give each transport once")
        schemes.append(scheme)
        try:
            target = parse(spec)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        if source is not None and scheme_of(source) == scheme:
            _refuse_loop(spec, target, source)
    uses_zenoh = "zenoh" in schemes or scheme_of(source) == "zenoh"
    if (getattr(args, "zenoh_connect", None) or getattr(args, "zenoh_listen", None)) and (
        not uses_zenoh
    ):
        raise CliError("--zenoh-connect/--zenoh-listen need --publish zenoh[:KEY]")
    if imu:
        if args.tf and "ros2" not in schemes:
            raise CliError("--tf publishes over ROS 2: add --publish ros2")
        check_frame("--frame-id", args.frame_id)
        check_frame("--parent-frame", args.parent_frame)
        if args.frame_id == args.parent_frame:
            raise CliError(
                f"--frame-id {args.frame_id!r} is the parent frame too; {_FRAME_EXAMPLE}"
            )
    session_options(args)
    return specs


def _refuse_loop(spec: str, target, source: str) -> None:
    """Refuse publishing where the source reads (its own samples would come back)."""
    from orientbridge.net import check_source, scheme_of

    try:
        heard = check_source(source)
    except ValueError:
        return  # the source's own check says what is wrong with it
    if scheme_of(source) == "ros2":
        same = target.topic == heard.topic
    else:  # Zenoh: a default key or a wildcard may cover the published key
        same = target is None or heard is None or "*" in heard or target == heard
    if same:
        raise CliError(
            f"--publish {spec} would publish onto the source it reads ({source}); name "
            "another topic or key, e.g. --publish ros2:/imu/republished"
        )


def _settings(args, *, imu: bool, joints: bool):
    from orientbridge.net import NetSettings, PublishOptions

    options = PublishOptions(
        frame_id=getattr(args, "frame_id", "imu_link"),
        parent_frame=getattr(args, "parent_frame", "world"),
        tf=bool(getattr(args, "tf", False)),
        imu=imu,
        joints=joints,
        joint_rate_hz=getattr(args, "joint_rate", 50.0),
    )
    return NetSettings(options, session_options(args))


def open_publishers(args, protocol: str, *, imu: bool = True, joints: bool = False) -> list:
    """The publishers ``--publish`` asks for, opened (a CliError says what went wrong)."""
    from orientbridge.cli._io import say
    from orientbridge.extras import MissingExtra
    from orientbridge.net import open_publisher

    settings = _settings(args, imu=imu, joints=joints)
    opened: list = []
    try:
        for spec in getattr(args, "publish", None) or []:
            opened.append(open_publisher(spec, settings, protocol))
            say(f"publishing on {opened[-1].description}")
    except (MissingExtra, ValueError) as exc:
        for p in opened:
            p.close()
        raise CliError(str(exc), status=FAILURE) from None
    except Exception as exc:  # the DDS library refused (no interface, a bad CYCLONEDDS_URI)
        for p in opened:
            p.close()
        raise CliError(f"cannot publish: {exc}", status=FAILURE) from None
    for p in opened:
        for note in getattr(getattr(p, "discovery", None), "notes", ()):
            say(f"note: {note}")
    return opened


def publish_to(args, protocol: str, out):
    """``out``, teed to the publishers ``--publish`` asks for."""
    from orientbridge.net import Tee

    publishers = open_publishers(args, protocol)
    return Tee(out, *publishers) if publishers else out


def joint_observers(publishers) -> list:
    """The ``write_joints`` of the publishers that carry gimbal joints (ROS 2)."""
    return [p.write_joints for p in publishers if hasattr(p, "write_joints")]


def is_source(text: str | None) -> bool:
    """Whether ``text`` names a network source (zenoh[:KEY], ros2[:TOPIC]) rather than a port."""
    from orientbridge.net import is_spec

    return is_spec(text)


def check_source(spec: str) -> None:
    """Refuse a bad zenoh:/ros2: source before anything opens."""
    from orientbridge.net import check_source as parse

    try:
        parse(spec)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def open_source(spec: str, args):
    """A source for ``zenoh[:KEY]`` or ``ros2[:TOPIC][?type=...]``, or a CliError that says
    what to type."""
    from orientbridge.extras import MissingExtra
    from orientbridge.net import open_source as open_

    check_source(spec)
    settings = _settings(args, imu=True, joints=False)
    try:
        return open_(spec, settings)
    except MissingExtra as exc:  # the program lacks a part, as plot without matplotlib
        raise CliError(str(exc), status=FAILURE) from None
    except ValueError as exc:  # the session or reader would not open: the IMU source failed
        raise CliError(str(exc), status=IMU_SOURCE) from None
    except Exception as exc:  # the DDS library refused
        raise CliError(f"cannot open {spec}: {exc}", status=IMU_SOURCE) from None
