"""
A process that stalls loses nothing and is not misjudged (issue 21).

Lockstep graphs on loopback; a stall is SIGSTOP / SIGCONT of one node process. The recorder is
part of the flow control (uuv_plant.recorder_flow): paused, it pauses the mission, and the bag
is the bag of the run unpaused (its per-topic sequences, compared as test_isolation.py does).
In real time nothing waits: what a paused recorder lost is counted, stream by stream, against
what the publishers report (analysis.holes.message_loss), and the run ends with exit 7.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from conftest import LOCKSTEP_RUN, mission_started, REPO, run, run_fleet_cmd, start_fleet
from conftest import node_pid, wait_for
import pytest
from test_isolation import _sequences  # decoded: equal messages compare equal
from uuv_bringup.record import custom_data, read_bag

MISSION = ('--duration', '8')
"""800 samples a vehicle: long enough (some 3 s of wall at least) for a pause mid-mission."""


def paused_run(tmp_path: Path, env, module: str, pause_s: float, *args: str,
               after_s: float = 0.3):
    """Run the mission with ``module``'s process paused ``pause_s`` wall s, ``after_s`` in."""
    out = tmp_path / 'paused'
    proc = start_fleet([*MISSION, *args], env, out)
    try:
        wait_for(lambda: mission_started(out), 120, 'the mission start', proc)
        time.sleep(after_s)
        pid = node_pid(proc, module)
        os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(pause_s)
        finally:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:  # declared dead and killed meanwhile
                pass
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, stdout, stderr, out


@pytest.fixture(scope='module')
def unpaused(tmp_path_factory):
    """Return the bag's sequences of the mission run without a pause."""
    from conftest import env_with_domain, domain_for

    out = tmp_path_factory.mktemp('unpaused') / 'bag'
    proc = run(run_fleet_cmd(*MISSION, '--out', str(out)), env=env_with_domain(domain_for(900)))
    assert proc.returncode == 0, proc.stderr
    return _sequences(out)


@pytest.mark.parametrize('pause_s', [5.0, 15.0])
def test_a_paused_recorder_pauses_the_mission_and_the_bag_is_whole(tmp_path, ros_env,
                                                                   unpaused, pause_s):
    code, _, stderr, out = paused_run(tmp_path, ros_env, 'uuv_bringup.record.recorder_node',
                                      pause_s)
    assert code == 0, stderr
    assert 'foreign' not in stderr
    got = _sequences(out)
    assert sorted(got) == sorted(unpaused)
    for topic in unpaused:
        assert len(got[topic]) == len(unpaused[topic]), topic
        assert got[topic] == unpaused[topic], topic
    assert len(read_bag(out).data['/uuv_1/odom']) == 801


def test_a_controller_paused_15_s_with_ack_timeout_60_completes(tmp_path, ros_env, unpaused):
    code, _, stderr, out = paused_run(tmp_path, ros_env, '__ns:=/uuv_2', 15.0,
                                      '--ack-timeout', '60', '--separate')
    assert code == 0, stderr
    assert 'foreign' not in stderr and 'dead' not in stderr
    assert _sequences(out) == unpaused


def test_a_recorder_silent_past_its_timeout_ends_the_run_with_exit_3(tmp_path, ros_env):
    # Paused 1.2 s in: past two of the recorder's 0.5 s flushes, so the bag holds samples to
    # repair (0.3 s in, a recorder killed before its first flush left none: seen once), and a
    # 30 s mission, so that 1.2 s of wall is still mid-mission on a fast machine.
    code, _, stderr, out = paused_run(tmp_path, ros_env, 'uuv_bringup.record.recorder_node',
                                      12.0, '--recorder-timeout', '4', '--duration', '30',
                                      after_s=1.2)
    assert code == 3, stderr
    line = stderr.strip().splitlines()[-1]
    assert 'recorder' in line and 't = ' in line and 'repair_bag' in line, line
    fixed = tmp_path / 'fixed'
    rep = subprocess.run([os.sys.executable, str(REPO / 'scripts' / 'repair_bag.py'), str(out),
                          '--out', str(fixed)], capture_output=True, text=True, cwd=REPO)
    assert rep.returncode == 0, rep.stderr
    assert read_bag(fixed).data['/uuv_1/odom']


def _published(out: Path) -> dict[str, int]:
    """Return topic -> messages published, read from each publisher's own report."""
    got: dict[str, int] = {}
    for path in (out / 'reports').glob('*.json'):
        if path.name != 'recorder.json':
            for topic, n in json.loads(path.read_text()).get('published', {}).items():
                got[topic] = got.get(topic, 0) + n
    return got


def _in_bag(out: Path) -> dict[str, int]:
    """Return topic -> messages in the bag (every recorded topic), counted by reading it."""
    raw = read_bag(out)
    return {t: len(raw.times.get(t, [])) for t in raw.topics}


