"""
Every documented launcher mode through the real graph: default, compose, real-time, no-record.

Real-time pacing is checked from the plant's report (its own wall clock), loosely: the plant may
never run ahead of the wall clock, so its mission wall time is at least the simulated time divided
by the rate factor; how far beyond that a loaded machine pushes it is reported, not asserted.
"""

from __future__ import annotations

from collections import Counter
import json
import os
from pathlib import Path
import signal
import subprocess
import time

from conftest import (
    domain_for,
    env_with_domain,
    kill_controller,
    LOCKSTEP_RUN,
    mission_started,
    NO_RECORD_RUN,
    REPO,
    run,
    run_fleet_cmd,
    samples_of,
    SEPARATE_RUN,
    start_fleet,
    wait_for,
)
import pytest
from rosbags.highlevel import AnyReader

VEHICLES = ('uuv_1', 'uuv_2', 'uuv_3')


def _run(args, env, out, timeout=240):
    return run(run_fleet_cmd(*args, '--out', str(out)), env, timeout)


def _bag_counts(bag: Path) -> Counter:
    with AnyReader([bag]) as reader:
        return Counter(c.topic for c, _, _ in reader.messages())


def _report(out: Path, name: str) -> dict:
    return json.loads((out / 'reports' / f'{name}.json').read_text())


@pytest.mark.parametrize('mode', ['default', 'separate', 'no-record',  # real time last: it,
                                  # and the two exclusive tests below drain the others once
                                  pytest.param('real-time', marks=pytest.mark.exclusive)])
def test_every_launcher_mode_runs_a_short_mission(mode, request, shared_run):
    """
    Each mode's short mission, checked alike: the session's run of that mission, shared.

    default, separate, no-record: conftest.LOCKSTEP_RUN (4 s), SEPARATE_RUN (3 s), NO_RECORD_RUN
    (2 s), which other tests read too; real-time: the 5 s run at rate factor 1 of the fixture
    real_time_runs below. Every check is on the run's own sample count, so the length of each
    mission does not matter to them.
    """
    if mode == 'real-time':
        proc, out, _ = request.getfixturevalue('real_time_runs')['1']
        args = REAL_TIME_RUN
    else:
        args = {'default': LOCKSTEP_RUN, 'separate': SEPARATE_RUN,
                'no-record': NO_RECORD_RUN}[mode]
        proc, out = shared_run(*args)
    assert proc.returncode == 0, proc.stderr
    assert 'update ratio' in proc.stdout and 'uuv_3' in proc.stdout
    samples = samples_of(args)  # t = 0, 0.01, ..., duration
    real_time = '--real-time' in args
    for vn in VEHICLES:
        rep = _report(out, f'{vn}_controller')
        if real_time:  # a controller behind the wall clock skips to the newest sample
            assert 0.95 * samples <= rep['samples'] <= samples, (vn, rep)
        else:
            assert rep['samples'] == samples, (vn, rep)
        assert rep['events'] >= 1
    plant = _report(out, 'plant')
    assert plant['status'] == 'completed' and plant['samples'] == samples
    assert plant['mode'] == ('real_time' if real_time else 'lockstep')
    # launch.plan.REAL_TIME_NICE: raised in real time where allowed (root: these tests)
    assert plant['niceness'] == (-10 if real_time and os.geteuid() == 0 else 0)
    resp = plant['controller_response_ms']
    if real_time:  # no acknowledgements without --measure-response
        assert resp['count'] == 0 and plant['acknowledged_vehicle_samples'] == 0
        assert len(plant['worst_lag_per_window_s']) == 1 and plant['lag_window_s'] == 10.0
    else:  # lockstep: every vehicle-sample acknowledged once, and timed
        assert resp['count'] == plant['acknowledged_vehicle_samples'] == 3 * samples
        assert 0 < resp['p50'] <= resp['p99'] <= resp['max']
        assert 'controller response (sample published -> acknowledged)' in proc.stdout
    if '--no-record' in args:
        assert not list(out.glob('*.mcap')) and 'bag:' not in proc.stdout
    else:
        counts = _bag_counts(out)
        for vn in VEHICLES:
            assert counts[f'/{vn}/odom'] == samples
            assert counts[f'/{vn}/wrench'] == _report(out, f'{vn}_controller')['events']


REAL_TIME_RUN = ('--real-time', '--duration', '5')


@pytest.fixture(scope='module')
def real_time_runs(tmp_path_factory):
    """Two 5 s real-time missions, at rate factor 1 and 2, in domains of their own."""
    runs = {}
    for k, factor in enumerate(('1', '2')):
        out = tmp_path_factory.mktemp('rt') / f'x{factor}'
        env = env_with_domain(domain_for(1003 + k))
        args = list(REAL_TIME_RUN) + (['--rate-factor', factor] if factor != '1' else [])
        t0 = time.monotonic()
        proc = _run(args, env, out)
        runs[factor] = (proc, out, time.monotonic() - t0)
    return runs


