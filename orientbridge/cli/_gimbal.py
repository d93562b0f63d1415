"""Pieces the gimbal subcommands (goto, follow, demo) share: config, bus, signals, checks."""

from __future__ import annotations

import math
import sys

from orientbridge.cli import _contract
from orientbridge.cli.common import CliError

# the contract's signal mechanics (docs/cli.md), under the names the gimbal commands use
Terminated = _contract.Terminated
EXIT_SIGNALS = _contract.EXIT_SIGNALS
SIGNAL_STATUS = _contract.SIGNAL_STATUS
signals_held = _contract.signals_held
#: SIGTERM and SIGHUP raise `Terminated` (already so under `orientbridge.cli.main`)
sigterm_raises = _contract.terminating


def load_gimbal_config(path, servo_port):
    from orientbridge.gimbal.config import ConfigError, load_config

    try:
        config = load_config(path).with_port(servo_port)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    if not config.port:
        raise CliError(
            "no servo port: add --servo-port PORT (e.g. /dev/ttyUSB0 or dxlsim://?ids=1,2) "
            "or set [bus] port in the gimbal file"
        )
    return config


def warn_latency(port: str) -> None:
    """Print the FTDI latency-timer advice when the adapter is above 1 ms (Linux)."""
    from orientbridge.dynamixel.latency import latency_warning

    text = latency_warning(port)
    if text:
        print(f"warning: {text}", file=sys.stderr)


def open_bus(config):
    """Open the DynamixelBus the config names; a port that will not open is a CliError."""
    from orientbridge.dynamixel.bus import DynamixelBus
    from orientbridge.dynamixel.errors import BusError, PortOpenError

    bus = DynamixelBus(config.port, config.baudrate, config.protocol)
    try:
        bus.open()
    except PortOpenError as exc:  # says what failed and what to type instead
        raise CliError(f"servo port: {exc}", status=3) from None
    except (BusError, OSError) as exc:
        raise CliError(
            f"cannot open servo port {config.port} at {config.baudrate} baud ({exc}); check the "
            "device path (ls /dev/ttyUSB*), permissions (dialout group) and [bus] baudrate",
            status=3,
        ) from None
    return bus


def parse_floats(text: str, count: int, what: str, example: str) -> list[float]:
    parts = [p for p in text.replace(" ", "").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise CliError(f"{what} needs {count} comma-separated finite numbers, e.g. {example}")
    return values


def release_quietly(rig) -> str | None:
    """Torque off; returns an error text instead of raising (used while already failing).
    Signals wait until it is done."""
    with signals_held():
        try:
            rig.release()
        except Exception as exc:  # the bus may be the thing that failed
            return f"could not switch torque off: {exc}"
    return None


def run_follow(
    reader,
    config,
    *,
    command,
    duration,
    keep_torque,
    recover,
    quiet,
    joint_observers=(),
    mode=None,
    reference=None,
    summary_extra=None,
) -> int:
    """A follow loop with the torque-safety wrapper, live view and summary (follow and demo).

    ``reader`` is an entered SampleReader; it is closed here. Torque goes off at the end,
    after Ctrl-C, SIGTERM or any error, unless ``keep_torque``. ``joint_observers`` get the
    joints read back each cycle (`GimbalRig.joint_observers`: publishing joint states).
    ``mode`` and ``reference`` go to `FollowLoop` (stabilize mode; the simulation's truth);
    ``summary_extra(report)`` gives lines printed after the summary's own.
    """
    from orientbridge.dynamixel.errors import DynamixelError
    from orientbridge.gimbal.follow import FollowError, FollowLoop
    from orientbridge.gimbal.live import LiveView
    from orientbridge.gimbal.rig import GimbalRig, RigError
    from orientbridge.streaming import PortGone

    bus = None
    try:
        bus = open_bus(config)
        rig = GimbalRig(bus, config)
        rig.joint_observers.extend(joint_observers)
        loop = FollowLoop(reader, rig, config, recover=recover, mode=mode, reference=reference)
        status = 0
        with sigterm_raises():
            try:
                loop.start()
                for note in rig.notes:
                    print(f"note: {note}", file=sys.stderr)
                loop.run(duration=duration, on_cycle=LiveView(quiet=quiet))
            except _contract.INTERRUPTS as exc:
                status = _contract.interrupted_status(exc)
            except PortGone as exc:
                print(f"IMU port gone ({exc}); stopping", file=sys.stderr)
                status = _contract.IMU_SOURCE
            except (FollowError, RigError, DynamixelError) as exc:
                print(f"orientbridge {command}: error: {exc}", file=sys.stderr)
                status = _contract.SERVO_BUS
            finally:
                with signals_held() as caught:
                    if loop.started:
                        try:
                            loop.close(keep_torque=keep_torque)
                        except Exception as exc:
                            print(f"could not switch torque off: {exc}", file=sys.stderr)
                            status = status or _contract.SERVO_BUS
                    else:
                        release_quietly(rig)
                if caught:
                    status = status or _contract.status_of(caught[0])
        report = loop.finish()
        if status == _contract.OK and report.samples == 0:
            hint = getattr(reader, "stall_hint", None) or "check --protocol"
            print(f"orientbridge {command}: no IMU sample decoded: {hint}", file=sys.stderr)
            status = _contract.FAILURE
        print("summary")
        for line in report.summary_lines():
            print(f"  {line}")
        stats = bus.stats
        print(
            f"  bus stats      tx {stats.tx}, ok {stats.rx_ok}, timeouts {stats.timeouts}, "
            f"crc errors {stats.crc_errors}, retries {stats.retries}, failures {stats.failures}"
        )
        refused = stats.stale_replies + stats.wrong_length + stats.unexpected_id
        if refused or stats.unconfirmed_hardware_errors:
            print(
                f"  bus refused    {refused} replies to no request waiting ({stats.stale_replies} "
                f"late, {stats.wrong_length} wrong length, {stats.unexpected_id} other ID), "
                f"{stats.unconfirmed_hardware_errors} unconfirmed fault reports"
            )
        source = getattr(reader, "stats", None)
        if source is not None and (source.bad_quaternions or source.unknown_frames):
            print(
                f"  IMU source     {source.bad_quaternions} orientations refused (zero/NaN/inf), "
                f"{source.unknown_frames} malformed messages skipped"
            )
        for line in summary_extra(report) if summary_extra is not None else ():
            print(f"  {line}")
        return status
    finally:
        if bus is not None:
            bus.close()
        reader.__exit__(None, None, None)
