"""The plant's wall-clock figures: latency histogram quantiles and the lag trend."""

from __future__ import annotations

import math
import random

import pytest
from uuv_plant.timing import LagWindows, LatencyHistogram


def test_quantiles_match_sorted_samples_to_one_bin():
    rng = random.Random(5)
    xs = [rng.lognormvariate(-7.0, 1.0) for _ in range(20000)]  # ~1 ms, long right tail
    h = LatencyHistogram(bin_s=1e-5, max_s=1.0)
    for x in xs:
        h.add(x)
    xs.sort()
    for q in (0.5, 0.9, 0.99, 0.999):
        exact = xs[math.ceil(q * len(xs)) - 1]
        assert exact <= h.quantile(q) <= exact + 1e-5, q
    assert h.quantile(1.0) == pytest.approx(xs[-1], abs=1e-5)
    s = h.summary_ms()
    assert s['count'] == 20000 and s['max'] == pytest.approx(xs[-1] * 1e3, abs=1e-3)
    assert s['mean'] == pytest.approx(sum(xs) / len(xs) * 1e3, abs=1e-3)  # rounded to 1 us


def test_overflow_and_empty_and_bad_input():
    h = LatencyHistogram(bin_s=1e-3, max_s=0.01)
    assert h.quantile(0.5) is None and h.summary_ms()['p99'] is None
    for x in (0.002, 5.0, -1e-6):  # beyond max_s: the overflow bin; negative: 0
        h.add(x)
    assert h.quantile(1.0) == 5.0 and h.quantile(0.0) == pytest.approx(1e-3)
    assert h.counts[-1] == 1 and len(h.counts) == 11
    with pytest.raises(ValueError):
        h.quantile(1.5)
    with pytest.raises(ValueError):
        LatencyHistogram(bin_s=0.0)


def test_lag_windows_keep_the_worst_and_fit_the_trend():
    w = LagWindows(window_s=10.0)
    for k in range(6000):  # 60 s at 100 Hz; lag grows 2 ms per minute, plus a spike
        t = k * 0.01
        w.add(t, 2e-3 * t / 60.0 + (0.05 if k == 1234 else 0.0))
    assert len(w.worst) == 6
    assert w.worst[1] == pytest.approx(0.05 + 2e-3 * 12.34 / 60.0)
    flat = LagWindows(10.0)
    for k in range(6000):
        flat.add(k * 0.01, 1e-3)
    assert flat.slope_ms_per_min() == pytest.approx(0.0, abs=1e-9)
    grow = LagWindows(10.0)
    for k in range(6000):
        grow.add(k * 0.01, 2e-3 * (k * 0.01) / 60.0)
    assert grow.slope_ms_per_min() == pytest.approx(2.0, rel=0.02)
    assert LagWindows(10.0).slope_ms_per_min() is None
