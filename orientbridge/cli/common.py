"""Helpers shared by the subcommands."""

from __future__ import annotations

#: ``--protocol auto`` / ``--baud auto``: detect it from the bytes
AUTO = "auto"


class CliError(Exception):
    """A refusal the user can act on: the message says what to type instead.

    ``main`` prints it as ``orientbridge COMMAND: error: MESSAGE`` and exits with ``status``.
    """

    def __init__(self, message: str, status: int = 2):
        super().__init__(message)
        self.status = status
