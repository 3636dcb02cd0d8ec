"""
``run_fleet.py --view``: the live view through the real graph, watched by a WebSocket client.

The client (uuv_bringup.viewer.viewer_client) speaks the Foxglove WebSocket protocol as Foxglove
and
Lichtblick do; it connects during a mission, subscribes, and decodes what it gets (the CDR
payloads with rclpy's own deserializer). A run with no client checks that the viewer then holds
no subscription at all and listens on loopback only. The options' bad values are refused before
anything starts. The benchmark's viewer section runs in its quick form.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import threading
import time

from conftest import domain_for, env_with_domain, REPO, run, run_fleet_cmd
import pytest
from uuv_bringup.viewer import viewer_client
from uuv_bringup.viewer import viewer_core
from uuv_msgs_py import cdr

URL = re.compile(r'run_fleet: live view at (ws://\S+) ')
WATCHED = ('/uuv_1/odom', '/uuv_1/trigger', '/reference/path', '/viewer/scene',
           '/viewer/position_error', '/viewer/uuv_1/trigger')


def _start(args, env, out):
    return subprocess.Popen(run_fleet_cmd(*args, '--out', str(out)), env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _url(proc, lines: list[str], timeout_s: float = 120.0) -> str:
    """Read the launcher's stdout until the live view's URL (lines kept); the URL."""
    found: dict[str, str] = {}

    def read():
        for line in proc.stdout:
            lines.append(line)
            m = URL.search(line)
            if m and 'url' not in found:
                found['url'] = m.group(1)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while 'url' not in found:
        assert proc.poll() is None or 'url' in found, ''.join(lines) + proc.stderr.read()
        assert time.monotonic() < deadline, 'no live view URL: ' + ''.join(lines)
        time.sleep(0.05)
    return found['url']


def _listening(port: int) -> list[str]:
    """Return the local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    out = []
    for table in ('/proc/net/tcp', '/proc/net/tcp6'):
        try:
            rows = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, hport = local.split(':')
            if state == '0A' and int(hport, 16) == port:
                out.append(addr)
    return out


def _report(out, name='viewer') -> dict:
    return json.loads((out / 'reports' / f'{name}.json').read_text())


