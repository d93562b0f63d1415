"""MAVLink from flight controllers: ATTITUDE and ATTITUDE_QUATERNION. `parser` reads v1 and v2
frames (signed ones checked against a key), `messages` is the generated CRC_EXTRA table, `tlog`
reads ground-station telemetry logs, `sim` is the simulated autopilot (its commands in
`commands`), `setup` sets its message rates as a ground station."""

from orientbridge.protocols.mavlink.parser import (
    MSG_ATTITUDE,
    MSG_ATTITUDE_QUATERNION,
    STX_V1,
    STX_V2,
    MavlinkParser,
    crc16_mcrf4xx,
)
from orientbridge.protocols.mavlink.setup import MavlinkSetup
from orientbridge.protocols.mavlink.sim import (
    SimulatedMavlink,
    encode_attitude,
    encode_attitude_quaternion,
)

__all__ = [
    "MSG_ATTITUDE",
    "MSG_ATTITUDE_QUATERNION",
    "PROTOCOLS",
    "STX_V1",
    "STX_V2",
    "MavlinkParser",
    "MavlinkSetup",
    "SimulatedMavlink",
    "crc16_mcrf4xx",
    "encode_attitude",
    "encode_attitude_quaternion",
]

# the simulated autopilot imusim:// hosts (its factory output as the plain-function hook),
# and its set-up conversation
MavlinkParser.simulator = SimulatedMavlink
MavlinkParser.encode_sample = staticmethod(encode_attitude_quaternion)
MavlinkParser.setup_class = MavlinkSetup

PROTOCOLS = [MavlinkParser]
