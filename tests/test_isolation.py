"""
Runs never mix (issue 14): the domain lock, the graph check, the backstop, concurrent runs.

Real graphs on loopback. A "foreign" process here is one that does not take the domain lock:
an rclpy process of its own, or a second launcher with a lock folder of its own (what a run on
another machine is to this one).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
import time

from conftest import env_with_domain, REPO, run, run_fleet_cmd, SEPARATE_RUN
from conftest import mission_started as _mission_started
from conftest import start_fleet as _start
from conftest import wait_for as _wait_for
import pytest
from uuv_bringup.launch import rosenv
from uuv_bringup.launch.runinfo import comparable_config
from uuv_bringup.record.bag_io import custom_data, read_bag
from uuv_msgs_py import names
from uuv_msgs_py.cdr import string_from_cdr


@pytest.fixture
def ros_env(worker_domain):
    """Give the production graph watch and heartbeat: this module's subject is the watch."""
    return env_with_domain(worker_domain, production=True)


INJECTOR = r"""
import os, time
import rclpy
from geometry_msgs.msg import WrenchStamped
from uuv_msgs_py import qos
rclpy.init()
node = rclpy.create_node("injector")
pub = node.create_publisher(WrenchStamped, "/uuv_1/wrench", qos.CONTROL)
print("pid", os.getpid(), flush=True)
w = WrenchStamped()
w.header.frame_id = "uuv_1/base_link"
w.wrench.force.x = 100.0
end = time.monotonic() + 120
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count():
        pub.publish(w)
"""


def _sequences(bag: Path) -> dict[str, list]:
    """
    Return topic -> [(bag time, message)] of a bag, decoded, the mission config without its run.

    Decoded, because the trigger diagnostics' CDR has padding bytes that are not always zero
    (rclpy's serializer leaves them as they were), so two equal messages may differ as bytes.
    /parameter_events included: the recorder drops the nodes' parameter declarations at
    start-up (they race with its subscription, on the wall clock) and writes only changes,
    of which these runs have none.
    """
    from rclpy.serialization import deserialize_message

    raw = read_bag(bag)
    out = {}
    for topic, msgs in raw.data.items():
        seq = list(zip(raw.times[topic], msgs))
        if topic == names.CONFIG_TOPIC:
            seq = [(t, comparable_config(json.loads(string_from_cdr(m)))) for t, m in seq]
        else:
            pkg, _, typ = raw.topics[topic].split('/')
            cls = getattr(__import__(f'{pkg}.msg', fromlist=[typ]), typ)
            seq = [(t, deserialize_message(m, cls)) for t, m in seq]
        out[topic] = seq
    return out


def _stderr_lines(text: str, word: str) -> list[str]:
    return [line for line in text.splitlines() if word in line]


def test_a_foreign_publisher_aborts_the_run_with_one_line_and_a_suspect_bag(tmp_path, ros_env):
    out = tmp_path / 'bag'
    # Long enough (simulated; lockstep runs at several times real time) for the injector,
    # started once the mission runs, to find it running.
    proc = _start(['--duration', '120'], ros_env, out)
    inj = None
    try:
        _wait_for(lambda: _mission_started(out), 120, 'the mission to start')
        inj = subprocess.Popen([sys.executable, '-c', INJECTOR], env=ros_env, cwd=REPO,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if inj is not None:
            inj.kill()
            inj.wait()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 6, stderr  # ExitCode.FOREIGN_PUBLISHER
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr  # one line, nothing else on stderr
    line = lines[0]
    assert line.startswith('run_fleet: foreign publisher on /uuv_1/wrench: '), line
    assert f'pid {inj.pid} ' in line and 'this machine' in line and 'gid 01.0f.' in line
    assert '/injector' in line and 'marked suspect' in line
    assert line.endswith('stop the other process, or choose another ROS_DOMAIN_ID')
    run_id = json.loads((out / 'scenario.json').read_text())['run']['id']
    assert f'run {run_id} aborted' in line
    meta = custom_data(out)  # the bag is closed (metadata.yaml) and says what happened
    assert meta['run_id'] == run_id and 'foreign publisher on /uuv_1/wrench' in meta['suspect']
    assert f'pid {inj.pid} ' in meta['suspect']
    plant = json.loads((out / 'reports' / 'plant.json').read_text())
    assert plant['samples'] < 12001  # aborted, not run to its end
    assert read_bag(out).data[names.vehicle_topic(1, names.ODOM)]  # readable up to the abort


IMPOSTOR = r"""
import os, time
import rclpy
rclpy.init()
node = rclpy.create_node("plant")  # a second /plant: no fleet topic, another enclave ('/')
print("pid", os.getpid(), flush=True)
end = time.monotonic() + 120
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
"""


def test_a_second_plant_of_another_run_is_a_foreign_participant(tmp_path, ros_env):
    """A node named /plant outside this run's enclave, there before the run: exit 6, named."""
    imp = subprocess.Popen([sys.executable, '-c', IMPOSTOR], env=ros_env, cwd=REPO,
                           stdout=subprocess.PIPE, text=True)
    try:
        assert imp.stdout.readline().startswith('pid')
        # 60 s simulated: longer than node names take to be discovered (up to 4.5 s).
        proc = run(run_fleet_cmd('--duration', '60', '--compose', '--out', str(tmp_path / 'b')),
                   ros_env)
    finally:
        imp.kill()
        imp.wait()
    assert proc.returncode == 6, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("run_fleet: foreign participant /plant in the fleet's graph: "
                               '/plant (gid 01.0f.'), lines[0]
    assert f'pid {imp.pid} ' in lines[0] and 'enclave /' in lines[0]
    # Seen during the hand-shake (names known in time), the run is refused before its first
    # sample, the bag (if the recorder got that far) marked; seen later, aborted.
    if 'refused before its first sample' in lines[0]:  # the recorder may not have got far
        assert any(v in lines[0] for v in (
            'no bag written (the recorder had not started it)',
            'not marked (no metadata.yaml: the recorder did not close it)',
            'marked suspect (custom_data.suspect in metadata.yaml)'))
    else:
        assert 'aborted at t = ' in lines[0]
    if 'marked suspect' in lines[0]:
        assert 'foreign participant /plant' in custom_data(tmp_path / 'b')['suspect']


def test_a_domain_held_by_a_run_of_this_machine_is_refused_at_once(tmp_path, monkeypatch):
    locks = tmp_path / 'locks'
    monkeypatch.setattr(rosenv, 'LOCK_DIR', locks)
    domain = 150 + os.getpid() % 50
    claim = rosenv.claim_domain('run_fleet --out /somewhere/first', domain)
    try:
        env = dict(env_with_domain(domain, production=True), UUV_DOMAIN_LOCK_DIR=str(locks))
        t0 = time.monotonic()
        proc = run(run_fleet_cmd('--duration', '1', '--out', str(tmp_path / 'second')), env)
        took = time.monotonic() - t0
    finally:
        claim.release()
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'run_fleet: ROS_DOMAIN_ID={domain} is in use by another run on '
                               f'this machine (pid {os.getpid()}, run_fleet --out '
                               '/somewhere/first, since ')
    assert not (tmp_path / 'second').exists()
    assert took < 10  # at once: nothing was started


