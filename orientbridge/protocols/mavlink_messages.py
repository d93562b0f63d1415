"""Moved to `orientbridge.protocols.mavlink.messages`; this path keeps working for existing
imports."""

from orientbridge.protocols.mavlink.messages import MESSAGES

__all__ = [
    "MESSAGES",
]
