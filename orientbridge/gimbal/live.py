"""Live text view of a follow run: a status line a few times a second, events as they happen."""

from __future__ import annotations

import math
import sys
from typing import TextIO

from orientbridge.gimbal.follow import CycleStatus
from orientbridge.output.fit import cut, fit, terminal_width

__all__ = ["LiveView"]


def _deg(value: float | None, width: int = 7) -> str:
    return " " * (width - 3) + "n/a" if value is None else f"{math.degrees(value):{width}.1f}"


#: the state words of a row, and their short forms for a narrow terminal
_SHORT = {"LOCK": "LOCK", "over-the-top": "over", "clamped": "clamp", "IMU stalled": "stall"}


class LiveView:
    """Prints ``t pan tilt error`` lines (degrees) every ``interval`` seconds, plus events;
    ``t pan tilt roll error`` on a pan-tilt-roll. On a terminal every line fits its width
    (read at each line: state words shortened, then the line cut), so none wraps; ``width``
    fixes the width instead (None: the terminal's, unlimited on a pipe or file)."""

    HEADER = "     t s   pan deg  tilt deg  error deg  state"
    HEADER_3AXIS = "     t s   pan deg  tilt deg  roll deg  error deg  state"

    def __init__(
        self,
        out: TextIO | None = None,
        interval: float = 0.25,
        quiet: bool = False,
        width: int | None = None,
    ):
        self.out = out or sys.stdout
        self.width = width
        self.interval = interval
        self.quiet = quiet
        self._t0: float | None = None
        self._next = 0.0
        self._header = False
        #: the solution shown: the controller settles it when a lock ends (with its "solution
        #: switched" event), so a tilt wandering past 90 deg inside the lock does not show first
        self._over_the_top = False
        self._three = False

    def __call__(self, status: CycleStatus) -> None:
        if self._t0 is None:
            self._t0 = status.t
        t = status.t - self._t0
        for event in status.events:
            self._print(cut(f"  {t:6.2f}  {event}", self._room()))
        if not status.goal.locked:
            self._over_the_top = status.goal.flipped
        if self.quiet or t < self._next:
            return
        self._next = t + self.interval
        # a pan-tilt-roll: once it shows (a roll read back, or a roll goal), it stays
        self._three = three = (
            self._three or status.present_roll is not None or bool(status.goal.roll)
        )
        room = self._room()
        if not self._header:
            self._print(cut(self.HEADER_3AXIS if three else self.HEADER, room))
            self._header = True
        goal = status.goal
        state = []
        if goal.locked:
            state.append("LOCK")
        if self._over_the_top:
            state.append("over-the-top")
        if goal.clamped:
            state.append("clamped")
        if status.stalled:
            state.append("IMU stalled")
        roll = f"  {_deg(status.present_roll, 8)}" if three else ""
        row = (
            f"  {t:6.2f}  {_deg(status.present_pan, 8)}  {_deg(status.present_tilt, 8)}{roll}"
            f"  {_deg(status.error, 9)}  "
        )
        short = " ".join(_SHORT[word] for word in state)
        self._print(fit(room, row + " ".join(state), row + short))

    def _room(self) -> int:
        """Characters a line may take: the width less one (writing the last column leaves some
        terminals about to wrap); unlimited when the output is not a terminal."""
        width = self.width if self.width is not None else terminal_width(self.out)
        return 10_000 if width is None else width - 1

    def _print(self, line: str) -> None:
        print(line, file=self.out, flush=True)
