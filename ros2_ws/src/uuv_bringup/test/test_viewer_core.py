"""
The live view's logic without ROS (viewer.viewer_core), and the layout file shipped in docs.

No graph: messages are serialized with rosbags' CDR codec and the project's own
(uuv_msgs_py.cdr), fed to the pure classes, and what comes out is checked against the
offline analysis (the same slots and position errors) and against the bag writer (the same
ros2msg schemas). The graph tests of ``run_fleet.py --view`` are in test_viewer.py.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys

from conftest import REPO
from mcap.reader import make_reader
import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores
from uuv_bringup.record import bag_io
from uuv_bringup.viewer import viewer_client
from uuv_bringup.viewer import viewer_core as vc
from uuv_ft_controller.scenario import load_scenario
from uuv_msgs_py import cdr, names
from uuv_msgs_py.reference import reference_for

TS = get_typestore(Stores.ROS2_JAZZY)
PAPER = REPO / 'scenarios' / 'paper.yaml'
LAYOUT = REPO / 'docs' / 'foxglove-layout.json'


def _ser(msgtype: str, **fields) -> bytes:
    return bytes(TS.serialize_cdr(TS.types[msgtype](**fields), msgtype))


def _time(t: float):
    sec = int(t // 1)
    return TS.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _header(t: float = 0.0):
    return TS.types['std_msgs/msg/Header'](stamp=_time(t), frame_id='world')


def _pose(x: float, y: float, psi: float):
    T = TS.types
    qx, qy, qz, qw = cdr.yaw_to_quaternion(psi)
    return T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
                                       orientation=T['geometry_msgs/msg/Quaternion'](
                                           x=qx, y=qy, z=qz, w=qw))


def _path(times, poses) -> bytes:
    ps = [TS.types['geometry_msgs/msg/PoseStamped'](header=_header(t), pose=_pose(*p))
          for t, p in zip(times, poses)]
    return _ser('nav_msgs/msg/Path', header=_header(), poses=ps)


def _formation(offsets) -> bytes:
    return _ser('geometry_msgs/msg/PoseArray', header=_header(),
                poses=[_pose(*o) for o in offsets])


def _config(sc) -> bytes:
    return _ser('std_msgs/msg/String', data=json.dumps(sc.to_dict()))


def _odom(i: int, t: float, eta) -> bytes:
    return cdr.odometry_cdr(cdr.odometry_cdr_prefix(i), t, eta, (0.0, 0.0, 0.0))


@pytest.fixture(scope='module')
def paper():
    return load_scenario(PAPER)


# --------------------------------------------------------------------------- channels


def test_with_the_truth_the_scene_is_drawn_from_pose_gt_which_the_recorder_records():
    specs = {s.topic: s for s in vc.channels(2, truth=True)}
    assert '/uuv_1/pose_gt' in specs and '/uuv_1/odom' not in specs
    assert specs['/viewer/scene'].needs == specs['/viewer/position_error'].needs == {
        '/uuv_1/pose_gt', '/uuv_2/pose_gt', '/reference/path', '/reference/formation',
        '/mission/config'}
    recorded = dict(names.recorded_topics(2, ground_truth=True, sensors=True))
    assert all(recorded[t] == s.ros_type for t, s in specs.items() if s.ros_type)


def test_channels_forward_the_fleet_topics_and_add_the_derived_ones():
    specs = {s.topic: s for s in vc.channels(2)}
    forwarded = {t: s.ros_type for t, s in specs.items() if s.ros_type}
    assert forwarded == {
        '/reference/path': 'nav_msgs/msg/Path',
        '/reference/formation': 'geometry_msgs/msg/PoseArray',
        '/mission/config': 'std_msgs/msg/String',
        '/uuv_1/odom': 'nav_msgs/msg/Odometry', '/uuv_2/odom': 'nav_msgs/msg/Odometry',
        '/uuv_1/wrench': 'geometry_msgs/msg/WrenchStamped',
        '/uuv_2/wrench': 'geometry_msgs/msg/WrenchStamped',
        '/uuv_1/trigger': 'diagnostic_msgs/msg/DiagnosticArray',
        '/uuv_2/trigger': 'diagnostic_msgs/msg/DiagnosticArray',
    }
    # The recorder records each of them with the same type.
    recorded = dict(names.recorded_topics(2))
    assert all(recorded[t] == typ for t, typ in forwarded.items())
    assert {t for t, s in specs.items() if s.latched} == set(names.LATCHED_TOPICS)
    assert specs['/viewer/scene'].needs == {
        '/uuv_1/odom', '/uuv_2/odom', '/reference/path', '/reference/formation',
        '/mission/config'}
    assert specs['/viewer/uuv_2/trigger'].needs == {'/uuv_2/trigger'}
    assert specs['/uuv_1/wrench'].needs == {'/uuv_1/wrench'}
    with pytest.raises(ValueError):
        vc.channels(0)


def test_schemas_are_the_ones_the_bag_writer_stores(tmp_path):
    w = bag_io.BagWriter(tmp_path / 'bag')
    types = sorted({s.ros_type for s in vc.channels(1) if s.ros_type})
    for k, typ in enumerate(types):
        w.add_connection(f'/t{k}', typ)
    w.close()
    (mcap,) = (tmp_path / 'bag').glob('*.mcap')
    with open(mcap, 'rb') as f:
        schemas = {s.name: s for s in make_reader(f).get_summary().schemas.values()}
    for typ in types:
        assert schemas[typ].encoding == 'ros2msg'
        assert schemas[typ].data.decode() == vc.ros2msg_schema(typ)
    assert vc.ros2msg_schema('nav_msgs/msg/Odometry').startswith(
        'std_msgs/Header header\nstring child_frame_id\n')
    assert 'MSG: geometry_msgs/PoseWithCovariance' in vc.ros2msg_schema('nav_msgs/msg/Odometry')


# --------------------------------------------------------------------------- demand


def test_demand_subscribes_only_what_the_clients_watch_and_drops_it_after_them():
    d = vc.Demand(vc.channels(2))
    assert d.wanted() == set() and d.subscribed() == set()
    d.subscribe(1, '/uuv_1/odom')
    assert d.wanted() == {'/uuv_1/odom'}
    d.subscribe(2, '/uuv_1/odom')
    d.subscribe(2, '/viewer/uuv_2/trigger')
    assert d.wanted() == {'/uuv_1/odom', '/uuv_2/trigger'}
    d.unsubscribe(1, '/uuv_1/odom')  # client 2 still watches it
    assert d.wanted() == {'/uuv_1/odom', '/uuv_2/trigger'}
    d.unsubscribe(2, '/uuv_1/odom')
    d.unsubscribe(2, '/viewer/uuv_2/trigger')
    assert d.wanted() == set()
    d.subscribe(3, '/viewer/scene')
    assert d.wanted() == {'/uuv_1/odom', '/uuv_2/odom', '/reference/path',
                          '/reference/formation', '/mission/config'}
    changes = d.changes
    d.subscribe(3, '/not/advertised')  # ignored, changes nothing
    d.unsubscribe(3, '/not/advertised')
    assert d.changes == changes


def test_demand_asks_to_send_a_latched_topic_again_to_each_new_subscriber():
    d = vc.Demand(vc.channels(1))
    d.subscribe(1, '/reference/path')
    d.subscribe(1, '/uuv_1/odom')  # a stream: never resent
    assert d.take_resends() == {'/reference/path'}
    assert d.take_resends() == set()
    d.subscribe(2, '/reference/path')
    d.subscribe(2, '/mission/config')
    assert d.take_resends() == {'/reference/path', '/mission/config'}


# --------------------------------------------------------------------------- throttle


def test_throttle_passes_at_most_rate_per_second_and_keeps_the_latest():
    th = vc.Throttle(10.0)
    sent = []
    # 1000 messages over 2 s on one key (a 500 Hz stream), due() polled every 10 ms.
    for k in range(1000):
        now = k * 0.002
        if th.offer('/a', k, now) is not None:
            sent.append((now, k))
        if k % 5 == 0:
            sent += [(now, item) for _, item in th.due(now)]
    sent += [(2.1, item) for _, item in th.due(2.1)]
    times = [t for t, _ in sent]
    assert 19 <= len(sent) <= 22  # 10 Hz over 2 s, plus the last one held back
    assert all(b - a >= 0.1 - 1e-9 for a, b in zip(times, times[1:]))
    assert sent[0][1] == 0 and sent[-1][1] == 999  # the first at once, the latest at the end
    assert th.due(5.0) == []  # nothing left


def test_throttle_keys_are_independent_and_forget_drops_the_pending_item():
    th = vc.Throttle(2.0)
    assert th.offer('/a', 'a0', 0.0) == 'a0'
    assert th.offer('/b', 'b0', 0.1) == 'b0'  # another key is not held by /a
    assert th.offer('/a', 'a1', 0.2) is None
    assert th.offer('/a', 'a2', 0.3) is None
    assert th.due(0.4) == []  # /a's period (0.5 s) has not passed
    assert th.due(0.5) == [('/a', 'a2')]  # the latest, not a1
    assert th.offer('/a', 'a3', 0.6) is None
    th.forget('/a')
    assert th.due(2.0) == []
    with pytest.raises(ValueError):
        vc.Throttle(0.0)


# --------------------------------------------------------------------------- the fleet's state


def test_slots_and_position_errors_are_the_analysis_ones(paper):
    """Reference + offset and |(x, y) - slot| as analyze_bag computes them (analysis.py)."""
    view = vc.FleetView(3)
    view.config(_config(paper))
    view.formation(_formation(paper.offsets()))
    ref = reference_for(paper)
    rng = np.random.default_rng(1)
    for t in (0.0, 3.37, 80.0, 154.0):
        etas = rng.normal(scale=20.0, size=(3, 3))
        for i in range(1, 4):
            view.odometry(i, _odom(i, t, etas[i - 1]))
        got = view.position_errors()
        eta_d = ref.evaluate(np.array([t]))[0][0] + paper.offsets()
        want = np.linalg.norm(etas[:, :2] - eta_d[:, :2], axis=1)
        assert got['t_s'] == pytest.approx(t)
        assert [got[f'uuv_{i}'] for i in (1, 2, 3)] == pytest.approx(want, abs=1e-9)
        for i in (1, 2, 3):
            assert view.slot(i, t)[:2] == pytest.approx(eta_d[i - 1, :2], abs=1e-9)
    assert view.bad_messages == 0


def test_without_the_config_the_reference_is_the_path_topic(paper):
    ref = reference_for(paper)
    times = np.arange(0.0, 20.0, 0.1)
    poses = ref.evaluate(times)[0]
    view = vc.FleetView(1)
    assert view.position_errors() is None  # nothing known yet
    view.odometry(1, _odom(1, 5.05, (1.0, 2.0, 0.0)))
    assert view.position_errors() is None  # no reference, no offsets
    view.path(_path(times, poses))
    view.formation(_formation([(0.0, 5.0, 0.0)]))
    slot = view.slot(1, 5.05)
    want = ref.evaluate(np.array([5.05]))[0][0] + (0.0, 5.0, 0.0)
    assert slot[:2] == pytest.approx(want[:2], abs=1e-3)  # Hermite on the 0.1 s grid


def test_unreadable_messages_are_counted_and_change_nothing(paper):
    view = vc.FleetView(2)
    view.config(_config(paper))
    for bad in (b'', b'\x00\x01\x00\x00\x05', b'\x01\x00\x00\x00' + bytes(200)):
        assert view.odometry(1, bad) is None
        view.path(bad)
        view.formation(bad)
        view.config(bad)
    view.config(_ser('std_msgs/msg/String', data='{"vehicles": "three"}'))
    assert view.bad_messages == 13
    assert view.vehicles[0].eta is None and view.path_points == []
    assert view.slot(1, 1.0) is not None  # the good config still holds


def test_trail_keeps_one_point_per_spacing_and_is_bounded():
    view = vc.FleetView(1)
    dt = 0.01
    n = int(2 * vc.TRAIL_POINTS * vc.TRAIL_SPACING_S / dt)
    for k in range(n):
        view.odometry(1, _odom(1, k * dt, (k * dt, 0.0, 0.0)))
    trail = view.vehicles[0].trail
    assert len(trail) == vc.TRAIL_POINTS
    xs = [x for x, _ in trail]
    assert np.diff(xs) == pytest.approx(vc.TRAIL_SPACING_S, abs=dt + 1e-9)
    assert xs[-1] == pytest.approx((n - 1) * dt, abs=vc.TRAIL_SPACING_S)
    view.odometry(1, _odom(1, 0.0, (0.0, 0.0, 0.0)))  # time went back: a new run
    assert view.vehicles[0].trail == [(0.0, 0.0)]
    view.clear_trails()
    assert view.vehicles[0].trail == []


def test_scene_holds_the_path_each_vehicle_its_trail_and_its_slot(paper):
    ref = reference_for(paper)
    times = np.arange(0.0, 154.3, 0.1)
    view = vc.FleetView(3)
    view.path(_path(times, ref.evaluate(times)[0]))
    view.config(_config(paper))
    view.formation(_formation(paper.offsets()))
    for k in range(200):
        for i in (1, 2):  # uuv_3 never reports
            view.odometry(i, _odom(i, k * 0.01, (k * 0.01, float(i), 0.3)))
    scene = view.scene()
    ents = {e['id']: e for e in scene['entities']}
    assert set(ents) == {'path', 'uuv_1', 'uuv_1/trail', 'uuv_1/slot', 'uuv_2', 'uuv_2/trail',
                         'uuv_2/slot'}
    assert all(e['frame_id'] == 'world' for e in ents.values())
    path_pts = ents['path']['lines'][0]['points']
    assert len(path_pts) <= vc.PATH_POINTS + 1
    assert (path_pts[-1]['x'], path_pts[-1]['y']) == pytest.approx(
        tuple(ref.evaluate(np.array([times[-1]]))[0][0][:2]))
    arrow = ents['uuv_2']['arrows'][0]
    assert arrow['pose']['position']['x'] == pytest.approx(1.99)
    assert arrow['pose']['position']['y'] == pytest.approx(2.0)
    assert arrow['pose']['orientation']['z'] == pytest.approx(np.sin(0.15))
    assert ents['uuv_2']['texts'][0]['text'] == 'uuv_2'
    assert ents['uuv_1']['timestamp'] == {'sec': 1, 'nsec': 990000000}
    slot = ents['uuv_1/slot']['spheres'][0]['pose']['position']
    assert (slot['x'], slot['y']) == pytest.approx(view.slot(1, 1.99)[:2])
    assert len(ents['uuv_1/trail']['lines'][0]['points']) == 4  # t = 0, 0.5, 1.0, 1.5
    msg = vc.scene_update(scene)  # the SDK's message: it serializes
    assert type(msg).__name__ == 'SceneUpdate' and len(msg.encode()) > 1000


def test_trigger_record_turns_the_values_into_numbers():
    values = dict(zip(cdr.TRIGGER_KEYS, ('52', '10.050000', '3.588', '1', '0.12', 'inf',
                                         'chi>=L')))
    rec = vc.trigger_record(values)
    assert rec == {'event_index': 52, 't_s': 10.05, 'chi': 3.588, 'threshold_L': 1.0,
                   'inter_event_s': 0.12, 'e0_norm': None, 'cause': 'chi>=L'}
    assert json.loads(vc.json_bytes(rec)) == rec
    assert json.loads(vc.json_bytes({'t_s': 1.0, 'uuv_1': float('nan')})) == {
        't_s': 1.0, 'uuv_1': None}


# --------------------------------------------------------------------------- options


def test_port_number_and_bind_check():
    assert vc.port_number('0') == 0 and vc.port_number('8765') == 8765
    for bad in ('70000', '-1', 'abc', '1.5'):
        with pytest.raises(argparse.ArgumentTypeError):
            vc.port_number(bad)
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ValueError, match=f'--view {port} on 127.0.0.1: cannot listen'):
            vc.check_bind('127.0.0.1', port)
    vc.check_bind('127.0.0.1', 0)
    with pytest.raises(ValueError, match="--view-host 'no.such.host.invalid': unknown host"):
        vc.check_bind('no.such.host.invalid', 0)
    assert vc.view_url('127.0.0.1', 8765) == 'ws://127.0.0.1:8765'
    assert vc.view_url('0.0.0.0', 1) == f'ws://{socket.gethostname()}:1'
    assert vc.view_url('::1', 2) == 'ws://[::1]:2'


def test_the_pure_modules_import_without_ros():
    code = (
        'import importlib.abc, sys\n'
        'class B(importlib.abc.MetaPathFinder):\n'
        '    def find_spec(self, name, path, target=None):\n'
        "        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'nav_msgs', "
        "'std_msgs', 'geometry_msgs', 'diagnostic_msgs'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        'sys.meta_path.insert(0, B())\n'
        'import uuv_bringup.viewer.viewer_core, uuv_bringup.viewer.viewer_client\n'
        "print('ok')\n")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.stdout.strip() == 'ok', proc.stderr[-2000:]


# --------------------------------------------------------------------------- the protocol


def test_sdk_server_speaks_foxglove_sdk_v1_and_refuses_the_old_name_alone():
    """
    What README says about clients: the SDK (0.30.3) accepts ``foxglove.sdk.v1`` only.

    A client offering only ``foxglove.websocket.v1`` (older Lichtblick releases) is refused
    at the handshake; one offering both, as viewer_client and recent Lichtblick do, gets
    ``foxglove.sdk.v1``.
    """
    import asyncio
    import foxglove
    from tornado.httpclient import HTTPClientError
    from tornado.websocket import websocket_connect

    srv = foxglove.start_server(host='127.0.0.1', port=0, context=foxglove.Context())
    url = f'ws://127.0.0.1:{srv.port}'

    async def offer(protocols):
        conn = await websocket_connect(url, subprotocols=protocols)
        chosen = conn.selected_subprotocol
        first = await conn.read_message()
        conn.close()
        return chosen, json.loads(first)['op']

    try:
        with pytest.raises(HTTPClientError, match='400'):
            asyncio.run(offer(['foxglove.websocket.v1']))
        assert asyncio.run(offer(list(viewer_client.SUBPROTOCOLS))) == (
            'foxglove.sdk.v1', 'serverInfo')
    finally:
        srv.stop()


def test_parse_frame():
    import struct

    data = struct.pack('<BIQ', 1, 7, 123456789) + b'payload'
    assert viewer_client.parse_frame(data) == (1, 7, 123456789, b'payload')
    assert viewer_client.parse_frame(struct.pack('<BQ', 2, 42)) == (2, 0, 42, b'')


# --------------------------------------------------------------------------- the layout file


def test_layout_shows_the_scene_the_errors_and_the_triggers_of_advertised_topics():
    layout = json.loads(LAYOUT.read_text())
    kinds = sorted(pid.split('!')[0] for pid in layout['configById'])
    assert kinds == ['3D', 'Plot', 'Plot']
    topics = vc.layout_topics(layout)
    assert '/viewer/scene' in topics and '/viewer/position_error' in topics
    assert {f'/viewer/uuv_{i}/trigger' for i in (1, 2, 3)} <= topics
    advertised = {s.topic for s in vc.channels(3)}  # the paper's fleet
    assert topics <= advertised, topics - advertised
    # Every panel of configById is placed in the layout tree, and only those.
    placed = []

    def walk(node):
        if isinstance(node, str):
            placed.append(node)
        else:
            walk(node['first'])
            walk(node['second'])

    walk(layout['layout'])
    assert sorted(placed) == sorted(layout['configById'])
    # The plotted fields exist in what the viewer sends.
    for pid, cfg in layout['configById'].items():
        for series in cfg.get('paths', []):
            topic, _, field = series['value'].partition('.')
            if topic == vc.ERROR_TOPIC:
                assert field in vc.error_schema(3)['properties']
            else:
                assert field in vc.TRIGGER_SCHEMA['properties']


def test_layout_topic_check_can_fail():
    bad = {'configById': {'Plot!x': {'paths': [{'value': '/uuv_1/odom_typo.pose.pose.x'}]},
                          '3D!y': {'topics': {'/viewer/scene': {}}}}}
    assert vc.layout_topics(bad) == {'/uuv_1/odom_typo', '/viewer/scene'}
    assert not vc.layout_topics(bad) <= {s.topic for s in vc.channels(3)}
    with pytest.raises(ValueError):
        vc.layout_topics({'configById': {'Plot!z': {'paths': [{'value': 'no slash'}]}}})