def test_a_client_subscribes_odometry_during_a_mission_and_decodes_it(tmp_path):
    """The paper's fleet, lockstep; the client watches 3 s of a 60 s mission, then leaves."""
    from nav_msgs.msg import Odometry, Path
    from rclpy.serialization import deserialize_message

    out = tmp_path / 'run'
    rate = 10.0
    proc = _start(['--view', '0', '--view-host', 'localhost', '--view-rate', f'{rate:g}',
                   '--duration', '60', '--no-record', '--quiet'],
                  env_with_domain(domain_for(1501)), out)
    lines: list[str] = []
    try:
        url = _url(proc, lines)
        assert url.startswith('ws://localhost:')  # --view-host, and --quiet still says it
        s = viewer_client.watch(url, WATCHED, seconds=3.0, timeout_s=120.0,
                                start_topic='/uuv_1/odom')
        time.sleep(1.0)
        assert proc.poll() is None, 'the mission ended before the client left: lengthen it'
        code = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    stderr = proc.stderr.read()
    assert code == 0, ''.join(lines) + stderr
    assert s.subprotocol == 'foxglove.sdk.v1'
    assert s.server_info['capabilities'] == ['time']
    # Every channel the shipped layout uses is advertised by the running viewer.
    layout = json.loads((REPO / 'docs' / 'foxglove-layout.json').read_text())
    assert viewer_core.layout_topics(layout) <= set(s.channels)
    ch = s.channels['/uuv_1/odom']
    assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName']) == (
        'cdr', 'ros2msg', 'nav_msgs/msg/Odometry')
    assert ch['schema'] == viewer_core.ros2msg_schema('nav_msgs/msg/Odometry')
    odom = s.on('/uuv_1/odom')
    assert len(odom) >= 10, len(odom)
    stamps = []
    for m in odom:
        msg = deserialize_message(m.payload, Odometry)  # CDR -> nav_msgs/Odometry
        assert msg.header.frame_id == 'world' and msg.child_frame_id == 'uuv_1/base_link'
        t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert m.log_time_ns == t_ns  # the message's own stamp is its log time
        p = msg.pose.pose
        assert abs(p.position.x) < 200 and abs(p.position.y) < 200 and p.position.z == 0.0
        stamps.append(t_ns)
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    # Throttled: at most `rate` per wall second (the plant publishes 100 per simulated second,
    # several hundred per wall second in lockstep), the window from the first to the last.
    span = odom[-1].wall_s - odom[0].wall_s
    assert (len(odom) - 1) / span <= 1.25 * rate, (len(odom), span)
    # The latched path reached the client although the stream had started long before.
    (path,) = s.on('/reference/path')
    poses = deserialize_message(path.payload, Path).poses
    assert len(poses) > 100 and poses[-1].header.stamp.sec >= 60  # the whole mission
    # The derived channels: numbers for the plots, a scene for the 3D panel, the clock.
    errors = [json.loads(m.payload) for m in s.on('/viewer/position_error')]
    vehicles = {'uuv_1', 'uuv_2', 'uuv_3'}
    assert errors and all({'t_s'} < set(e) <= {'t_s'} | vehicles for e in errors)
    assert set(errors[-1]) == {'t_s'} | vehicles  # every vehicle once its odometry is in
    assert all(0 <= e[v] < 100 for e in errors for v in vehicles if v in e)
    trig = [json.loads(m.payload) for m in s.on('/viewer/uuv_1/trigger')]
    assert trig and set(trig[0]) == set(cdr.TRIGGER_KEYS)
    assert [t['event_index'] for t in trig] == sorted(t['event_index'] for t in trig)
    assert s.on('/uuv_1/trigger') and s.on('/viewer/scene')
    assert s.channels['/viewer/scene']['schemaName'] == 'foxglove.SceneUpdate'
    assert s.times_ns and s.times_ns == sorted(s.times_ns)
    # What the viewer subscribed: only what the client needed, and nothing once it left.
    rep = _report(out)
    assert rep['received']['/uuv_1/odom'] >= len(odom)
    assert rep['received']['/uuv_3/odom'] > 0  # the scene needs every vehicle
    assert rep['received']['/uuv_2/trigger'] == rep['received']['/uuv_1/wrench'] == 0
    assert rep['max_subscriptions'] == 7  # 3 odom, path, formation, config, uuv_1's trigger
    assert rep['subscriptions_at_end'] == 0
    assert 2.5 < rep['subscribed_wall_s'] < 60.0
    assert rep['unreadable_messages'] == 0


def test_a_sensors_run_is_drawn_from_the_truth(tmp_path):
    """paper_sensors has no /uuv_i/odom (IMU, DVL, USBL instead): the view draws /uuv_i/pose_gt."""
    out = tmp_path / 'run'
    proc = _start(['--scenario', 'paper_sensors', '--view', '0', '--duration', '30',
                   '--no-record', '--quiet'], env_with_domain(domain_for(1503)), out)
    lines: list[str] = []
    try:
        s = viewer_client.watch(_url(proc, lines), ('/viewer/scene', '/viewer/position_error'),
                                seconds=2.0, timeout_s=120.0,
                                start_topic='/viewer/position_error')
        code = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert code == 0, ''.join(lines) + proc.stderr.read()
    assert '/uuv_1/odom' not in s.channels and '/uuv_1/pose_gt' in s.channels
    errors = [json.loads(m.payload) for m in s.on('/viewer/position_error')]
    assert s.on('/viewer/scene') and errors
    assert set(errors[-1]) == {'t_s', 'uuv_1', 'uuv_2', 'uuv_3'}
    assert all(0 <= e['uuv_1'] < 100 for e in errors if 'uuv_1' in e)
    rep = _report(out)
    assert rep['received']['/uuv_3/pose_gt'] > 0 and rep['unreadable_messages'] == 0