def _progress_s(out: Path) -> float:
    """Return the plant's last progress line's simulated time (s; -1 before any)."""
    t = -1.0
    for log in out.parent.glob(f'.{out.name}.*/logs/plant.log'):
        for line in log.read_text().splitlines():
            if '"progress"' in line:
                t = max(t, json.loads(line)['t_s'])
    return t


def test_the_loss_of_each_stream_is_placed_as_far_as_the_stream_tells(tmp_path):
    """
    A bag written by hand, short of its publishers' counts: odom, a trigger, its wrench, an echo.

    odom k = 0..9 without 3, 4 and 9; events 1..5 at k = 1, 3, 5, 7, 9, the trigger without
    events 2 and 5, the wrench without events 2 and 4; the echo without one of its 5.
    """
    from rclpy.serialization import serialize_message
    from uuv_bringup.analysis import holes
    from uuv_bringup.record import BagWriter, set_custom_data
    from uuv_msgs_py import cdr, messages

    dt = 10_000_000
    bag = tmp_path / 'bag'
    w = BagWriter(bag)
    odom = w.add_connection('/uuv_1/odom', 'nav_msgs/msg/Odometry')
    trig = w.add_connection('/uuv_1/trigger', 'diagnostic_msgs/msg/DiagnosticArray')
    wren = w.add_connection('/uuv_1/wrench', 'geometry_msgs/msg/WrenchStamped')
    echo = w.add_connection('/uuv_1/wrench_applied', 'geometry_msgs/msg/WrenchStamped')
    prefix = cdr.stamped_cdr_prefix('uuv_1/base_link')
    for k in (0, 1, 2, 5, 6, 7, 8):
        w.write(odom, k * dt, cdr.odometry_cdr(cdr.odometry_cdr_prefix(1), k * 0.01, [0.0] * 3,
                                               [0.0] * 3))
    for n, k in enumerate((1, 3, 5, 7, 9), start=1):
        if n not in (2, 5):
            msg = messages.trigger_event(1, k * 0.01, n, 1.0, 1.0, 0.0, 0.0, 'chi>=L')
            w.write(trig, k * dt, serialize_message(msg))
        if n not in (2, 4):
            w.write(wren, k * dt, cdr.wrench_cdr(prefix, k * 0.01, [1.0, 0.0, 0.0]))
        if n != 3:
            w.write(echo, k * dt, cdr.wrench_cdr(prefix, k * 0.01, [1.0, 0.0, 0.0]))
    w.close()
    published = holes.published_counts([
        {'published': {'/uuv_1/odom': 10, '/uuv_1/wrench_applied': 5}},
        {'published': {'/uuv_1/wrench': 5, '/uuv_1/trigger': 5}},
        {'channel': {'published': {'/uuv_1/inbox': 2}}}])
    assert published['/uuv_1/inbox'] == 2
    written = {'/uuv_1/odom': 7, '/uuv_1/trigger': 3, '/uuv_1/wrench': 3,
               '/uuv_1/wrench_applied': 4}
    loss = holes.message_loss(bag, published, written, end_s=0.1)
    assert loss['/uuv_1/odom'] == {'published': 10, 'in_bag': 7, 'lost': 3,
                                   'holes': [[0.03, 0.04], [0.09, 0.09]]}
    assert loss['/uuv_1/trigger']['between'] == [[0.01, 0.05], [0.07, 0.1]]
    assert loss['/uuv_1/wrench']['lost'] == 2
    assert loss['/uuv_1/wrench']['at'] == [0.07]  # event 4: its trigger kept, its wrench not
    assert loss['/uuv_1/wrench']['between'] == [[0.01, 0.05], [0.07, 0.1]]  # event 2
    assert loss['/uuv_1/wrench_applied'] == {'published': 5, 'in_bag': 4, 'lost': 1,
                                             'between': None}
    assert holes.loss_line(loss).startswith('8 messages missing in 4 stream(s) from t = 0.010 s')
    assert holes.message_loss(bag, {'/uuv_1/odom': 7}, written, end_s=0.1) == {}
    assert set_custom_data(bag, 'lost_messages', json.dumps(loss))
    assert json.loads(custom_data(bag)['lost_messages']) == loss
    from uuv_bringup.tools.analyze_bag import _counted_loss
    assert _counted_loss(str(bag)) == holes.loss_line(loss)  # analyze_bag's line
    assert len(read_bag(bag).data['/uuv_1/odom']) == 7  # still a readable, complete bag


def test_a_lockstep_run_counts_nothing_lost(shared_run):
    proc, out = shared_run(*LOCKSTEP_RUN)
    assert proc.returncode == 0, proc.stderr
    assert 'lost_messages' not in custom_data(out) and 'lost_samples' not in custom_data(out)
    published, in_bag = _published(out), _in_bag(out)
    assert {t: in_bag[t] for t in published if t in in_bag} == \
        {t: n for t, n in published.items() if t in in_bag}
    assert sum(n for t, n in published.items() if t.endswith('/wrench')) > 10


