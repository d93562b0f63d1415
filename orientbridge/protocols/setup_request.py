"""What a set-up is asked and what it answers: the request (`SetupRequest`), the present
configuration of a device (`DeviceConfig`), the report of a run (`SetupReport`), the names
``--outputs`` takes, and the errors a set-up raises. `orientbridge.protocols.setups` is the face
of the set-up parts and re-exports all of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "OUTPUTS",
    "BadRequest",
    "BaudNotHeard",
    "DeviceConfig",
    "DeviceRefused",
    "SetupError",
    "SetupReport",
    "SetupRequest",
    "check_outputs",
    "format_rate",
    "nearest",
]

#: What ``--outputs`` names (binding): the orientation as a quaternion or Euler angles, the
#: acceleration, rate of turn, magnetic field, temperature and the device's time stamp.
OUTPUTS = ("quaternion", "euler", "accel", "gyro", "mag", "temp", "time")


# ------------------------------------------------------------------------------ errors


class SetupError(Exception):
    """A set-up that could not be done; the message says what happened and what to do."""


class BadRequest(SetupError, ValueError):
    """A setting this device (or orientbridge) cannot take; refused before a byte is written."""


class NoAnswer(SetupError):
    """The device did not answer after the bounded number of tries (the port is left as found).
    ``unheard``: nothing it sent answered a command (another baud rate may be the cause)."""

    def __init__(self, message: str, *, unheard: bool = False) -> None:
        super().__init__(message)
        self.unheard = unheard


class DeviceRefused(SetupError):
    """The device answered with an error (its code and meaning in the message)."""


class BaudNotHeard(SetupError):
    """The device was not heard at the new baud rate; the message says where it is now."""


# ------------------------------------------------------------------------------ values


def format_rate(hz: float | None) -> str:
    """``200 Hz``, ``0.5 Hz``, ``66.67 Hz``."""
    if hz is None:
        return "unknown"
    return f"{hz:.4g} Hz" if hz != int(hz) else f"{int(hz)} Hz"


def check_outputs(names: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``names`` (a comma list or a sequence) as a tuple of `OUTPUTS` in their listed order,
    duplicates dropped; `BadRequest` names the unknown ones and the list."""
    if isinstance(names, str):
        names = names.split(",")
    wanted = [n.strip().lower() for n in names if n.strip()]
    if not wanted:
        raise BadRequest(f"no outputs given; name some of: {', '.join(OUTPUTS)}")
    unknown = [n for n in wanted if n not in OUTPUTS]
    if unknown:
        raise BadRequest(
            f"unknown output{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
            f"outputs are: {', '.join(OUTPUTS)}"
        )
    return tuple(n for n in OUTPUTS if n in wanted)


def nearest(hz: float, rates) -> float:
    """The rate of ``rates`` nearest to ``hz`` (ties: the higher one)."""
    return min(rates, key=lambda r: (abs(r - hz), -r))


@dataclass(frozen=True)
class SetupRequest:
    """What to set: ``rate`` (Hz) of the orientation output, ``outputs`` (names from `OUTPUTS`),
    ``baud`` the device's new baud rate, ``save`` to store it in the device's non-volatile
    memory (never done without it), ``query`` to read the configuration back."""

    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    save: bool = False
    query: bool = False

    def __post_init__(self) -> None:
        if self.rate is not None and not (self.rate > 0 and self.rate < float("inf")):
            raise BadRequest(f"bad rate {self.rate:g} Hz; give a positive rate, e.g. 100")
        if self.outputs is not None:
            object.__setattr__(self, "outputs", check_outputs(self.outputs))
        if self.baud is not None and not (isinstance(self.baud, int) and self.baud > 0):
            raise BadRequest(f"bad baud rate {self.baud!r}; give a positive rate, e.g. 115200")

    @property
    def changes(self) -> bool:
        """True if anything is to be set (not only read)."""
        return self.rate is not None or self.outputs is not None or self.baud is not None


@dataclass
class DeviceConfig:
    """A device's present configuration, as far as it tells: the orientation output ``rate``
    (Hz), its ``outputs``, ``baud``, ``model``, ``firmware``, and family ``details``."""

    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    model: str | None = None
    firmware: str | None = None
    details: dict[str, str] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """``key: value`` lines, for people (the ``--query`` output)."""
        out = []
        if self.rate is not None:
            out.append(f"rate: {format_rate(self.rate)}")
        if self.outputs is not None:
            out.append(f"outputs: {', '.join(self.outputs) or '(none)'}")
        if self.baud is not None:
            out.append(f"baud: {self.baud}")
        if self.model:
            out.append(f"model: {self.model}")
        if self.firmware:
            out.append(f"firmware: {self.firmware}")
        out += [f"{key}: {value}" for key, value in self.details.items()]
        return out


@dataclass
class SetupReport:
    """What a set-up did: the ``rate``, ``outputs`` and ``baud`` now set (as the device
    answered), whether it was ``saved``, the ``config`` read back (``query``), one-line
    ``notes`` for the user (a rate rounded to the nearest the device can do ...), the number of
    ``round_trips`` (commands that waited for an answer or a change of the stream), and on the
    port's clock (s) when it ``started``, when it was ``done`` and the first sample at the new
    rate (``first_sample_s``, s after ``started``; None when not watched), with the rate measured
    there. ``driver_options`` are what a polled family's driver takes instead of a conversation."""

    protocol: str
    request: SetupRequest
    rate: float | None = None
    outputs: tuple[str, ...] | None = None
    baud: int | None = None
    saved: bool = False
    config: DeviceConfig | None = None
    notes: list[str] = field(default_factory=list)
    round_trips: int = 0
    started: float = 0.0
    done: float | None = None
    first_sample_s: float | None = None
    measured_rate: float | None = None
    driver_options: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """One line: what is set now and how it went."""
        parts = []
        if self.rate is not None:
            parts.append(f"rate {format_rate(self.rate)}")
        if self.outputs is not None:
            parts.append(f"outputs {', '.join(self.outputs)}")
        if self.baud is not None and self.request.baud is not None:
            parts.append(f"baud {self.baud}")
        if self.request.changes:
            parts.append("saved" if self.saved else "not saved (lost at power-off)")
        text = ", ".join(parts) if parts else "nothing changed"
        text += f"; {self.round_trips} round trip{'s' if self.round_trips != 1 else ''}"
        if self.first_sample_s is not None:
            text += f", first sample at the new rate after {self.first_sample_s:.3f} s"
        return f"{self.protocol}: {text}"