def test_without_a_client_the_viewer_subscribes_nothing_and_listens_on_loopback(tmp_path):
    out = tmp_path / 'run'
    proc = _start(['--view', '0', '--vehicles', '2', '--duration', '10', '--no-record'],
                  env_with_domain(domain_for(1502)), out)
    lines: list[str] = []
    try:
        url = _url(proc, lines)
        host, port = url[len('ws://'):].rsplit(':', 1)
        assert host == '127.0.0.1'
        addrs = _listening(int(port))
        assert addrs == ['0100007F'], addrs  # 127.0.0.1, and no other address
        code = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert code == 0, ''.join(lines) + proc.stderr.read()
    assert 'real-time factor' in ''.join(lines)
    rep = _report(out)
    assert rep['max_subscriptions'] == 0 and rep['subscribed_wall_s'] == 0
    assert sum(rep['received'].values()) == 0 and sum(rep['sent'].values()) == 0
    # Idle: its CPU time while serving is a small part of its wall time (measured: 0.03 s in
    # 5.8 s), nothing like a busy loop or a subscription (the plant takes a whole core).
    assert rep['serving_cpu_s'] < 0.05 * rep['serving_wall_s'] + 0.1, rep


@pytest.fixture
def busy_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        yield s.getsockname()[1]


@pytest.mark.parametrize(
    'args, text',
    [
        (['--view', '70000'], '--view: 70000: allowed a port 1..65535, or 0 for any free one'),
        (['--view', 'http'], "--view: 'http' is not a port number"),
        (['--view', '0', '--view-rate', '0'], '--view-rate: 0 is not a finite number > 0'),
        (['--view-host', '0.0.0.0'], '--view-host/--view-rate need --view'),
        (['--view-rate', '5'], '--view-host/--view-rate need --view'),
        (['--view', '0', '--view-host', 'no.such.host.invalid'],
         "--view-host 'no.such.host.invalid': unknown host"),
        (['--view', 'BUSY'], 'on 127.0.0.1: cannot listen (in use); allowed a free port'),
    ],
)
def test_bad_view_options_are_refused_before_anything_starts(args, text, busy_port, tmp_path):
    out = tmp_path / 'run'
    args = [str(busy_port) if a == 'BUSY' else a for a in args]
    proc = run(run_fleet_cmd(*args, '--out', str(out)), env_with_domain(domain_for(1503)),
               timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('run_fleet: ') and text in lines[0], lines
    assert not out.exists() and 'Traceback' not in proc.stderr


def test_viewer_node_refuses_a_port_it_cannot_bind(busy_port):
    proc = run([sys.executable, '-m', 'uuv_bringup.viewer.viewer_node', '--ros-args', '-p',
                f'port:={busy_port}'], env_with_domain(domain_for(1504)), timeout=60)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'viewer: cannot serve on 127.0.0.1:{busy_port} (Failed to bind')


def test_bench_viewer_section_quick(tmp_path):
    out = tmp_path / 'bench.json'
    proc = run([sys.executable, str(REPO / 'scripts' / 'bench.py'), '--quick', '--only', 'viewer',
                '--json', str(out)], env_with_domain(domain_for(1505)), timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert '9. Live view' in proc.stdout
    v = json.loads(out.read_text())['viewer']
    for key in ('without', 'view_no_client'):
        assert len(v[key]) == v['repeats'] == 1
        assert all(r['exit_status'] == 0 and r['real_time_factor'] > 0 for r in v[key])
    assert v['ratio_median'] == pytest.approx(
        v['median_rtf']['view_no_client'] / v['median_rtf']['without'])
    assert v['view_client']['exit_status'] == 0 and v['view_client']['messages'] > 0
    assert all(r['viewer_cpu_s'] >= 0 for r in v['view_no_client'] + [v['view_client']])
    assert 'viewer_cpu_s' not in v['without'][0]
    assert v['target'] == 0.95