@pytest.mark.exclusive  # real time: paced against the wall clock
def test_real_time_5_s_runs_paced_and_records(real_time_runs):
    proc, out, launcher_wall = real_time_runs['1']
    assert proc.returncode == 0, proc.stderr
    plant = _report(out, 'plant')
    wall = plant['mission_wall_s']
    print(
        f'real time x1, 5 s: mission wall {wall:.2f} s, '
        f'worst lag {plant["worst_lag_s"] * 1e3:.1f} ms, '
        f'launcher wall {launcher_wall:.1f} s'
    )
    assert wall >= 5.0 * 0.999  # never ahead of the wall clock
    assert plant['worst_lag_s'] >= 0.0
    assert 'worst lag of the plant clock' in proc.stdout
    counts = _bag_counts(out)
    for vn in VEHICLES:
        assert counts[f'/{vn}/odom'] == 501  # t = 0 .. 5.00 s at 100 Hz
        assert counts[f'/{vn}/wrench'] >= 1
        assert counts[f'/{vn}/trigger'] == counts[f'/{vn}/wrench']
        # Every sample reaches the bag; a controller behind the wall clock skips to the newest
        # (qos.LATEST), as test_every_launcher_mode_runs_a_short_mission allows too.
        assert 0.95 * 501 <= _report(out, f'{vn}_controller')['samples'] <= 501


@pytest.mark.exclusive  # real time: 95 % of the samples acknowledged in time
def test_measure_response_times_real_time_controllers(tmp_path, ros_env):
    """--measure-response: real-time controllers acknowledge samples; the plant times them."""
    out = tmp_path / 'run'
    proc = _run(['--real-time', '--measure-response', '--duration', '2', '--compose'],
                ros_env, out)
    assert proc.returncode == 0, proc.stderr
    plant = _report(out, 'plant')
    resp = plant['controller_response_ms']
    # Nearly every vehicle-sample acknowledged (a late controller may skip one), each timed.
    assert 0.95 * 3 * 201 <= resp['count'] == plant['acknowledged_vehicle_samples'] <= 3 * 201
    assert 0 < resp['p50'] <= resp['p99'] <= resp['max'] < 1000.0
    line = next(ln for ln in proc.stdout.splitlines() if 'controller response' in ln)
    assert f'p99 {resp["p99"]:.2f} ms' in line and f'{resp["count"]} of 603' in line


def test_measure_response_needs_real_time(tmp_path, ros_env):
    proc = _run(['--measure-response', '--duration', '1'], ros_env, tmp_path / 'run')
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        'run_fleet: --measure-response needs --real-time (lockstep always measures)']
    assert not (tmp_path / 'run').exists()


def test_rate_factor_2_halves_the_wall_time(real_time_runs):
    (p1, out1, _), (p2, out2, _) = real_time_runs['1'], real_time_runs['2']
    assert p1.returncode == 0 and p2.returncode == 0, (p1.stderr, p2.stderr)
    w1 = _report(out1, 'plant')['mission_wall_s']
    w2 = _report(out2, 'plant')['mission_wall_s']
    print(f'mission wall: x1 {w1:.2f} s, x2 {w2:.2f} s (ratio {w2 / w1:.2f})')
    assert w2 >= 2.5 * 0.999  # paced, never ahead
    assert w2 < 0.8 * w1
    assert _report(out2, 'plant')['rate_factor'] == 2.0
    assert _bag_counts(out2)['/uuv_1/odom'] == 501


def test_real_time_sigint_mid_run_leaves_a_readable_bag(tmp_path, ros_env):
    from uuv_bringup.analysis import bag_analysis

    out = tmp_path / 'bag'
    proc = start_fleet(['--real-time', '--duration', '60'], ros_env, out)
    wait_for(lambda: mission_started(out), 120, 'the mission to start', proc)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert (out / 'metadata.yaml').is_file()
    a = bag_analysis.analyze_bag(out)
    assert a.metrics['vehicles']['uuv_1']['samples'] > 50
    assert _report(out, 'plant')['status'] == 'interrupted'


def test_real_time_dead_controller_is_noticed_and_named(tmp_path, ros_env):
    """
    Check that the dead-controller policy of lockstep holds in real time.

    The heartbeat stops, the vehicle gets zero thrust, the run exits 3.
    """
    out = tmp_path / 'bag'
    proc = start_fleet(['--real-time', '--duration', '6', '--ack-timeout', '3', '--separate'],
                       ros_env, out)
    wait_for(lambda: mission_started(out), 120, 'the mission to start', proc)
    kill_controller(proc, 'uuv_2')
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3, stderr
    assert '/uuv_2/controller' in stderr
    rep = _report(out, 'plant')
    assert rep['dead_controllers'] == ['/uuv_2/controller']
    assert rep['samples'] == 601
    assert _bag_counts(out)['/uuv_1/odom'] == 601


