"""``--option KEY=VALUE``: a protocol's parser and driver options from the command line.

A parser class (and its polled-device ``driver_class``) declares its options as keyword
parameters with type annotations (``transport: str = "uart"``, ``rate_hz: float = 100.0``,
``fields: tuple[str, ...] | str = ()``). This module lists them, converts the typed text to the
annotated type and splits the result into parser options and driver options, so every protocol's
options reach the CLI without the CLI knowing any protocol.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, replace

from orientbridge.cli.common import AUTO, CliError
from orientbridge.protocols import get_protocol

#: Driver parameters that are plumbing, not settings (the streaming code passes them).
_NOT_OPTIONS = {"port", "parser", "clock", "sleep", "self"}
#: Owner of a key that parser and driver both take (BNO08x ``imu``: the driver enables the
#: reports, the parser attaches them): one ``--option`` sets both.
BOTH = "parser and driver"
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Option:
    """One settable keyword: its name, annotation text, default and owner ("parser"/"driver")."""

    name: str
    annotation: str
    default: object
    owner: str
    #: the driver's default when ``owner`` is BOTH and it differs from the parser's
    driver_default: object = inspect.Parameter.empty
    #: what the value means (the class's ``option_help``), "" if it says nothing
    meaning: str = ""

    def describe(self) -> str:
        """``name=VALUE: meaning (takes ..., default ...; parser)``, in words, not types."""
        takes = _human(self.annotation)
        default = ""
        if self.default is not inspect.Parameter.empty:
            default = f", default {_shown(self.default)}"
        owner = self.owner
        if self.driver_default is not inspect.Parameter.empty:
            owner = (
                f"parser; the driver's default {_shown(self.driver_default)}; one value sets both"
            )
        meaning = f"{self.meaning} " if self.meaning else ""
        return f"{self.name}=VALUE: {meaning}(takes {takes}{default}; {owner})"


def _shown(value) -> str:
    """A default as a person would type it: none, true, a,b, 1.5."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple | list):
        return ",".join(map(str, value)) if value else "none"
    if isinstance(value, bytes):
        return value.hex() or "none"
    return str(value)


def _alternatives(annotation: str) -> list[str]:
    return [part.strip() for part in annotation.split("|") if part.strip()]


def _convertible(annotation: str) -> bool:
    return all(
        alt in ("int", "float", "str", "bool", "None", "bytes") or alt.startswith("tuple[")
        for alt in _alternatives(annotation)
    )


def _parameters(cls, owner: str) -> list[Option]:
    if cls is None:
        return []
    options = []
    for param in inspect.signature(cls).parameters.values():
        if param.name in _NOT_OPTIONS or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        annotation = param.annotation
        if annotation is inspect.Parameter.empty:
            annotation = "str"
        elif not isinstance(annotation, str):
            annotation = getattr(annotation, "__name__", str(annotation))
        if _convertible(annotation):
            meaning = getattr(cls, "option_help", {}).get(param.name, "")
            options.append(Option(param.name, annotation, param.default, owner, meaning=meaning))
    return options


def protocol_options(cls) -> list[Option]:
    """The options of parser class ``cls`` and of its ``driver_class`` (if any), parser first.

    A key both take is listed once, owned by BOTH.
    """
    driver = {o.name: o for o in _parameters(getattr(cls, "driver_class", None), "driver")}
    options = []
    for option in _parameters(cls, "parser"):
        shared = driver.pop(option.name, None)
        if shared is not None:
            other = shared.default if shared.default != option.default else option.driver_default
            meaning = option.meaning or shared.meaning
            option = replace(option, owner=BOTH, driver_default=other, meaning=meaning)
        options.append(option)
    return options + list(driver.values())


def convert(option: Option, text: str):
    """``text`` as ``option``'s annotated type; ValueError says what was expected."""
    alts = _alternatives(option.annotation)
    low = text.strip().lower()
    if "None" in alts and low in ("none", "null", ""):
        return None
    for alt in alts:
        try:
            if alt == "bool":
                if low in _TRUE:
                    return True
                if low in _FALSE:
                    return False
                continue
            if alt == "int":
                return int(text, 0)
            if alt == "float":
                return float(text)
            if alt == "bytes":
                return bytes.fromhex(text)
            if alt.startswith("tuple["):
                parts = tuple(part.strip() for part in text.split(",") if part.strip())
                if not parts:
                    continue  # nothing typed: no names (refused below unless none is allowed)
                return parts
            if alt == "str":
                return text
        except ValueError:
            continue
    raise ValueError(f"{option.name} takes {_human(option.annotation)}, not {text!r}")


