"""
A publisher that loses its DDS liveliness and comes back is the same publisher (issue 21).

The publisher runs in a process of its own with a deliberately short lease (the project's
profile, ``UUV_DDS_LEASE_S=2``), is paused (SIGSTOP) past it, so Fast DDS drops and matches it
again (``total_count`` 2), and the backstop, which knows publishers by GID, says nothing.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from uuv_node_runtime import dds_profile, runguard

PUBLISHER = """
import sys, time
from uuv_node_runtime import dds_profile
dds_profile.apply()
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('talker')
pub = node.create_publisher(String, '/uuv_1/trigger', 10)
print('up', flush=True)
while True:
    pub.publish(String(data='x'))
    time.sleep(0.1)
"""


def test_the_profile_sets_the_lease(tmp_path):
    env = {dds_profile.LEASE_ENV: '2'}
    path = dds_profile.apply(env)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == path
    text = open(path).read()
    assert '<leaseDuration><sec>2</sec>' in text and 'is_default_profile="true"' in text
    assert dds_profile.apply({'FASTRTPS_DEFAULT_PROFILES_FILE': 'mine.xml'}) is None
    assert dds_profile.apply({'FASTDDS_DEFAULT_PROFILES_FILE': 'mine.xml'}) is None
    with pytest.raises(ValueError, match=dds_profile.LEASE_ENV):
        dds_profile.apply({dds_profile.LEASE_ENV: 'nan'})
    assert dds_profile.lease_for(60.0, 5.0) > 60.0


def test_the_shared_memory_segment_setting(tmp_path):
    path = dds_profile.apply({dds_profile.LEASE_ENV: '2', dds_profile.SHM_ENV: '8'})
    text = Path(path).read_text()
    assert '<segment_size>8388608</segment_size>' in text
    assert '<useBuiltinTransports>false</useBuiltinTransports>' in text and 'UDPv4' in text
    assert 'segment_size' not in Path(dds_profile.apply({dds_profile.LEASE_ENV: '2'})).read_text()
    with pytest.raises(ValueError, match=dds_profile.SHM_ENV):
        dds_profile.apply({dds_profile.SHM_ENV: '0.1'})


def test_a_rematched_publisher_is_not_a_second_one(worker_domain, monkeypatch):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    monkeypatch.setenv('ROS_DOMAIN_ID', str(worker_domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env = dict(os.environ, **{dds_profile.LEASE_ENV: '2'})
    for k in dds_profile.PROFILE_ENVS:
        env.pop(k, None)
    proc = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=env,
                            stdout=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        assert proc.stdout.readline().strip() == 'up'
        node = rclpy.create_node('watcher', context=context)
        guard = runguard.StreamGuard(node)
        events = []
        take = guard._on_matched
        guard._on_matched = lambda t, info: (events.append(
            (info.total_count, info.current_count)), take(t, info))
        got = []
        node.create_subscription(String, '/uuv_1/trigger', got.append, 10,
                                 event_callbacks=guard.callbacks('/uuv_1/trigger'))
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)

        def spin_until(pred, timeout=20.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end and not pred():
                ex.spin_once(timeout_sec=0.05)
            return pred()

        assert spin_until(lambda: got and guard.matched['/uuv_1/trigger'] == 1)
        proc.send_signal(signal.SIGSTOP)
        try:  # past the 2 s lease: dropped well before Fast DDS's default 20 s lease would
            assert spin_until(lambda: node.count_publishers('/uuv_1/trigger') == 0, timeout=8.0)
        finally:
            proc.send_signal(signal.SIGCONT)
        n = len(got)
        assert spin_until(lambda: len(got) > n + 5)  # matched again, samples flowing
        assert max(total for total, _ in events) >= 2  # DDS counts the re-match as a second
        assert guard.check(force=True) is None
        assert guard.matched['/uuv_1/trigger'] == 1 and len(guard.gids['/uuv_1/trigger']) == 1
        ex.shutdown()
        node.destroy_node()
    finally:
        proc.kill()
        proc.wait()
        rclpy.shutdown(context=context)