@pytest.mark.parametrize('lockstep', ['true', 'false'])
def test_plant_not_ready_logs_its_cause_last(lockstep, ros_env):
    """
    Start the plant with no controllers at all: it gives up after ready_timeout_s.

    Exit 4, the cause on its last line.
    """
    import sys

    proc = subprocess.run(
        [
            sys.executable,
            '-m',
            'uuv_plant.plant_node',
            '--ros-args',
            '-p',
            'ready_timeout_s:=1.0',
            '-p',
            f'lockstep:={lockstep}',
            '-p',
            'record:=false',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 4, proc.stderr
    last = [ln for ln in proc.stderr.splitlines() if ln.strip()][-1]
    assert 'not ready after 1 s' in last and 'uuv_1, uuv_2, uuv_3' in last, proc.stderr


def test_echo_topic_prints_trigger_events_of_a_running_fleet(tmp_path, ros_env):
    """scripts/echo_topic.py, the stand-in for `ros2 topic echo`, on a live run's domain."""
    import sys

    out = tmp_path / 'bag'
    proc = start_fleet(['--real-time', '--duration', '20', '--no-record'], ros_env, out)
    try:
        wait_for(lambda: mission_started(out), 120, 'the mission to start', proc)
        echo = run([sys.executable, str(REPO / 'scripts' / 'echo_topic.py'), '/uuv_1/trigger',
                    '--domain-id', ros_env['ROS_DOMAIN_ID'], '--count', '2', '--wait', '20'],
                   ros_env, timeout=60)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout.count('event_index') == 2 and 'uuv_1/trigger' in echo.stdout


def test_odometry_observer_runs_without_the_accel_topic(tmp_path, ros_env, shared_run):
    """gains.observer=odometry: no controller subscribes /uuv_i/accel, and the fleet still runs."""
    out = tmp_path / 'run'
    proc = _run(['--duration', '2', '--no-record', '--gain', 'observer=odometry'], ros_env, out)
    assert proc.returncode == 0, proc.stderr
    subs = _report(out, 'plant')['subscribers_at_start']
    for vn in VEHICLES:
        assert subs[f'/{vn}/accel'] == 0 and subs[f'/{vn}/odom'] == 1
        rep = _report(out, f'{vn}_controller')
        assert rep['samples'] == 201 and rep['events'] >= 1
    # Beside it, the default observer's: the session's no-record run (conftest.NO_RECORD_RUN).
    default, default_out = shared_run(*NO_RECORD_RUN)
    assert default.returncode == 0, default.stderr
    assert _report(default_out, 'plant')['subscribers_at_start']['/uuv_1/accel'] == 1


def test_split_bag_mode_records_one_bag_in_several_files(tmp_path, ros_env):
    """--max-bag-duration: the recorder splits the bag; the analysis reads it whole."""
    from uuv_bringup.analysis.bag_analysis import analyze_bag

    out = tmp_path / 'split'
    proc = _run(['--duration', '3', '--max-bag-duration', '1', '--quiet'], ros_env, out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    files = sorted(out.glob('*.mcap'))
    assert len(files) >= 3
    counts = _bag_counts(out)
    assert all(counts[f'/{vn}/odom'] == 301 for vn in VEHICLES)
    a = analyze_bag(out)
    assert all(a.vehicles[vn].t_ns.size == 301 for vn in VEHICLES) and not a.partial
    size = _run(['--duration', '2', '--max-bag-size', '0.05', '--quiet'], ros_env,
                tmp_path / 'by_size')
    assert size.returncode == 0, size.stderr
    assert len(list((tmp_path / 'by_size').glob('*.mcap'))) >= 2


def test_a_second_run_on_a_claimed_domain_refuses_at_once(tmp_path, ros_env):
    """Run isolation: the launcher claims its domain; a user-chosen busy one is exit 2."""
    first = tmp_path / 'first'
    proc = start_fleet(['--real-time', '--duration', '30', '--no-record'], ros_env, first)
    try:
        wait_for(lambda: mission_started(first), 120, 'the first mission to start')
        t0 = time.monotonic()
        second = _run(['--duration', '2', '--no-record'], ros_env, tmp_path / 'second')
        took = time.monotonic() - t0
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert second.returncode == 2, second.stderr
    line = second.stderr.strip().splitlines()
    assert len(line) == 1 and f'ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]} is in use' in line[0]
    assert str(first) in line[0] and not (tmp_path / 'second').exists()
    assert took < 20  # refused before anything started (reported, loosely bounded)
    # Unset, the launcher picks a free domain instead: both may run at once.
    env = {k: v for k, v in ros_env.items() if k != 'ROS_DOMAIN_ID'}
    free = _run(['--duration', '1', '--no-record', '--quiet'], env, tmp_path / 'free')
    assert free.returncode == 0, free.stderr