_WORDS = {
    "bool": "true or false",
    "int": "an integer",
    "float": "a number",
    "str": "a word",
    "bytes": "hex digits",
    "None": "none",
}


def _human(annotation: str) -> str:
    words = [
        "comma-separated names" if alt.startswith("tuple[") else _WORDS.get(alt, alt)
        for alt in _alternatives(annotation)
    ]
    return " or ".join(words)


def add_option_argument(p) -> None:
    p.add_argument(
        "-O",
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a parser or driver option of the protocol (repeatable), e.g. --option "
        "transport=spi; --option help lists them",
    )


def options_help(protocol: str, cls) -> str:
    options = protocol_options(cls)
    if not options:
        return f"protocol {protocol} has no options"
    listed = "; ".join(o.name for o in options)
    return f"options of {protocol}: {listed} (--option help says what each takes)"


def split_options(protocol: str, cls, given: list[str], drivers: bool = True):
    """``--option`` texts -> (parser_options, driver_options), converted and checked.

    Refuses (CliError) an entry without ``=``, an unknown key (listing the valid ones), a value
    of the wrong type, and driver options when ``drivers`` is false (replay has no device).
    """
    parser_options: dict = {}
    driver_options: dict = {}
    if not given:
        return parser_options, driver_options
    known = {o.name: o for o in protocol_options(cls)}
    for entry in given:
        key, sep, value = entry.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise CliError(f"bad --option {entry!r}; type KEY=VALUE, e.g. --option rate_hz=50")
        option = known.get(key)
        if option is None:
            raise CliError(
                f"protocol {protocol} has no option {key!r}; "
                + (options_help(protocol, cls) if known else "it takes no --option")
            )
        if option.owner == "driver" and not drivers:
            raise CliError(
                f"{key} is an option of the {protocol} driver, which talks to a live device; "
                "replay decodes what the log holds: drop --option " + key
            )
        try:
            converted = convert(option, value)
        except ValueError as exc:
            raise CliError(f"bad --option {entry!r}: {exc}") from None
        if option.owner in ("parser", BOTH):
            parser_options[key] = converted
        if option.owner in ("driver", BOTH) and drivers:
            driver_options[key] = converted
    try:
        parser = cls(**parser_options)  # the parser's own checks (transport must be uart/spi/i2c)
        if driver_options:  # the driver's own checks (rate_hz, fields ...), before a port opens
            cls.driver_class(None, parser, **driver_options)
    except (TypeError, ValueError) as exc:
        raise CliError(f"bad --option for {protocol}: {exc}") from None
    return parser_options, driver_options


def recorded_options(protocol: str, given: list[str]) -> dict[str, list[str]]:
    """The ``--option`` entries worth keeping in a recording's header, as typed (normalised
    ``key=value``), split into ``parser_options`` and ``driver_options``; empty lists are left
    out. Secrets (``bytes`` options such as a MAVLink signing key) are never written to a log.
    """
    known = {o.name: o for o in protocol_options(get_protocol(protocol))}
    kept: dict[str, list[str]] = {}
    for entry in given:
        key, _, value = entry.partition("=")
        option = known.get(key.strip().replace("-", "_"))
        if option is None or "bytes" in _alternatives(option.annotation):
            continue
        kept.setdefault(f"{option.owner}_options", []).append(f"{option.name}={value.strip()}")
    return kept


def help_requested(given: list[str]) -> bool:
    """``--option help`` asks for the list of options instead of running."""
    return any(entry.strip().lower() == "help" for entry in given)


def print_options_help(protocol: str | None) -> int:
    """Print the options of ``protocol`` (stdout) for ``--option help``; exit status 0."""
    if protocol in (None, AUTO):
        raise CliError("--option help needs a protocol: type --protocol NAME --option help")
    options = protocol_options(get_protocol(protocol))
    if not options:
        print(f"protocol {protocol} has no options")
    for option in options:
        print(f"--option {option.describe()}")
    return 0
