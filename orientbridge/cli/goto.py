"""`orientbridge goto`: point the gimbal at one orientation or direction."""

from __future__ import annotations

import math
import re
import sys

from orientbridge.cli import _contract, _gimbal, _net
from orientbridge.cli.common import CliError

#: A comma-separated list of numbers whose first one is negative ("-1,0,0", "-0.5,1e-3").
NUMBER_LIST = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,[-+.\deE]*)*$")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "goto",
        help="point the pan-tilt gimbal at a target orientation or direction",
        description=(
            "Drive the Dynamixel pan-tilt to a target given in the gimbal base frame (Z up, "
            "camera forward = body +X). Moves are rate-limited and never leave the joint "
            "limits. Torque stays on afterwards (the gimbal holds) unless --release."
        ),
    )
    # let "--look-at -1,0,0" and "--quat -0.7,0,0,0.7" through: argparse otherwise takes a
    # value starting with '-' for an option (it only knows plain negative numbers)
    p._negative_number_matcher = NUMBER_LIST
    p.add_argument("--servo-port", help="servo bus port: /dev/ttyUSB0, dxlsim://?ids=1,2, ...")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--quat", metavar="W,X,Y,Z", help="target quaternion, scalar first")
    target.add_argument(
        "--euler",
        metavar="SEQ:A,B,C",
        help="Euler angles, e.g. ZYX:90,-30,0 (radians unless --degrees)",
    )
    target.add_argument("--look-at", metavar="X,Y,Z", help="direction to point the camera at")
    p.add_argument("--degrees", action="store_true", help="--euler angles are in degrees")
    p.add_argument("--config", metavar="FILE", help="gimbal TOML file (see examples/gimbal.toml)")
    p.add_argument("--wait", action="store_true", help="wait until within tolerance")
    p.add_argument(
        "--timeout", type=float, default=10.0, metavar="S", help="give up after S s (default 10)"
    )
    p.add_argument("--release", action="store_true", help="switch torque off when done")
    _net.add_publish_arguments(p, imu=False, joints=True)
    p.set_defaults(func=run)


def target_quaternion(args) -> tuple[float, float, float, float]:
    """The target (w, x, y, z) from --quat, --euler or --look-at; CliError if unusable."""
    from orientbridge.gimbal.kinematics import look_at_quat, unit_quaternion

    if args.quat is not None:
        q = _gimbal.parse_floats(args.quat, 4, "--quat", "--quat 0.924,0,0,0.383")
        if not any(q):
            raise CliError("--quat is zero; a rotation needs a non-zero quaternion, e.g. 1,0,0,0")
        return unit_quaternion(q)  # as convert does: scaled first, so 1e200 is a rotation too
    if args.look_at is not None:
        v = _gimbal.parse_floats(args.look_at, 3, "--look-at", "--look-at 1,0,0.5")
        if not any(v):
            raise CliError("--look-at is the zero vector; give a direction, e.g. 1,0,0.5")
        return tuple(float(c) for c in look_at_quat(v))
    seq, sep, rest = args.euler.partition(":")
    if not sep:
        raise CliError("--euler needs SEQ:A,B,C, e.g. --euler ZYX:90,-30,0 --degrees")
    angles = _gimbal.parse_floats(rest, 3, "--euler", "--euler ZYX:90,-30,0 --degrees")
    if not args.degrees and any(abs(a) > 2 * math.pi for a in angles):
        command = getattr(args, "command", "goto")
        print(
            f"{command}: note: --euler angles are radians; {rest} looks like degrees: add "
            "--degrees if it is",
            file=sys.stderr,
        )
    from orientbridge.rotation import euler_to_quat

    try:
        return tuple(float(c) for c in euler_to_quat(seq, angles, degrees=args.degrees))
    except ValueError as exc:
        raise CliError(f"--euler: {exc}; e.g. --euler ZYX:90,-30,0 --degrees") from None


def _hold_here(rig, status: int) -> int:
    """Interrupted mid-move: the servos stop on the last goal sent and hold there (torque on).

    That goal leads the moving servos by about their braking distance, so they brake onto it
    at their profile acceleration. A goal at the present position instead lies behind a moving
    servo: it overshot it by v^2 / 2a (some 20 degrees at full speed) and swung back.
    """
    print("goto: interrupted; stopping on the last goal sent and holding there", file=sys.stderr)
    return status


def run(args) -> int:
    from orientbridge.dynamixel.errors import DynamixelError
    from orientbridge.gimbal.goto import goto
    from orientbridge.gimbal.rig import GimbalRig, RigError

    if args.degrees and args.euler is None:
        raise CliError("--degrees applies to --euler only; leave it out")
    if not args.timeout > 0:
        raise CliError(f"--timeout must be > 0 seconds, got {args.timeout}; e.g. --timeout 10")
    q = target_quaternion(args)
    _net.check_publish(args)
    config = _gimbal.load_gimbal_config(args.config, args.servo_port)
    _gimbal.warn_latency(config.port)
    publishers = _net.open_publishers(args, "gimbal", imu=False, joints=True)
    try:
        bus = _gimbal.open_bus(config)
    except BaseException:
        for p in publishers:
            p.close()
        raise
    rig = GimbalRig(bus, config)
    rig.joint_observers.extend(_net.joint_observers(publishers))
    release = args.release
    try:
        with _gimbal.sigterm_raises():
            try:
                print("goto: moving (Ctrl-C stops on the last goal and holds)", file=sys.stderr)
                result = goto(rig, config, q, wait=args.wait, timeout=args.timeout)
            except _contract.INTERRUPTS as exc:
                return _hold_here(rig, _contract.interrupted_status(exc))
            except RigError as exc:
                release = rig.torque_on
                raise CliError(str(exc), status=_contract.SERVO_BUS) from None
            except DynamixelError as exc:
                release = True  # a failing bus must not leave the gimbal powered
                raise CliError(f"servo bus: {exc}", status=_contract.SERVO_BUS) from None
            except BaseException:
                release = rig.torque_on  # a crash must not leave the gimbal powered
                raise
        for line in result.lines():
            print(line)
        for note in rig.notes:
            print(f"note: {note}", file=sys.stderr)
        if not args.wait and not result.finished:
            print(
                f"goto: --timeout {args.timeout:g} s stopped the move on its way (the joints move "
                "at most [pan]/[tilt] max_speed_deg_s); it holds there: raise --timeout, e.g. "
                f"--timeout {max(30.0, 3 * args.timeout):g}",
                file=sys.stderr,
            )
            return 1
        if args.wait and not result.reached and result.locked and result.finished:
            margin = math.degrees(config.control.lock_margin)
            print(
                f"goto: the target is within {margin:g} deg of the zenith (gimbal lock): pan "
                "holds where it is, so the pointing error stays; set [control] lock_margin_deg "
                "lower (or tolerance_deg higher) in the gimbal file to reach it",
                file=sys.stderr,
            )
            return 1
        if args.wait and not result.reached:
            tol = math.degrees(config.control.tolerance)
            print(
                f"goto: not within {tol:g} deg after {args.timeout:g} s (raise --timeout, or "
                "[control] tolerance_deg in the gimbal file)",
                file=sys.stderr,
            )
            return 1
        if not args.wait:
            print("goal sent; the servos finish the move (add --wait to wait for arrival)")
        return 0
    finally:
        if release:
            problem = _gimbal.release_quietly(rig)
            if problem:
                print(f"goto: {problem}", file=sys.stderr)
        bus.close()
        for p in publishers:
            p.close()
