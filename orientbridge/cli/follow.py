"""`orientbridge follow`: the gimbal follows an IMU (head tracking, pointing), or, with
``--mode stabilize``, holds a world target while the IMU rides on its moving base."""

from __future__ import annotations

from orientbridge.cli import _gimbal, _net
from orientbridge.cli._io import add_protocol_epilog, check_protocol, open_imu
from orientbridge.cli.common import CliError
from orientbridge.cli.setup import add_setup_argument, check_setup, say_setup, setup_request


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "follow",
        help="make the pan-tilt gimbal follow an IMU's orientation",
        description=(
            "Read an IMU and drive the Dynamixel pan-tilt so the camera points where the IMU's "
            "forward axis points (a pan-tilt-roll: takes its whole orientation), predicted to "
            "when each goal takes effect, with rate limits, gimbal-lock handling and the bus "
            "watchdog armed. --mode stabilize: the IMU is fixed to the gimbal's base and the "
            "camera holds the world target given by --quat, --euler or --look-at while the "
            "base moves. Torque goes off on exit (Ctrl-C, SIGTERM, an error) unless "
            "--keep-torque."
        ),
    )
    p.add_argument(
        "--imu-port",
        required=True,
        help="IMU port: /dev/ttyUSB1, imusim://..., zenoh[:KEY] (an IMU streamed from "
        "another machine with stream --publish), or ros2[:TOPIC][?type=TYPE]: a ROS 2 IMU "
        "driver's sensor_msgs/msg/Imu, or targets as geometry_msgs/msg/QuaternionStamped, "
        "PoseStamped or PointStamped (a point to look at)",
    )
    p.add_argument(
        "--protocol",
        help="IMU protocol: a name listed below, or auto to detect it; not needed for zenoh/ros2",
    )
    add_protocol_epilog(p)
    p.add_argument("--imu-baud", type=int, default=None, help="IMU baud rate (protocol default)")
    p.add_argument("--servo-port", help="servo bus port: /dev/ttyUSB0, dxlsim://?ids=1,2, ...")
    p.add_argument("--config", metavar="FILE", help="gimbal TOML file (see examples/gimbal.toml)")
    p.add_argument("--keep-torque", action="store_true", help="leave torque on at exit")
    p.add_argument(
        "--recover", action="store_true", help="reboot and restore a servo that reports a fault"
    )
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    p.add_argument("--quiet", action="store_true", help="no live lines, only events and summary")
    p.add_argument(
        "--mode",
        choices=("follow", "stabilize"),
        default="follow",
        help="follow: the camera copies the IMU (default); stabilize: the IMU is on the "
        "gimbal's base and the camera holds a world target",
    )
    from orientbridge.cli.goto import NUMBER_LIST

    p._negative_number_matcher = NUMBER_LIST  # "--look-at -1,0,0" is a value, not an option
    target = p.add_mutually_exclusive_group()
    target.add_argument("--quat", metavar="W,X,Y,Z", help="stabilize: world target quaternion")
    target.add_argument(
        "--euler", metavar="SEQ:A,B,C", help="stabilize: world target as Euler angles"
    )
    target.add_argument(
        "--look-at", metavar="X,Y,Z", help="stabilize: world direction (ENU) to hold"
    )
    p.add_argument("--degrees", action="store_true", help="--euler angles are in degrees")
    add_setup_argument(p)
    _net.add_publish_arguments(p, joints=True)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.duration is not None and not args.duration > 0:
        raise CliError(
            f"--duration must be > 0 seconds, got {args.duration}; e.g. --duration 10, or leave "
            "it out to follow until Ctrl-C"
        )
    if args.imu_baud is not None and not args.imu_baud > 0:
        raise CliError(
            f"--imu-baud must be a positive rate in bits/s, got {args.imu_baud}; e.g. "
            "--imu-baud 115200, or leave it out for the protocol's default"
        )
    mode = stabilize_mode(args)
    remote = _net.is_source(args.imu_port)
    if not remote and args.protocol is None:
        raise CliError(
            "--protocol is required for a serial IMU; type --protocol NAME, or --protocol auto "
            "to detect it (`orientbridge follow -h` lists the names)"
        )
    setup = setup_request(args.setup)
    if setup is not None and remote:
        raise CliError("--setup sets up a serial IMU; a network source has nothing to set up")
    if remote:
        _net.check_source(args.imu_port)
    else:
        check_protocol(args.protocol)
        check_setup(args.protocol, setup)
    _net.check_publish(args, source=args.imu_port if remote else None)
    config = _gimbal.load_gimbal_config(args.config, args.servo_port)
    if mode is not None:
        from orientbridge.gimbal.stabilize import StabilizeMode

        mode = StabilizeMode(mode, config.mount)
    _gimbal.warn_latency(config.port)
    if remote:
        reader = _net.open_source(args.imu_port, args)
    else:
        reader = open_imu(
            args.imu_port, args.protocol, args.imu_baud, flag="--imu-port", setup=setup
        )
        say_setup(reader)
    reader.__enter__()
    try:
        publishers = _net.open_publishers(args, reader.protocol or "imu", joints=True)
    except BaseException:
        reader.__exit__(None, None, None)
        raise
    if publishers:
        from orientbridge.net import PublishingSource

        reader = PublishingSource(reader, publishers)
    return _gimbal.run_follow(
        reader,
        config,
        command=args.command,
        duration=args.duration,
        keep_torque=args.keep_torque,
        recover=args.recover,
        quiet=args.quiet,
        joint_observers=_net.joint_observers(publishers),
        mode=mode,
    )


def stabilize_mode(args):
    """The world target of ``--mode stabilize`` (w, x, y, z), None in follow mode; CliError
    for a target in follow mode or none in stabilize mode."""
    given = [f for f in ("quat", "euler", "look_at") if getattr(args, f) is not None]
    if args.mode == "follow":
        if given or args.degrees:
            flag = "--degrees" if not given else "--" + given[0].replace("_", "-")
            raise CliError(
                f"{flag} is a stabilize target: add --mode stabilize, or leave it out to follow "
                "the IMU"
            )
        return None
    if not given:
        raise CliError(
            "--mode stabilize needs the world target to hold: --look-at X,Y,Z (ENU, e.g. "
            "--look-at 1,0,0.2), --euler ZYX:90,-10,0 --degrees or --quat W,X,Y,Z"
        )
    from orientbridge.cli.goto import target_quaternion

    return target_quaternion(args)
