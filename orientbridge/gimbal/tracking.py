"""The tracking targets of the follow loop (issue 13), as the demo and the benchmark print them.

Each demo run has its targets: error percentiles (degrees) that the run must stay within, told
beside the run's lower bound (the angle the target turns in one sample interval plus the bus
round trip: what a loop that does not predict cannot beat).
"""

from __future__ import annotations

__all__ = ["TARGETS", "target_lines", "targets_met"]

#: run name -> ((percentile, at most deg), ...)
TARGETS = {
    "follow": ((50, 0.5), (95, 1.0)),
    "stabilize": ((95, 1.0),),
}


def targets_met(report, run: str) -> list[tuple[int, float, float | None, bool]]:
    """[(percentile, target deg, measured deg or None, met)] of ``report`` (a FollowReport)."""
    wanted = TARGETS[run]
    measured = report.error_percentiles(tuple(p for p, _ in wanted))
    return [
        (p, limit, measured.get(p), measured.get(p, float("inf")) <= limit) for p, limit in wanted
    ]


def target_lines(report, run: str) -> list[str]:
    """Summary lines: each target with its verdict, then the lower bound beside them."""
    parts = []
    for p, limit, value, met in targets_met(report, run):
        shown = "not measured" if value is None else f"{value:.2f}"
        parts.append(f"p{p} <= {limit:.1f} deg: {shown} ({'met' if met else 'MISSED'})")
    lines = [f"targets        {report.error_name}: " + ", ".join(parts)]
    bound = report.error_percentiles((50, 95), report.bound_stats)
    if bound:
        lines.append(
            f"               beside the lower bound p50 {bound[50]:.2f}, p95 {bound[95]:.2f} deg"
        )
    return lines