@pytest.mark.exclusive  # real time: the controllers keep up enough to overflow events too
def test_a_real_time_recorder_paused_past_its_history_counts_every_lost_message(
        tmp_path, ros_env):
    """
    Real time x4, an event every sample; the recorder paused 0.3 s in, till t = 30 s simulated.

    Some 2800 samples a stream are published while it is paused (and as many events as the
    controllers, behind the wall clock under load, take: over 1000 unless they take less than
    a third): the publishers' history (1000) keeps the last ones for it, the rest is lost. It
    resumes with 6 s of the mission to go: what it has not taken of the history when a
    publisher ends is lost too (counted the same), the rest is a hole inside the stream; one
    that delivers nothing after the pause leaves a bag that ends early (analyze_bag: partial).
    ``--ack-timeout 60``: a controller starved of the CPU is not declared dead;
    ``--recorder-timeout 300``: nor the paused recorder. x4, not x8 (session 10): since the
    recorder takes one bundle per sample the plant keeps x8's pace while the recorder is
    paused, and in a fresh clone's suite the controllers then took under a third of the
    samples: no event stream overflowed.
    """
    sc = tmp_path / 'time.yaml'
    sc.write_text((REPO / 'scenarios' / 'paper.yaml').read_text().replace(
        '  trigger: event', '  trigger: time'))
    out = tmp_path / 'rt'
    proc = start_fleet(['--scenario', str(sc), '--real-time', '--rate-factor', '4',
                        '--duration', '36', '--ack-timeout', '60', '--recorder-timeout', '300',
                        '--quiet'], ros_env, out)
    try:
        wait_for(lambda: mission_started(out), 120, 'the mission start', proc)
        time.sleep(0.3)
        pid = node_pid(proc, 'uuv_bringup.record.recorder_node')
        os.kill(pid, signal.SIGSTOP)
        try:  # the plant's progress lines come every 10 s simulated
            # Once the history is full the plant slows (20 -> 30 s took 10 s of wall at x8,
            # session 9; docs/faults.md): minutes under load, so long waits on both sides.
            wait_for(lambda: _progress_s(out) >= 30.0, 280, 'the plant at t = 30 s')
        finally:
            os.kill(pid, signal.SIGCONT)
        _, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 7, stderr
    lost = json.loads(custom_data(out)['lost_messages'])
    published, in_bag = _published(out), _in_bag(out)
    assert set(in_bag) - set(published) == {'/parameter_events'}  # rclpy's, no count
    for topic, n in in_bag.items():  # in the bag + lost == published, every recorded stream
        if topic in published:
            assert n + lost.get(topic, {}).get('lost', 0) == published[topic], topic
            assert topic not in lost or lost[topic]['in_bag'] == n, topic
    streams = [f'/uuv_{i}/{leaf}' for i in (1, 2, 3) for leaf in ('odom', 'accel')]
    assert all(lost[t]['lost'] > 0 for t in streams), lost.keys()
    assert any(t.endswith(('/wrench', '/trigger')) for t in lost), lost.keys()
    raw = read_bag(out, lambda t: t == '/uuv_1/odom')
    kept = {round(t / 1e7) for t in raw.times['/uuv_1/odom']}
    missing = {k for k in range(published['/uuv_1/odom']) if k not in kept}
    assert missing == {k for a, b in lost['/uuv_1/odom']['holes']
                       for k in range(round(a * 100), round(b * 100) + 1)}
    total = sum(v['lost'] for v in lost.values())
    line = stderr.strip().splitlines()[-1]
    assert line.startswith(f'run_fleet: incomplete bag: {total} messages missing in '
                           f'{len(lost)} stream(s)'), line
    assert f'/uuv_1/odom {lost["/uuv_1/odom"]["lost"]} of {published["/uuv_1/odom"]}' in line
    assert 'custom_data.lost_messages' in line
    ana = subprocess.run([sys.executable, str(REPO / 'scripts' / 'analyze_bag.py'), str(out)],
                         capture_output=True, text=True, cwd=REPO)
    assert ana.returncode == 0, ana.stderr
    assert f'the run counted {total} messages missing in {len(lost)} stream(s)' in ana.stdout
    inside = sum(1 for k in missing if min(kept) < k < max(kept))  # holes between samples kept
    if inside:
        assert f'/uuv_1/odom {inside} samples missing' in ana.stdout, ana.stdout
    else:  # nothing came after the pause (seen under load: docs/faults.md, "Stalls")
        assert f'uuv_1 has {len(kept)} of the {published["/uuv_1/odom"]} samples' in ana.stdout
