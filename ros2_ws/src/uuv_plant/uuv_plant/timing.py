"""
Wall-clock figures of a run, in bounded memory whatever its length (pure Python).

* :class:`LatencyHistogram`: the controller response, from the plant publishing a
  vehicle's sample k (its odometry and acceleration) to the plant receiving that
  controller's acknowledgement of k (sent after its wrench, if it fired). Fixed bins of
  10 us up to 1 s, so quantiles are exact to one bin (10 us) and memory is constant.
* :class:`LagWindows`: the worst lag of the plant's sample clock behind the wall clock,
  per window of simulated time, to show a trend over a long real-time run.
"""

from __future__ import annotations

import math

__all__ = ['LatencyHistogram', 'LagWindows']


class LatencyHistogram:
    """Counts of latencies (s) in bins of ``bin_s``; beyond ``max_s``: one overflow bin."""

    def __init__(self, bin_s: float = 1e-5, max_s: float = 1.0) -> None:
        if not (bin_s > 0 and max_s > bin_s):
            raise ValueError(f'need 0 < bin_s < max_s, got {bin_s}, {max_s}')
        self.bin_s = float(bin_s)
        self.n_bins = int(math.ceil(max_s / bin_s))
        self.counts = [0] * (self.n_bins + 1)  # the last: overflow
        self.count = 0
        self.max_s = 0.0
        self.sum_s = 0.0

    def add(self, latency_s: float) -> None:
        """Count one latency (negative ones, from clock quirks, count as 0)."""
        x = max(float(latency_s), 0.0)
        self.counts[min(int(x / self.bin_s), self.n_bins)] += 1
        self.count += 1
        self.sum_s += x
        self.max_s = max(self.max_s, x)

    def quantile(self, q: float) -> float | None:
        """Return the upper edge (s) of the bin of rank q; the maximum if that is the overflow."""
        if not 0 <= q <= 1:
            raise ValueError(f'q = {q}: allowed 0..1')
        if self.count == 0:
            return None
        rank = max(1, math.ceil(q * self.count))
        seen = 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= rank:
                return self.max_s if i == self.n_bins else min((i + 1) * self.bin_s, self.max_s)
        return self.max_s  # pragma: no cover (the counts sum to count)

    def summary_ms(self) -> dict:
        """count, mean, p50, p90, p99, max in ms (None without samples)."""
        if self.count == 0:
            return {'count': 0, 'mean': None, 'p50': None, 'p90': None, 'p99': None, 'max': None}
        ms = lambda s: round(s * 1e3, 3)  # noqa: E731
        return {'count': self.count, 'mean': ms(self.sum_s / self.count),
                'p50': ms(self.quantile(0.5)), 'p90': ms(self.quantile(0.9)),
                'p99': ms(self.quantile(0.99)), 'max': ms(self.max_s)}


class LagWindows:
    """The worst value (s) seen in each window of ``window_s`` simulated seconds."""

    def __init__(self, window_s: float = 10.0) -> None:
        if not window_s > 0:
            raise ValueError(f'window_s = {window_s}: allowed > 0')
        self.window_s = float(window_s)
        self.worst: list[float] = []

    def add(self, t_s: float, lag_s: float) -> None:
        """Count the lag at simulated time t."""
        w = int(t_s // self.window_s)
        while len(self.worst) <= w:
            self.worst.append(-math.inf)
        self.worst[w] = max(self.worst[w], float(lag_s))

    def slope_ms_per_min(self) -> float | None:
        """Least-squares slope of the windows' worst lags, ms per simulated minute."""
        pts = [(i * self.window_s, v) for i, v in enumerate(self.worst) if v > -math.inf]
        if len(pts) < 2:
            return None
        n = len(pts)
        mt = sum(t for t, _ in pts) / n
        mv = sum(v for _, v in pts) / n
        stt = sum((t - mt) ** 2 for t, _ in pts)
        stv = sum((t - mt) * (v - mv) for t, v in pts)
        return stv / stt * 60.0 * 1e3