def test_two_runs_in_one_user_set_domain_never_both_succeed_with_mixed_data(
        tmp_path, worker_domain, shared_run):
    """
    Two launchers in one domain with lock folders of their own: the lock cannot see the other.

    Each is to the other what a run on another machine is. Whatever the timing, they may not
    both end with status 0; a run that does end with 0 has the bag of the same mission run
    alone, and one that does not ends with status 6, one line, and a bag marked suspect.
    The run alone is the session's run of conftest.SEPARATE_RUN (test_modes.py reads it too).
    """
    args = list(SEPARATE_RUN)
    proc, alone = shared_run(*SEPARATE_RUN)
    assert proc.returncode == 0, proc.stderr
    expected = _sequences(alone)
    procs = []
    for k in range(2):
        env = dict(env_with_domain(worker_domain, production=True),
                   UUV_DOMAIN_LOCK_DIR=str(tmp_path / f'l{k}'))
        procs.append(subprocess.Popen(run_fleet_cmd(*args, '--out', str(tmp_path / f'r{k}')),
                                      env=env, cwd=REPO, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True))
    results = [(p.communicate(timeout=240), p.returncode) for p in procs]
    codes = [code for _, code in results]
    print(f'two runs in one domain, no shared lock: exit statuses {codes}')
    assert codes != [0, 0], results
    for k, ((_, stderr), code) in enumerate(results):
        out = tmp_path / f'r{k}'
        if code == 0:
            assert _sequences(out) == expected
            continue
        assert code == 6, stderr
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and 'foreign' in lines[0], stderr
        if (out / 'metadata.yaml').is_file():
            assert 'suspect' in custom_data(out)


def test_ten_concurrent_runs_in_picked_domains_each_give_the_bag_of_the_run_alone(tmp_path):
    """Ten lockstep runs at once, ROS_DOMAIN_ID unset: each claims a free domain of its own."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    args = ['--duration', '0.5', '--compose', '--quiet']
    alone = tmp_path / 'alone'
    proc = run(run_fleet_cmd(*args, '--out', str(alone)), env)
    assert proc.returncode == 0, proc.stderr
    expected = _sequences(alone)
    assert len(expected[names.vehicle_topic(3, names.ODOM)]) == 51
    # No parameter was set: /parameter_events has nothing to record (the declarations at start
    # are dropped), so a run's bag that held one would differ from this one.
    assert '/parameter_events' not in expected
    t0 = time.monotonic()
    procs = [subprocess.Popen(run_fleet_cmd(*args, '--out', str(tmp_path / f'r{k}')), env=env,
                              cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for k in range(10)]
    results = [(p.communicate(timeout=300), p.returncode) for p in procs]
    took = time.monotonic() - t0
    assert [code for _, code in results] == [0] * 10, [r for r in results if r[1]]
    ids = set()
    for k in range(10):
        out = tmp_path / f'r{k}'
        assert _sequences(out) == expected, f'run {k} differs from the run alone'
        ids.add(custom_data(out)['run_id'])
        log = (out / 'logs' / 'plant.log').read_text()
        assert 'foreign' not in log
    assert len(ids) == 10  # ten runs, ten identifiers
    print(f'ten concurrent runs: {took:.1f} s wall')
