"""What a follow run did: `FollowReport`, its counters, streaming error statistics and summary.

The errors are kept in fixed memory however long the run (`orientbridge.quantiles.Histogram`:
quantiles within 0.5 % of the exact nearest-rank ones); per-cycle lists only when asked.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from orientbridge.quantiles import Histogram

__all__ = ["MAX_EVENTS", "FollowReport", "angle_histogram"]

#: How many events a `FollowReport` keeps (a long run keeps the latest).
MAX_EVENTS = 1000


def angle_histogram() -> Histogram:
    """Angles (radians) from 1e-6 rad to pi in fixed memory, quantiles within 0.5 %."""
    return Histogram(1e-6, math.pi, 0.005)


@dataclass
class FollowReport:
    """Totals of one follow run.

    The errors (radians: the tracking error of each cycle, the world pointing error in stabilize
    mode; the whole orientation's on three axes; the cycle's lower bound,
    `CycleStatus.lower_bound`) are kept as streaming statistics, in fixed memory however long the
    run (`orientbridge.quantiles.Histogram`: quantiles within 0.5 % of the exact nearest-rank
    ones): ``error_stats`` every cycle's, ``tracking_stats`` those from ``acquired_at`` on,
    ``orientation_stats``/``orientation_tracking_stats`` the same for the orientation,
    ``bound_stats`` the lower bounds. With ``keep_series`` (simulations, tests) the lists
    ``errors``, ``orientation_errors`` and ``lower_bounds`` keep every value as well.
    ``acquired_at``: seconds from the start to the first cycle within ``control.tolerance`` of
    the target (None: never); the percentiles count the cycles from then on (a stabilize run
    starts with a move from rest to the target: that move is acquiring the target, not tracking
    it)."""

    samples: int = 0
    cycles: int = 0
    duration: float = 0.0
    keep_series: bool = False
    errors: list[float] = field(default_factory=list)
    lower_bounds: list[float] = field(default_factory=list)
    #: stabilize mode on three axes: the whole world orientation's error, per cycle (radians)
    orientation_errors: list[float] = field(default_factory=list)
    error_stats: Histogram = field(default_factory=angle_histogram)
    tracking_stats: Histogram = field(default_factory=angle_histogram)
    orientation_stats: Histogram = field(default_factory=angle_histogram)
    orientation_tracking_stats: Histogram = field(default_factory=angle_histogram)
    bound_stats: Histogram = field(default_factory=angle_histogram)
    error_name: str = "tracking error"
    acquired_at: float | None = None
    #: how many measured cycles came before ``acquired_at``
    acquiring_cycles: int = 0
    lock_events: int = 0
    clamp_events: int = 0
    clamped_cycles: int = 0
    flips: int = 0
    refused: int = 0
    stalls: int = 0
    read_misses: int = 0
    #: cycles whose goal write did not reach the bus (the next cycle's goal goes instead)
    missed_writes: int = 0
    hardware_errors: int = 0
    recoveries: int = 0
    #: bus watchdog trips found and re-armed (the host paused longer than the watchdog)
    watchdog_trips: int = 0
    #: housekeeping (arming, checking, re-arming the watchdog, a reboot) that failed on the
    #: bus and was tried again on a later cycle
    housekeeping_retries: int = 0
    #: the latest events (lock, flip, clamp, stall, faults), oldest first
    events: deque[str] = field(default_factory=lambda: deque(maxlen=MAX_EVENTS))

    @property
    def measured(self) -> int:
        """Cycles whose error was measured (both servos answered)."""
        return self.error_stats.count

    def add(
        self,
        error: float,
        *,
        t: float,
        tolerance: float,
        orientation: float | None = None,
        bound: float | None = None,
    ) -> None:
        """Count one cycle's errors (radians); ``t`` seconds from the start."""
        if self.acquired_at is None and error <= tolerance:
            self.acquired_at = t
            self.acquiring_cycles = self.error_stats.count
        tracked = self.acquired_at is not None
        self.error_stats.add(error)
        if tracked:
            self.tracking_stats.add(error)
        if orientation is not None:
            self.orientation_stats.add(orientation)
            if tracked:
                self.orientation_tracking_stats.add(orientation)
        if bound is not None:
            self.bound_stats.add(bound)
        if self.keep_series:
            self.errors.append(error)
            if orientation is not None:
                self.orientation_errors.append(orientation)
            if bound is not None:
                self.lower_bounds.append(bound)

    def tracked(self, errors=None):
        """``errors`` (a kept list; default: the report's) from the target's acquisition on;
        all of them when it was never acquired."""
        errors = self.errors if errors is None else errors
        return errors if self.acquired_at is None else errors[self.acquiring_cycles :]

    def error_percentiles(self, ps=(50, 95, 99), data=None) -> dict[int, float]:
        """Error percentiles in degrees (nearest-rank) of the tracked errors, or of ``data``:
        a `Histogram` (e.g. ``bound_stats``; within 0.5 %) or a list of radians (exact);
        empty when nothing was measured."""
        if data is None:
            data = self.tracking_stats if self.acquired_at is not None else self.error_stats
        if isinstance(data, Histogram):
            return {p: math.degrees(v) for p, v in data.quantiles(ps).items()} if data else {}
        data = sorted(data)
        if not data:
            return {}
        out = {}
        for p in ps:
            rank = max(1, math.ceil(p / 100 * len(data)))
            out[p] = math.degrees(data[rank - 1])
        return out

    def summary_lines(self) -> list[str]:
        rate = self.cycles / self.duration if self.duration > 0 else 0.0
        srate = self.samples / self.duration if self.duration > 0 else 0.0
        pct = self.error_percentiles()
        err = "  ".join(f"p{p} {v:.2f}" for p, v in pct.items()) + " deg" if pct else "not measured"
        bound = self.error_percentiles((50, 95), self.bound_stats)
        lines = [
            f"samples        {self.samples} ({srate:.1f}/s)",
            f"cycles         {self.cycles} in {self.duration:.2f} s ({rate:.1f} Hz)",
            f"{self.error_name:<14} {err}",
        ]
        if self.acquired_at is None and self.measured:
            lines.append("  (never within the tolerance of the target: every cycle counted)")
        elif self.acquiring_cycles:
            lines.append(
                f"  (counted once on target: within the tolerance after {self.acquired_at:.2f} s, "
                f"{self.acquiring_cycles} cycles)"
            )
        if self.orientation_stats:
            orientation = (
                self.orientation_tracking_stats
                if self.acquired_at is not None
                else self.orientation_stats
            )
            pct = self.error_percentiles((50, 95, 99), orientation)
            lines.append(
                "world orientation error "
                + "  ".join(f"p{p} {v:.2f}" for p, v in pct.items())
                + " deg"
            )
        if bound:
            lines.append(
                "lower bound    "
                + "  ".join(f"p{p} {v:.2f}" for p, v in bound.items())
                + " deg (the target's turn in one sample interval + the bus round trip)"
            )
        lines += [
            f"lock events    {self.lock_events}",
            f"flips          {self.flips} (over the top <-> direct)",
            f"limit clamps   {self.clamp_events} events, {self.clamped_cycles} cycles",
            f"refused        {self.refused} targets (zero/NaN/inf)",
            f"IMU stalls     {self.stalls}",
            f"bus            {self.read_misses} missed reads, {self.missed_writes} missed "
            f"writes, {self.hardware_errors} hardware errors, {self.recoveries} recoveries",
            f"               {self.watchdog_trips} watchdog trips re-armed, "
            f"{self.housekeeping_retries} housekeeping retries",
        ]
        return lines
