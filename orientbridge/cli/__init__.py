"""The `orientbridge` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
arguments and returning an exit status). Modules are found by name, so adding a subcommand
means adding a module, nothing else.
"""

from __future__ import annotations

import os
import sys

from orientbridge.cli import _contract  # light: the signal handlers go in before heavy imports


def _modules() -> list[str]:
    import pkgutil

    return sorted(
        info.name
        for info in pkgutil.iter_modules(__path__)
        if not info.name.startswith("_") and info.name != "common"
    )


def build_parser(command: str | None = None):
    """The whole command line's parser; with ``command`` only that subcommand's (its module
    alone is imported: a command starts sooner, and a Ctrl-C finds less to interrupt)."""
    import importlib

    from orientbridge import __version__

    parser = _contract.ArgumentParser(
        prog="orientbridge",
        description="Bridge IMUs and Dynamixel servo gimbals.",
    )
    parser.add_argument("--version", action="version", version=f"orientbridge {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _modules():
        if command is None or name == command:
            importlib.import_module(f"{__name__}.{name}").register(subparsers)
    _contract.apply_help(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: sys.argv[1:]) under the contract of
    docs/cli.md; returns the exit status."""
    command: list[str | None] = [None]
    if argv is None:
        # numpy's OpenBLAS starts a thread per core that spins for ~0.1 s of CPU as numpy is
        # imported; the command line's arrays are too small for threaded BLAS to pay
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    def body() -> int:
        words = sys.argv[1:] if argv is None else argv
        named = next((w for w in words if not w.startswith("-")), None)
        # imports the subcommand's module (all of them for `orientbridge -h` or a typo):
        # a Ctrl-C during the imports is already handled
        parser = build_parser(named if named in _modules() else None)
        args = parser.parse_args(argv)
        command[0] = args.command
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return _contract.USAGE
        return args.func(args)

    status = _contract.run_guarded(lambda: command[0], body)
    if argv is None:  # the program itself (not a caller in Python): it is done, whatever comes
        _contract.ignore_exit_signals()  # a Ctrl-C now would only interrupt the exit
    return status
