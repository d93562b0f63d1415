"""The README device table's set-up figures: per protocol, the time from the start of
`orientbridge setup --rate HZ` to the first sample at the new rate, and the round trips.

Measured on the simulated devices (``imusim://NAME?rate=50&speed=max``), in the device's own
simulated time, with the virtual ports on a stepped clock: the host's own work takes no
simulated time, so the figures are those of the devices' conversations (their answer delays
and output periods), the same on every machine, and no wall time is measured. A real device
adds the serial transfer and the host's turnaround per round trip.

    python tools/setup_figures.py [--rate 200] [PROTOCOL ...]
"""

from __future__ import annotations

import argparse

from orientbridge.ports import virtual
from orientbridge.ports.virtual import SteppedTime
from orientbridge.protocols.setups import BadRequest, format_rate
from orientbridge.setup import configurable_protocols, setup

#: URL options a protocol's simulated device needs for the figure (its default otherwise)
OPTIONS: dict[str, str] = {}


def figure(protocol: str, rate: float) -> tuple[str, str, str, str]:
    stepped = SteppedTime()
    saved, virtual.time = virtual.time, stepped
    try:
        url = f"imusim://{protocol}?rate=50&speed=max{OPTIONS.get(protocol, '')}"
        report = setup(url, protocol, rate=rate)
    except BadRequest as exc:  # no conversation to time (a polled chip): its reason
        return protocol, "-", "-", str(exc).split(":")[0] + " (nothing to time)"
    except Exception as exc:  # a family not finished yet: say so in its row
        return protocol, "-", "-", f"{type(exc).__name__}: {exc}"[:70]
    finally:
        virtual.time = saved
    first = "-" if report.first_sample_s is None else f"{report.first_sample_s * 1e3:.1f} ms"
    return protocol, format_rate(report.rate), str(report.round_trips), first


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rate", type=float, default=200.0, help="the rate asked (Hz, default 200)")
    p.add_argument("protocols", nargs="*", help="default: every protocol with a set-up part")
    args = p.parse_args()
    rows = [figure(name, args.rate) for name in args.protocols or configurable_protocols()]
    print(f"setup --rate {args.rate:g} on imusim://NAME?rate=50 (simulated time)\n")
    print("| protocol | rate set | round trips | first sample at the new rate |")
    print("|---|---:|---:|---:|")
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
