"""A protocol resolved once: what every layer needs of the name typed with ``--protocol``.

The command line (or the Python API's entry, `orientbridge.protocols.resolve`) turns the name
into a `ResolvedProtocol` and hands that down: `orientbridge.streaming.SampleReader`, the
recording, detection and `orientbridge.export.LogChunks` take it as it is, instead of each
looking the name up in the registry again. They still accept a name, resolved at the door.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from orientbridge.protocols.base import Parser
from orientbridge.protocols.options import Option, protocol_options

__all__ = ["ResolvedProtocol"]


@dataclass(frozen=True)
class ResolvedProtocol:
    """Protocol ``name``: its parser class, default baud rate, polled-device driver (None for a
    device that streams unasked) and option schema (`Option`, the parser's then the driver's).
    """

    name: str
    parser_class: type[Parser]
    options: tuple[Option, ...] = field(default=(), compare=False, repr=False)

    @classmethod
    def of(cls, parser_class: type[Parser]) -> ResolvedProtocol:
        """The resolved protocol of ``parser_class`` (under its ``name``)."""
        return cls(parser_class.name, parser_class, tuple(protocol_options(parser_class)))

    @property
    def default_baud(self) -> int:
        return self.parser_class.default_baud

    @property
    def baud_rates(self) -> tuple[int, ...]:
        """The rates its devices are found at (the ``--baud auto`` sweep tries these)."""
        return tuple(self.parser_class.baud_rates)

    @property
    def driver_class(self):
        """The class that drives a polled device (it talks first), or None."""
        return getattr(self.parser_class, "driver_class", None)

    @property
    def polled(self) -> bool:
        """Whether its devices answer requests (their replies decode with the host's bytes:
        detection never tries them unasked, a raw ``.bin`` cannot keep them)."""
        return hasattr(self.parser_class, "feed_tx")

    def parser(self, **options) -> Parser:
        """A new parser, configured by keyword ``options``."""
        return self.parser_class(**options)

    def __str__(self) -> str:
        return self.name
