"""Quantiles of a long stream in fixed memory: a histogram of fixed relative resolution.

`Histogram` counts positive values into geometric bins ``[lo g^k, lo g^(k+1))`` with
``g = 1 + 2 * relative_error`` between ``lo`` and ``hi``, one more bin for values below ``lo``
(zero included) and one for values at or above ``hi``, and keeps the exact count, minimum,
maximum and mean. A quantile is the nearest-rank quantile (the ``ceil(p/100 * n)``-th smallest
value) read off the bins: the middle of the bin that holds it, kept within the exact minimum and
maximum. For a value in ``lo..hi`` it is off by at most ``relative_error`` of itself; below
``lo`` by at most ``lo / 2``; above ``hi`` it is reported as ``hi`` (or the exact minimum if
that is higher; the exact maximum for the largest value). Memory: ``log(hi / lo) / log(g) + 2``
counters, however many values come (about 1,500 for angles from 1e-6 rad to pi at 0.5 %).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable


class Histogram:
    """Counts of values in fixed memory; quantiles within ``relative_error`` (module doc)."""

    def __init__(self, lo: float, hi: float, relative_error: float = 0.005):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(f"need finite 0 < lo < hi, got {lo}, {hi}")
        if not 0.0 < relative_error < 0.5:
            raise ValueError(f"relative_error must be in (0, 0.5), got {relative_error}")
        self.lo, self.hi, self.relative_error = float(lo), float(hi), float(relative_error)
        self._log_g = math.log1p(2.0 * self.relative_error)
        self.bins = math.ceil(math.log(self.hi / self.lo) / self._log_g)
        # [0] below lo, [1..bins] the geometric bins, [bins + 1] at or above hi
        self._counts = array("Q", bytes(8 * (self.bins + 2)))
        self.count = 0
        self.total = 0.0
        self.min = math.inf
        self.max = -math.inf

    def add(self, value: float) -> None:
        """Count one value (NaN is ignored; negative values count as below ``lo``)."""
        if value != value:  # NaN
            return
        if value < self.lo:
            index = 0
        elif value >= self.hi:
            index = self.bins + 1
        else:
            index = 1 + min(int(math.log(value / self.lo) / self._log_g), self.bins - 1)
        self._counts[index] += 1
        self.count += 1
        self.total += value
        if value < self.min:
            self.min = value
        if value > self.max:
            self.max = value

    def extend(self, values: Iterable[float]) -> None:
        for value in values:
            self.add(value)

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else math.nan

    def quantile(self, p: float) -> float:
        """Nearest-rank ``p`` quantile (percent, 0..100); NaN when empty."""
        if not 0.0 <= p <= 100.0:
            raise ValueError(f"p is a percentage in 0..100, not {p}")
        if not self.count:
            return math.nan
        rank = max(1, math.ceil(p / 100.0 * self.count))
        if rank >= self.count:
            return self.max
        if rank == 1:
            return self.min
        index = _index_of_rank(self._counts, rank)
        if index == 0:
            value = self.lo / 2.0
        elif index == self.bins + 1:
            value = self.hi
        else:
            a = self.lo * math.exp((index - 1) * self._log_g)
            value = a * (1.0 + self.relative_error)  # the middle of [a, a * g)
        return min(max(value, self.min), self.max)

    def quantiles(self, ps: Iterable[float]) -> dict:
        """``{p: quantile(p)}`` for each of ``ps``."""
        return {p: self.quantile(p) for p in ps}

    def __len__(self) -> int:
        return self.count

    def __bool__(self) -> bool:
        return self.count > 0


def _index_of_rank(counts, rank: int) -> int:
    """The index of the bin that holds the ``rank``-th smallest value (1-based)."""
    seen = 0
    for index, n in enumerate(counts):
        seen += n
        if seen >= rank:
            return index
    return len(counts) - 1
