"""
Run scripts/bench.py --quick and scripts/fixed_time_check.py on a small case.

They run and write what they say.

No wall-clock figure is asserted (the machine is shared): only that the keys
are there and the numbers are positive.
"""

from __future__ import annotations

import json
import os
import sys

from conftest import domain_for, env_with_domain, REPO, run
import pytest

BENCH = REPO / 'scripts' / 'bench.py'
CHECK = REPO / 'scripts' / 'fixed_time_check.py'


def _positive(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0


@pytest.fixture(scope='module')
def bench_quick(tmp_path_factory):

    out = tmp_path_factory.mktemp('bench') / 'bench.json'
    proc = run([sys.executable, str(BENCH), '--quick', '--json', str(out)],
               env_with_domain(domain_for(1002)), timeout=900)
    return proc, out


def test_bench_quick_runs_and_prints_the_table(bench_quick):
    proc, out = bench_quick
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    for heading in (
        '1. ROS graph',
        '2. Per-sample cost',
        '3. Wrench messages',
        '4. Batch core',
        '5. DDS round trip',
        '6. ROS graph in real time',
        'Targets',
    ):
        assert heading in proc.stdout
    assert out.is_file()


def test_bench_json_keys_and_positive_numbers(bench_quick):
    _, out = bench_quick
    res = json.loads(out.read_text())
    m = res['machine']
    for key in ('date', 'cpu', 'cores', 'python', 'rclpy'):
        assert m[key]
    assert res['quick'] is True
    (rt,) = res['real_time']
    assert rt['vehicles'] == 3 and rt['exit_status'] == 0 and rt['samples'] == 201
    assert rt['worst_lag_s'] >= 0 and rt['mission_wall_s'] >= 2.0 * 0.999
    assert rt['plant_niceness'] == (-10 if os.geteuid() == 0 else 0)  # plan.REAL_TIME_NICE
    rows = {(r['vehicles'], r['compose']): r for r in res['graph']}
    assert set(rows) == {(3, False), (10, True)}
    for r in rows.values():
        assert r['exit_status'] == 0
        assert len(r['rtf_runs']) == 1 and 'wakeups_per_sample' in r
        # The base commit's code beside the new code, or one line saying why it could not be
        if 'base' in r:
            b = r['base']
            assert b['exit_status'] == 0 and _positive(b['real_time_factor']) and b['commit']
            assert r['ratio'] == pytest.approx(r['real_time_factor'] / b['real_time_factor'],
                                               rel=1e-2)
        else:
            assert 'cannot be checked out' in r['base_error'], r
        for key in (
            'real_time_factor',
            'peak_rss_mb',
            'peak_pss_mb',
            'startup_s',
            'wall_s',
            'simulated_s',
        ):
            assert _positive(r[key]), (key, r)
        assert r['mode'].startswith('lockstep') and r['executor']
    s = res['step_cost_us']
    assert _positive(s['controller_step_n1']) and _positive(s['plant_advance_3_vehicles'])
    t = res['trigger']
    assert t['baseline_period_s'] == pytest.approx(0.01)
    assert 'batch core' in t['source']
    for mode in ('event', 'time'):
        assert len(t[mode]['wrench_messages']) == 3 and all(
            _positive(x) for x in t[mode]['wrench_messages']
        )
    assert (
        t['time']['wrench_messages'] == [t['samples']] * 3
    )  # the baseline updates at every sample
    assert t['event']['total'] <= t['time']['total']
    b = res['batch']
    for key in (
        'vehicles',
        'mission_s',
        'wall_s',
        'cpu_s',
        'vehicle_missions_per_wall_min',
        'vehicle_missions_per_cpu_min',
    ):
        assert _positive(b[key]), key
    d = res['dds_round_trip']
    for key in ('median_us', 'p90_us', 'min_us', 'rtf_ceiling_one_vehicle', 'message_bytes'):
        assert _positive(d[key]), key
    for key in (
        'rtf_3_vehicles_default',
        'batch_missions_per_min_one_core',
        'peak_rss_3_vehicles_mb',
    ):
        assert key in res['targets'] and res['targets'][key]['met'] in (True, False)


def test_base_code_runs_from_its_own_checkout(tmp_path):
    """The base code's environment imports the base's packages, or it says why it cannot."""
    from uuv_bringup.bench import base_code

    new = base_code.new_code()
    if new.commit == 'installed':
        pytest.skip('not run from a git checkout')
    assert base_code.verify(new) is None
    env = base_code.code_env(tmp_path)  # a folder without the packages: nothing of it on the path
    assert str(tmp_path) not in env['PYTHONPATH']
    missing = base_code.base_code('0' * 40, tmp_path)
    assert isinstance(missing, str) and 'is not in this clone' in missing
    got = base_code.base_code('HEAD', tmp_path)
    if isinstance(got, str):
        pytest.skip(got)
    try:
        assert got.root.is_relative_to(tmp_path) and base_code.verify(got) is None
        wrong = base_code.Code('base', got.commit, got.root, dict(new.env))
        assert 'imports from elsewhere' in base_code.verify(wrong)  # the check can fail
    finally:
        base_code.remove(got)
    assert not got.root.exists()


def test_fixed_time_check_small(tmp_path):
    out = tmp_path / 'ftc'
    proc = run([sys.executable, str(CHECK), '--cases', '20', '--duration', '3', '--out',
                str(out), '--seed', '3', '--quiet'], timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'T_max = 54.3 s' in proc.stdout
    assert 'saturated' in proc.stdout and 'unsaturated' in proc.stdout
    doc = json.loads((out / 'fixed_time_check.json').read_text())
    assert doc['T_max_s'] == pytest.approx(54.3, abs=0.05)
    assert doc['tolerance_m'] == 0.1 and doc['seed'] == 3
    for variant in ('saturated', 'unsaturated'):
        s = doc['summary'][variant]
        assert s['cases'] == 20 and 0 <= s['settled'] <= 20 and 0.0 <= s['fraction_settled'] <= 1.0
        assert s['mission_s'] == 3.0
        assert len(doc['cases'][f'{variant}_settling_time_s']) == 20
        assert all(x is None or 0 <= x <= 3.0 for x in doc['cases'][f'{variant}_settling_time_s'])
    r0 = doc['cases']['initial_error_m']
    assert len(r0) == 20 and all(0.01 <= r <= 1000.0 for r in r0)
    # Against the physical limit: the minimum time per case, and settling / minimum.
    assert doc['mission_s'] == 3.0 and doc['mission_auto'] is False
    t_min = doc['cases']['minimum_time_s']
    assert len(t_min) == 20 and all(t > 0.29 for t in t_min)
    assert doc['min_time']['at_m']['1000']['approaching_s'] == pytest.approx(286.5, abs=0.1)
    assert doc['min_time']['at_m']['1000']['receding_s'] == pytest.approx(667.6, abs=0.1)
    table = doc['ratio_table']
    assert len(table['r0_m']) == 5
    for variant in ('saturated', 'unsaturated'):
        ratio = doc['cases'][f'{variant}_settling_over_min_time']
        ts = doc['cases'][f'{variant}_settling_time_s']
        for x, t, m in zip(ratio, ts, t_min):
            assert (x is None) == (t is None) and (x is None or x == pytest.approx(t / m))
        for d, worst in zip(doc['summary'][variant]['by_decade'], table[variant]):
            assert worst == d['worst_settling_over_min_time']
            assert (worst is None) == (d['settled'] == 0)
    assert 'settling time / minimum time, worst settled case per decade' in proc.stdout
    assert (out / 'fixed_time_check.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_fixed_time_check_gives_the_same_results_on_every_core(tmp_path):
    """
    One worker against two, and against Dask distributed (local cluster): identical results.

    (Other chunk sizes differ in the last bits only: numpy's vector paths depend on the array
    length; the docstring of run_variant says so.)
    """
    docs = []
    for k, extra in enumerate((['--workers', '1', '--batch', '3'],
                               ['--workers', '2', '--batch', '3'],
                               ['--workers', '2', '--batch', '3', '--scheduler', 'local'])):
        out = tmp_path / f'w{k}'
        proc = run([sys.executable, str(CHECK), '--cases', '12', '--duration', '2', '--out',
                    str(out), '--seed', '5', *extra], timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        docs.append(json.loads((out / 'fixed_time_check.json').read_text()))
        if k == 1:
            assert '2 worker(s)' in proc.stdout + proc.stderr
        if k == 2:  # Dask distributed, a LocalCluster of two worker processes
            assert 'dask local' in proc.stderr
    for other in docs[1:]:
        assert docs[0]['cases'] == other['cases']
        for variant in docs[0]['summary']:
            a, b = dict(docs[0]['summary'][variant]), dict(other['summary'][variant])
            a.pop('wall_s'), b.pop('wall_s')
            assert a == b


def test_fixed_time_check_rejects_bad_options(tmp_path):
    proc = run([sys.executable, str(CHECK), '--cases', '0', '--out', str(tmp_path)], timeout=60)
    assert proc.returncode == 2 and 'below 1' in proc.stderr


def test_fixed_time_check_duration_auto_and_options(tmp_path):
    from uuv_bringup.experiments.fixed_time_check import _duration, auto_duration_s

    assert _duration('auto') is None and _duration('42') == 42.0
    assert auto_duration_s([0.3, 1.0]) == 120.0  # the floor
    assert auto_duration_s([0.3, 286.5]) == 860.0  # 3 x the largest minimum time, rounded up
    bad = run([sys.executable, str(CHECK), '--duration', 'soon', '--out', str(tmp_path)],
              timeout=60)
    assert bad.returncode == 2 and 'or auto' in bad.stderr
    # --gain trigger=time: the time-triggered variant is run and has its ratio row.
    out = tmp_path / 'ftc'
    proc = run([sys.executable, str(CHECK), '--cases', '4', '--duration', '1', '--out', str(out),
                '--gain', 'trigger=time', '--quiet'], timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / 'fixed_time_check.json').read_text())
    assert set(doc['summary']) == {'saturated', 'unsaturated', 'saturated_time_triggered'}
    assert doc['variants']['saturated']['trigger'] == 'event'
    assert len(doc['ratio_table']['saturated_time_triggered']) == 5
    assert 'warning: mission 1 s' in proc.stderr
