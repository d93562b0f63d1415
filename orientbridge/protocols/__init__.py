"""Registry of IMU protocols by name.

Built-in protocols live in this package's family packages (``xsens/``, ``bno08x/``, ...; see
docs/architecture.md): each family's ``__init__`` lists its `Parser` subclasses, each with a
unique ``name``, in ``PROTOCOLS``. Third parties add theirs through the entry-point group
``orientbridge.protocols`` (``name = "package.module:ParserClass"``).

A name is looked up in the family its name begins with first (``bno08x-rvc`` in ``bno08x/``),
so a command that decodes one protocol imports that family only; `names` and a name no family
begins with load them all, and the entry points.
"""

from __future__ import annotations

import importlib
import pkgutil

from orientbridge.protocols.base import Parser, ParserStats, Sample
from orientbridge.protocols.resolved import ResolvedProtocol

__all__ = [
    "Parser",
    "ParserStats",
    "ResolvedProtocol",
    "Sample",
    "get_parser",
    "get_protocol",
    "names",
    "register",
    "resolve",
]

ENTRY_POINT_GROUP = "orientbridge.protocols"
_REGISTRY: dict[str, type[Parser]] = {}
_loaded = False


def register(cls: type[Parser]) -> type[Parser]:
    """Add a parser class under ``cls.name`` (usable as a class decorator)."""
    if not cls.name:
        raise ValueError(f"{cls.__qualname__} has no protocol name")
    known = _REGISTRY.get(cls.name)
    if known is not None and known is not cls:
        raise ValueError(f"protocol {cls.name!r} is already registered by {known.__qualname__}")
    _REGISTRY[cls.name] = cls
    return cls


def entry_points(group: str):
    """The installed entry points of ``group`` (importlib.metadata, 25 ms to import: only
    imported when every protocol is listed)."""
    from importlib.metadata import entry_points as installed

    return installed(group=group)


def _families() -> list[str]:
    """The family packages (shared modules and the old flat paths hold no family of their own)."""
    return [
        info.name
        for info in pkgutil.iter_modules(__path__)
        if info.ispkg and not info.name.startswith("_")
    ]


def _load_family(family: str) -> None:
    module = importlib.import_module(f"{__name__}.{family}")
    for cls in getattr(module, "PROTOCOLS", ()):
        register(cls)


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for family in _families():
        _load_family(family)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        cls = ep.load()
        if cls.name != ep.name:
            raise ValueError(f"entry point {ep.name!r} loads protocol named {cls.name!r}")
        register(cls)


def names() -> list[str]:
    """The registered protocol names, sorted."""
    _load()
    return sorted(_REGISTRY)


def get_protocol(name: str) -> type[Parser]:
    """The parser class registered as ``name``; ValueError lists the known names otherwise."""
    if name not in _REGISTRY and not _loaded:
        key = name.replace("-", "_")
        for family in _families():
            if key.startswith(family):
                _load_family(family)
        if name not in _REGISTRY:
            _load()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown protocol {name!r}; known protocols: {', '.join(names()) or 'none'}"
        ) from None


def get_parser(name: str | ResolvedProtocol, **options) -> Parser:
    """A new parser for protocol ``name``, configured by keyword ``options``."""
    return resolve(name).parser(**options)


def resolve(protocol: str | ResolvedProtocol) -> ResolvedProtocol:
    """The `ResolvedProtocol` of a protocol name (looked up once: what the command line hands
    down); a resolved protocol is returned as it is. ValueError lists the known names."""
    if isinstance(protocol, ResolvedProtocol):
        return protocol
    return ResolvedProtocol.of(get_protocol(protocol))
