"""``--option KEY=VALUE``: a protocol's parser and driver options from the command line.

A parser class (and its polled-device ``driver_class``) declares its options as keyword
parameters with type annotations (``transport: str = "uart"``, ``rate_hz: float = 100.0``,
``fields: tuple[str, ...] | str = ()``). This module lists them, converts the typed text to the
annotated type and splits the result into parser options and driver options, so every protocol's
options reach the CLI without the CLI knowing any protocol.
"""

from __future__ import annotations

from orientbridge.cli.common import AUTO, CliError
from orientbridge.protocols import resolve
from orientbridge.protocols.options import BOTH, alternatives, convert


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


def options_help(protocol) -> str:
    """One line naming the options of ``protocol`` (its name or resolved protocol)."""
    resolved = resolve(protocol)
    if not resolved.options:
        return f"protocol {resolved.name} has no options"
    listed = "; ".join(o.name for o in resolved.options)
    return f"options of {resolved.name}: {listed} (--option help says what each takes)"


def split_options(protocol, given: list[str], drivers: bool = True):
    """``--option`` texts -> (parser_options, driver_options) of ``protocol`` (the name or the
    resolved protocol), converted and checked.

    Refuses (CliError) an entry without ``=``, an unknown key (listing the valid ones), a value
    of the wrong type, and driver options when ``drivers`` is false (replay has no device).
    """
    parser_options: dict = {}
    driver_options: dict = {}
    if not given:
        return parser_options, driver_options
    resolved = resolve(protocol)
    protocol = resolved.name
    known = {o.name: o for o in resolved.options}
    for entry in given:
        key, sep, value = entry.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise CliError(f"bad --option {entry!r}; type KEY=VALUE, e.g. --option rate_hz=50")
        option = known.get(key)
        if option is None:
            raise CliError(
                f"protocol {protocol} has no option {key!r}; "
                + (options_help(resolved) if known else "it takes no --option")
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
        # the parser's own checks (transport must be uart/spi/i2c)
        parser = resolved.parser(**parser_options)
        if driver_options:  # the driver's own checks (rate_hz, fields ...), before a port opens
            resolved.driver_class(None, parser, **driver_options)
    except (TypeError, ValueError) as exc:
        raise CliError(f"bad --option for {protocol}: {exc}") from None
    return parser_options, driver_options


def recorded_options(protocol, given: list[str]) -> dict[str, list[str]]:
    """The ``--option`` entries worth keeping in a recording's header, as typed (normalised
    ``key=value``), split into ``parser_options`` and ``driver_options``; empty lists are left
    out. Secrets (``bytes`` options such as a MAVLink signing key) are never written to a log.
    """
    known = {o.name: o for o in resolve(protocol).options}
    kept: dict[str, list[str]] = {}
    for entry in given:
        key, _, value = entry.partition("=")
        option = known.get(key.strip().replace("-", "_"))
        if option is None or "bytes" in alternatives(option.annotation):
            continue
        kept.setdefault(f"{option.owner}_options", []).append(f"{option.name}={value.strip()}")
    return kept


def help_requested(given: list[str]) -> bool:
    """``--option help`` asks for the list of options instead of running."""
    return any(entry.strip().lower() == "help" for entry in given)


def print_options_help(protocol) -> int:
    """Print the options of ``protocol`` (stdout) for ``--option help``; exit status 0."""
    if protocol in (None, AUTO):
        raise CliError("--option help needs a protocol: type --protocol NAME --option help")
    options = resolve(protocol).options
    if not options:
        print(f"protocol {protocol} has no options")
    for option in options:
        print(f"--option {option.describe()}")
    return 0
