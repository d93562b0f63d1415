"""How the DDS participant finds others, from ROS 2's environment variables (Jazzy rules).

- ``ROS_DOMAIN_ID``: the DDS domain, 0..232 (default 0); other ROS 2 nodes must use the same.
- ``ROS_AUTOMATIC_DISCOVERY_RANGE``: ``SUBNET`` (default: DDS multicast discovery on the LAN),
  ``LOCALHOST`` (this machine only), ``OFF`` (no automatic discovery) or ``SYSTEM_DEFAULT``
  (Cyclone DDS's own defaults). ``ROS_LOCALHOST_ONLY=1`` (older, deprecated) means LOCALHOST.
- ``ROS_STATIC_PEERS``: ``;``-separated hosts to contact by unicast besides (SUBNET).
- ``CYCLONEDDS_URI``: a Cyclone DDS configuration (XML text or file URIs, comma-separated),
  applied after the settings above, so it can override them.

LOCALHOST is stricter here than ROS 2's own rmw_cyclonedds (which only turns multicast off):
the participant uses the loopback interface alone (127.0.0.1), multicast is disabled, and
discovery goes by unicast to the peer 127.0.0.1 at the ports of participant indices 0..32, so
no packet leaves 127.0.0.0/8. That is the mode every test runs in.
"""

from __future__ import annotations

import ipaddress
import os
from collections.abc import Mapping
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

__all__ = ["MAX_DOMAIN_ID", "RANGES", "Discovery", "loopback_has_multicast_flag"]

#: ROS 2 allows domain ids 0..232 (the RTPS port formula runs out past it)
MAX_DOMAIN_ID = 232
RANGES = ("SUBNET", "LOCALHOST", "OFF", "SYSTEM_DEFAULT")
#: participant indices probed on each unicast peer (rmw_cyclonedds uses 32 as well)
MAX_PARTICIPANT_INDEX = 32
#: Linux's IFF_MULTICAST interface flag
_IFF_MULTICAST = 0x1000


def loopback_has_multicast_flag(flags_file: str = "/sys/class/net/lo/flags") -> bool:
    """Whether the loopback interface carries the MULTICAST flag (Linux; True elsewhere).

    Without it, Cyclone DDS probes at every domain creation whether ``lo`` can multicast
    anyway (one TTL-0 datagram to 239.255.0.1 on ``lo``), before any configuration applies;
    with it, LOCALHOST mode sends no multicast packet at all.
    """
    try:
        with open(flags_file) as f:
            return bool(int(f.read().strip(), 16) & _IFF_MULTICAST)
    except (OSError, ValueError):
        return True  # not Linux (macOS's lo0 has the flag): no such probe


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Discovery:
    """Domain, discovery range and peers of the participant; `from_env` reads ROS 2's variables."""

    domain_id: int = 0
    range: str = "SUBNET"
    static_peers: tuple[str, ...] = ()
    cyclonedds_uri: str | None = None

    def __post_init__(self):
        if isinstance(self.domain_id, bool) or not 0 <= self.domain_id <= MAX_DOMAIN_ID:
            raise ValueError(
                f"ROS 2 domain id {self.domain_id} is out of range: use 0..{MAX_DOMAIN_ID} "
                "(export ROS_DOMAIN_ID=0, or unset it for 0)"
            )
        if self.range not in RANGES:
            raise ValueError(
                f"ROS_AUTOMATIC_DISCOVERY_RANGE={self.range} is not one of {', '.join(RANGES)}; "
                "e.g. export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
            )

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> Discovery:
        """The discovery ROS 2's environment variables ask for; ValueError saying what to type."""
        env = os.environ if env is None else env
        text = env.get("ROS_DOMAIN_ID", "").strip()
        try:
            domain = int(text) if text else 0
        except ValueError:
            raise ValueError(
                f"ROS_DOMAIN_ID={text!r} is not a number: use 0..{MAX_DOMAIN_ID} "
                "(export ROS_DOMAIN_ID=0, or unset it for 0)"
            ) from None
        scope = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() or "SUBNET"
        if env.get("ROS_LOCALHOST_ONLY", "").strip() == "1":
            scope = "LOCALHOST"
        peers = tuple(p.strip() for p in env.get("ROS_STATIC_PEERS", "").split(";") if p.strip())
        uri = env.get("CYCLONEDDS_URI", "").strip() or None
        return cls(domain, scope, peers, uri)

    @property
    def localhost(self) -> bool:
        return self.range == "LOCALHOST"

    @property
    def notes(self) -> list[str]:
        """What the user should know about these settings (peers that cannot be used...)."""
        out = []
        if self.localhost and any(not _is_loopback(p) for p in self.static_peers):
            out.append(
                "ROS_STATIC_PEERS outside this machine are ignored in LOCALHOST mode (the "
                "participant uses the loopback interface only)"
            )
        if self.range in ("OFF", "SYSTEM_DEFAULT") and self.static_peers:
            out.append(
                f"ROS_STATIC_PEERS are ignored with ROS_AUTOMATIC_DISCOVERY_RANGE={self.range}"
            )
        if self.cyclonedds_uri:
            out.append("CYCLONEDDS_URI applies on top of these settings and may override them")
        return out

    def describe(self) -> str:
        """One line for the user: domain and range."""
        where = {
            "SUBNET": "DDS discovery on the LAN",
            "LOCALHOST": "localhost only, multicast off",
            "OFF": "automatic discovery off",
            "SYSTEM_DEFAULT": "Cyclone DDS defaults",
        }[self.range]
        return f"ROS 2 domain {self.domain_id} ({where})"

    def config(self) -> str | None:
        """The Cyclone DDS configuration (comma-separated fragments), None for its defaults."""
        parts = []
        own = self._fragment()
        if own:
            parts.append(own)
        if self.cyclonedds_uri:
            parts.append(self.cyclonedds_uri)
        return ",".join(parts) or None

    def _fragment(self) -> str:
        general, discovery = [], []
        peers: list[str] = []
        if self.range == "LOCALHOST":
            loopback = '<NetworkInterface address="127.0.0.1" multicast="false"/>'
            general += [
                f"<Interfaces>{loopback}</Interfaces>",
                "<AllowMulticast>false</AllowMulticast>",
            ]
            discovery += [
                "<ParticipantIndex>auto</ParticipantIndex>",
                f"<MaxAutoParticipantIndex>{MAX_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>",
            ]
            peers = ["127.0.0.1", *(p for p in self.static_peers if _is_loopback(p))]
        elif self.range == "OFF":
            general.append("<AllowMulticast>false</AllowMulticast>")
            # a tag no other participant has: nobody is discovered (as rmw_cyclonedds does)
            discovery += [
                "<ParticipantIndex>none</ParticipantIndex>",
                f"<Tag>ros_discovery_off_{os.getpid()}</Tag>",
            ]
        elif self.range == "SUBNET":
            peers = list(self.static_peers)
        if peers:
            unique = list(dict.fromkeys(peers))
            discovery.append(
                "<Peers>" + "".join(f"<Peer address={quoteattr(p)}/>" for p in unique) + "</Peers>"
            )
        if not (general or discovery):
            return ""
        body = ""
        if general:
            body += "<General>" + "".join(general) + "</General>"
        if discovery:
            body += "<Discovery>" + "".join(discovery) + "</Discovery>"
        return f'<CycloneDDS><Domain id="any">{body}</Domain></CycloneDDS>'
