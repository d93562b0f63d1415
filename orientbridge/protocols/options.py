"""A protocol's options: the keyword parameters of its parser class and of its polled-device
``driver_class``, as a schema (`Option`) that says what each takes, and the conversion of a
typed value (``--option KEY=VALUE``) to the annotated type.

A class declares its options as keyword parameters with type annotations (``transport: str =
"uart"``, ``rate_hz: float = 100.0``, ``fields: tuple[str, ...] | str = ()``) and, in its
``option_help``, what each value means; nothing else needs to know any protocol.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, replace

__all__ = ["BOTH", "Option", "alternatives", "convert", "protocol_options"]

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


def alternatives(annotation: str) -> list[str]:
    return [part.strip() for part in annotation.split("|") if part.strip()]


def _convertible(annotation: str) -> bool:
    return all(
        alt in ("int", "float", "str", "bool", "None", "bytes") or alt.startswith("tuple[")
        for alt in alternatives(annotation)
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
    alts = alternatives(option.annotation)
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
        for alt in alternatives(annotation)
    ]
    return " or ".join(words)
