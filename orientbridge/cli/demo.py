"""`orientbridge demo`: the main job end to end with no hardware.

A simulated IMU (``imusim://``) -> the orientation core -> the gimbal controller -> simulated
Dynamixel XM430-W350 (``dxlsim://``, wire time of a 1 Mbps bus), through exactly the code paths
`orientbridge follow` uses on real devices. ``--mode follow`` (default): the IMU passes over
the zenith and the gimbal follows it. ``--mode stabilize``: the IMU rides on the gimbal's base,
which rolls and pitches like a boat's deck, and the camera holds a direction in the world.
``--rig 3axis`` adds a roll servo (ID 3): the whole orientation is followed or held. The error
is measured against the simulated IMU's true motion, and the summary ends with the tracking
targets and their verdicts.
"""

from __future__ import annotations

import math
from importlib import resources

from orientbridge.cli import _gimbal
from orientbridge.cli.common import CliError

#: IMU protocols the demo may simulate, first available wins (each has an encoder).
DEMO_PROTOCOLS = ("xsens", "witmotion", "vectornav", "bno08x-rvc", "mavlink")
DEMO_RIGS = {
    "2axis": ("dxlsim://?ids=1,2&model=XM430-W350", "pan ID 1, tilt ID 2"),
    "3axis": ("dxlsim://?ids=1,2,3&model=XM430-W350", "pan ID 1, tilt ID 2, roll ID 3"),
}
#: the demo rig's roll joint (three axes): as fast as pan and tilt
DEMO_ROLL = "[roll]\nid = 3\nmax_speed_deg_s = 240.0\nmax_accel_deg_s2 = 1500.0\n"
DEMO_MOTIONS = {
    "follow": "motion=zenith-pass&period=8&amplitude=150&rate=100",
    "stabilize": "motion=boat&rate=100",
}
#: stabilize: the camera holds this world direction (azimuth 30 deg, 10 deg above the horizon)
#: with the horizon level
STABILIZE_AZIMUTH_DEG = 30.0
STABILIZE_ELEVATION_DEG = 10.0
# kept for callers of the two-axis demo
DEMO_SERVOS = DEMO_RIGS["2axis"][0]
DEMO_MOTION = DEMO_MOTIONS["follow"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo",
        help="follow (or stabilize) end to end on simulated devices (no hardware needed)",
        description=(
            "Runs `follow` with a simulated IMU passing over the zenith and a simulated "
            "Dynamixel pan-tilt: live pan, tilt, tracking error and gimbal-lock events, then "
            "a summary with the tracking targets. --mode stabilize puts the IMU on the "
            "gimbal's base, moving like a boat's deck, and holds a world direction; --rig "
            "3axis adds a roll servo. Ends after --duration seconds (exit status 0) or at "
            "Ctrl-C (130)."
        ),
    )
    p.add_argument(
        "--duration", type=float, default=10.0, metavar="S", help="run for S seconds (default 10)"
    )
    p.add_argument(
        "--mode",
        choices=("follow", "stabilize"),
        default="follow",
        help="follow the IMU (default), or stabilize: IMU on the base, camera held in the world",
    )
    p.add_argument(
        "--rig",
        choices=tuple(DEMO_RIGS),
        default="2axis",
        help="2axis: pan-tilt (default); 3axis: pan-tilt-roll",
    )
    p.add_argument("--quiet", action="store_true", help="no live lines, only events and summary")
    p.set_defaults(func=run)


def demo_protocol() -> str:
    """The first of DEMO_PROTOCOLS that is registered and can be simulated."""
    from orientbridge import protocols

    for name in DEMO_PROTOCOLS:
        try:
            cls = protocols.get_protocol(name)
        except (KeyError, ValueError, LookupError):
            continue
        if getattr(cls, "encode_sample", None) is not None:
            return name
    raise CliError("no simulable IMU protocol is installed; reinstall orientbridge", status=3)


def demo_config(rig: str = "2axis"):
    """The demo rig's GimbalConfig: demo.toml (plus a roll table on three axes)."""
    import tomllib

    from orientbridge.gimbal.config import parse_config

    text = resources.files("orientbridge.gimbal").joinpath("demo.toml").read_text()
    if rig == "3axis":
        text += "\n" + DEMO_ROLL
    return parse_config(tomllib.loads(text), "demo.toml").with_port(DEMO_RIGS[rig][0])


def stabilize_target() -> tuple[float, float, float, float]:
    """The world orientation the stabilize demo holds: a level camera looking at azimuth
    STABILIZE_AZIMUTH_DEG, STABILIZE_ELEVATION_DEG above the horizon (ENU)."""
    from orientbridge.gimbal.kinematics import quat_from_joints

    q = quat_from_joints(
        math.radians(STABILIZE_AZIMUTH_DEG), math.radians(STABILIZE_ELEVATION_DEG), 0.0
    )
    return tuple(float(c) for c in q)


def true_orientation(reader):
    """The simulated IMU's true orientation (ENU/FLU) at a host time, from its port: what the
    demo measures the error against. None before the port's first sample."""
    port = reader.port
    motion = port.sim.motion

    def at(t: float):
        sim_t = port.motion_time(t)
        return None if sim_t is None else tuple(float(c) for c in motion.q(sim_t))

    return at


def run(args) -> int:
    from orientbridge.gimbal.stabilize import StabilizeMode
    from orientbridge.gimbal.tracking import target_lines
    from orientbridge.streaming import SampleReader

    if not args.duration > 0:
        raise CliError(f"--duration must be > 0 seconds, got {args.duration}; e.g. --duration 5")
    protocol = demo_protocol()
    config = demo_config(args.rig)
    imu_url = f"imusim://{protocol}?{DEMO_MOTIONS[args.mode]}"
    servos, named = DEMO_RIGS[args.rig]
    print(f"demo: IMU {imu_url}")
    tilt = config.tilt
    lo, hi = math.degrees(tilt.min_angle), math.degrees(tilt.max_angle)
    print(
        f"demo: servos {servos} ({named}; tilt limits {lo:g} to {hi:g} deg, so it can pass "
        "over the top)"
    )
    mode = None
    if args.mode == "stabilize":
        mode = StabilizeMode(stabilize_target(), config.mount)
        what = "orientation" if args.rig == "3axis" else "direction"
        print(
            f"demo: the IMU rides on the base (a boat's deck); the camera holds the world "
            f"{what} azimuth {STABILIZE_AZIMUTH_DEG:g} deg, elevation "
            f"{STABILIZE_ELEVATION_DEG:g} deg"
        )
    reader = SampleReader(imu_url, protocol)
    reader.__enter__()
    return _gimbal.run_follow(
        reader,
        config,
        command="demo",
        duration=args.duration,
        keep_torque=False,
        recover=True,
        quiet=args.quiet,
        mode=mode,
        reference=true_orientation(reader),
        summary_extra=lambda report: target_lines(report, args.mode),
    )
