"""
The bench's real-time targets (issue 25's Done-when) from rows as the section writes them.

Pure: no graph runs; the rows are what bench.real_time.run_real_time returns.
"""

from __future__ import annotations

from uuv_bringup.bench.report import targets


def _row(n: int, mode: str, p99: float, acked: float, late: int, samples: int = 30001) -> dict:
    return {'vehicles': n, 'mode': mode, 'composed': n >= 4, 'simulated_s': 300.0,
            'exit_status': 0, 'worst_lag_s': 0.012, 'late_samples': late, 'samples': samples,
            'late_share': late / samples, 'lag_trend_ms_per_min': 0.1,
            'response_ms': {'p50': 1.0, 'p99': p99, 'max': 20.0}, 'acknowledged_share': acked}


def test_every_done_when_figure_is_named_against_its_target():
    res = {'real_time': [_row(3, 'default', 4.9, 1.0, 0), _row(10, 'default', 10.5, 0.995, 30),
                         _row(30, 'compose', 9.0, 0.98, 31)]}
    got = targets(res)
    assert got['rt3_response_p99_ms']['met'] is True
    assert got['rt10_response_p99_ms']['met'] is False  # 10.5 > 10
    assert got['rt10_acknowledged_share']['met'] is True
    assert got['rt10_late_share']['met'] is True  # 30 of 30001 <= 0.1 %
    assert got['rt30_late_share']['met'] is False  # 31 of 30001 > 0.1 %
    assert got['rt30_response_p99_ms']['met'] is True and got['rt30_acknowledged_share']['met'] \
        is False
    assert got['rt10_worst_lag_ms'] == {
        'target': 'reported', 'value': 12.0, 'met': None,
        'where': '--real-time x1, 10 vehicles, default (composed), 300 s'}
    assert got['rt30_worst_lag_ms']['target'] == '<= 20'  # issue 13's, kept


def test_a_failed_run_names_no_figure():
    bad = dict(_row(10, 'default', 1.0, 1.0, 0), error='boom')
    assert not [k for k in targets({'real_time': [bad]}) if k.startswith('rt10')]
