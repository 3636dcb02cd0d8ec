"""
Viewer node: serves the fleet live to Foxglove or Lichtblick (``run_fleet.py --view``).

A Foxglove WebSocket server (the ``foxglove-sdk`` package; subprotocol ``foxglove.sdk.v1``,
the renamed ``foxglove.websocket.v1``) on ``host``:``port``. It advertises the channels of
:func:`uuv_bringup.viewer.viewer_core.channels`: the fleet's odometry, wrench and trigger topics,
the path, the formation and the mission config as they are on the wire (``cdr`` payloads,
``ros2msg`` schemas, as foxglove_bridge serves them), and the derived scene, position errors
and trigger numbers. Every message goes out with its own header stamp (simulated time) as its
log time, and the server's clock (the ``time`` capability) is the latest stamp seen; the
node never reads its own clock, so it does not set use_sim_time.

Nobody connected, nothing subscribed: the node subscribes a fleet topic only while a client
subscribes a channel made from it (the server's subscribe / unsubscribe callbacks,
:class:`uuv_bringup.viewer.viewer_core.Demand`), and drops it when the last such client goes, so an
unwatched viewer costs the lockstep graph nothing. Stream subscriptions are best effort (the
viewer never holds the plant back with acknowledgements); the latched topics are reliable and
transient-local, and are sent again to each new subscriber. Each channel is throttled to
``rate_hz`` messages per wall second (:class:`uuv_bringup.viewer.viewer_core.Throttle`).

At start it prints a status line for the launcher: ``{"event": "viewer", "url": ...}``.
Parameters (read once, read-only): ``vehicles`` (>= 1), ``host``, ``port`` (0: any free
port), ``rate_hz`` (> 0), ``truth`` (the vehicles from /uuv_i/pose_gt), ``report`` (JSON
written at exit: messages received and sent per topic, the most fleet subscriptions held and
for how long, the wall and CPU seconds of the process since it started serving; '' = none).
A port that cannot be bound is one line, exit status 2.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
import time

from foxglove.websocket import ServerListener
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from uuv_bringup.viewer import viewer_core as core
from uuv_msgs_py import names, qos
from uuv_msgs_py.cdr import stamp_from_cdr
from uuv_node_runtime.lifecycle import declare_parameters, emit, Param, run_node

_INT64_MAX = 2**63 - 1

PARAMETERS = (
    Param('vehicles', 3, 'fleet size n: serves /uuv_1 .. /uuv_n', '>= 1', 1, _INT64_MAX),
    Param('host', core.DEFAULT_HOST, 'address the WebSocket server listens on',
          'a host name or address of this machine'),
    Param('port', core.DEFAULT_PORT, 'TCP port of the WebSocket server; 0: any free port',
          '0..65535', 0, 65535),
    Param('rate_hz', core.DEFAULT_RATE_HZ, 'messages per wall second on each channel, at most',
          '> 0 Hz', 0.0, math.inf, positive=True),
    Param('report', '', "JSON report written at exit; '' = none", "a file path or ''"),
    Param('truth', False,
          'draw the vehicles from /uuv_i/pose_gt (the truth) instead of /uuv_i/odom',
          'true or false'),
)
"""The viewer's ROS parameters (read-only, validated by rclpy and here)."""

_TIME_KEY = ':time'
"""The throttle's key of the server clock (the ``time`` capability's messages)."""

STREAM = QoSProfile(depth=qos.DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)
"""The viewer's stream subscriptions: best effort, matched by the fleet's reliable writers."""


def _ros_type(name: str):
    pkg, _, typ = name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[typ])
    return getattr(module, typ)


class _Listener(ServerListener):
    """The server's callbacks: they only note who wants what (the node acts in its loop)."""

    def __init__(self, demand: core.Demand) -> None:
        self.demand = demand

    def on_subscribe(self, client, channel) -> None:
        self.demand.subscribe(client.id, channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        self.demand.unsubscribe(client.id, channel.topic)


class ViewerNode(Node):
    def __init__(self) -> None:
        super().__init__('viewer', parameter_overrides=[Parameter('use_sim_time', value=False)])
        import foxglove
        from foxglove.channels import SceneUpdateChannel
        from foxglove.websocket import Capability

        v = declare_parameters(self, PARAMETERS)
        self.n = int(v['vehicles'])
        self.report_path = v['report']
        self.leaf = core.pose_leaf(bool(v['truth']))
        self.specs = core.channels(self.n, bool(v['truth']))
        self.demand = core.Demand(self.specs)
        self.throttle = core.Throttle(float(v['rate_hz']))
        self.view = core.FleetView(self.n)
        self.ctx = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name='uuv fleet', host=v['host'], port=int(v['port']), context=self.ctx,
                capabilities=[Capability.Time], server_listener=_Listener(self.demand))
        except RuntimeError as err:  # the SDK's FoxgloveError: bind or address lookup
            why = str(err).replace('FoxgloveError: ', '')
            raise ValueError(f'cannot serve on {v["host"]}:{v["port"]} ({why}); allowed a '
                             'free port of this machine, or port 0') from None
        self.url = core.view_url(v['host'], self.server.port)
        self.channels = {}
        for s in self.specs:
            if s.ros_type:
                schema = foxglove.Schema(name=s.ros_type, encoding='ros2msg',
                                         data=core.ros2msg_schema(s.ros_type).encode())
                self.channels[s.topic] = foxglove.Channel(
                    s.topic, schema=schema, message_encoding='cdr', context=self.ctx)
            elif s.topic == core.SCENE_TOPIC:
                self.channels[s.topic] = SceneUpdateChannel(s.topic, context=self.ctx)
            else:
                schema = (core.error_schema(self.n) if s.topic == core.ERROR_TOPIC
                          else core.TRIGGER_SCHEMA)
                self.channels[s.topic] = foxglove.Channel(s.topic, schema=schema,
                                                          context=self.ctx)
        self.types = {s.topic: s.ros_type for s in self.specs if s.ros_type}
        self.subs: dict[str, object] = {}
        self.changes_seen = 0
        self.latched: dict[str, tuple[bytes, int]] = {}  # topic -> (payload, log time)
        self.received = dict.fromkeys(self.types, 0)
        self.sent = {s.topic: 0 for s in self.specs}
        self.max_subscriptions = 0
        self.subscribed_s = 0.0
        self._since: float | None = None
        self._time_sent_ns = -1
        emit('viewer', url=self.url, port=self.server.port, host=v['host'])
        self._serving = (time.monotonic(), time.process_time())  # what serving costs, from here

    # ---- subscriptions follow the clients

    def reconcile(self) -> bool:
        """Subscribe what the clients need, drop what they no longer do; True if it changed."""
        if self.demand.changes == self.changes_seen:
            return False
        self.changes_seen = self.demand.changes
        wanted = self.demand.wanted()
        changed = False
        for topic in sorted(set(self.subs) - wanted):
            self.destroy_subscription(self.subs.pop(topic))
            changed = True
        if not any(t.endswith('/' + self.leaf) for t in self.subs):
            self.view.clear_trails()
        for topic in sorted(wanted - set(self.subs)):
            latched = topic in names.LATCHED_TOPICS
            self.subs[topic] = self.create_subscription(
                _ros_type(self.types[topic]), topic,
                lambda data, t=topic: self._on_message(t, data),
                qos.LATCHED if latched else STREAM, raw=True)
            changed = True
        now = time.monotonic()
        if self.subs and self._since is None:
            self._since = now
        elif not self.subs and self._since is not None:
            self.subscribed_s += now - self._since
            self._since = None
        self.max_subscriptions = max(self.max_subscriptions, len(self.subs))
        for topic in set(self.sent) - self.demand.subscribed():
            self.throttle.forget(topic)  # channels nobody watches: nothing pending for them
        return changed

    # ---- messages

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1
        typ = self.types[topic]
        try:
            t_ns = stamp_from_cdr(data, typ)
        except core.UNREADABLE:  # a malformed message: forwarded as it is, at time 0
            t_ns = 0
        now = time.monotonic()
        if topic in names.LATCHED_TOPICS:
            self.latched[topic] = (data, t_ns)
            self._send(topic, data, t_ns)  # once: never throttled
            if topic == names.PATH_TOPIC:
                self.view.path(data)
            elif topic == names.FORMATION_TOPIC:
                self.view.formation(data)
            else:
                self.view.config(data)
            return
        item = self.throttle.offer(topic, (data, t_ns), now)
        if item is not None:
            self._send(topic, *item)
        parsed = names.parse_vehicle_topic(topic)
        if parsed is None:
            return
        i, leaf = parsed
        if leaf == self.leaf:
            self.view.odometry(i, data)
            if self.throttle.offer(_TIME_KEY, True, now) is not None:
                self._send_time()  # the clock first: the scene is never ahead of it
            self._offer_derived(core.SCENE_TOPIC, now)
            self._offer_derived(core.ERROR_TOPIC, now)
        elif leaf == names.TRIGGER:
            derived = core.trigger_view_topic(i)
            rec = self._trigger_values(data)
            if rec is not None and self.throttle.offer(derived, (rec, t_ns), now) is not None:
                self._send_json(derived, rec, t_ns)

    def _trigger_values(self, data: bytes) -> dict | None:
        from diagnostic_msgs.msg import DiagnosticArray

        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # rclpy's deserializer raises its own errors on malformed bytes
            return None
        if not msg.status:
            return None
        return core.trigger_record({kv.key: kv.value for kv in msg.status[0].values})

    def _offer_derived(self, topic: str, now: float) -> None:
        if self.throttle.offer(topic, True, now) is not None:
            self._build(topic)

    def _build(self, topic: str) -> None:
        if not self.channels[topic].has_sinks():
            return
        t_ns = self.view.latest_ns
        if topic == core.SCENE_TOPIC:
            self.channels[topic].log(core.scene_update(self.view.scene()), log_time=t_ns)
            self.sent[topic] += 1
        else:
            rec = self.view.position_errors()
            if rec is not None:
                self._send_json(topic, rec, t_ns)

    def _send(self, topic: str, data: bytes, t_ns: int) -> None:
        ch = self.channels[topic]
        if ch.has_sinks():  # counted as sent only if some client gets it
            ch.log(bytes(data), log_time=t_ns)
            self.sent[topic] += 1

    def _send_json(self, topic: str, rec: dict, t_ns: int) -> None:
        self._send(topic, core.json_bytes(rec), t_ns)

    def _send_time(self) -> None:
        t_ns = self.view.latest_ns
        if t_ns > self._time_sent_ns:
            self.server.broadcast_time(t_ns)
            self._time_sent_ns = t_ns

    def tick(self) -> None:
        """Send what is due: held-back messages, latched ones a new client asked for."""
        for topic in self.demand.take_resends():
            if topic in self.latched:
                self._send(topic, *self.latched[topic])
        due = self.throttle.due(time.monotonic())
        due.sort(key=lambda kv: kv[0] != _TIME_KEY)  # the clock first
        for topic, item in due:
            if topic == _TIME_KEY:
                self._send_time()
            elif topic in (core.SCENE_TOPIC, core.ERROR_TOPIC):
                self._build(topic)
            elif topic in self.types:
                self._send(topic, *item)
            else:
                self._send_json(topic, *item)

    def close(self) -> None:
        if self._since is not None:
            self.subscribed_s += time.monotonic() - self._since
            self._since = None
        try:
            self.server.stop()
        except Exception:  # already stopped: nothing to do
            pass
        if self.report_path:
            rep = {
                'node': '/viewer', 'url': self.url, 'received': self.received,
                'sent': self.sent, 'max_subscriptions': self.max_subscriptions,
                'subscriptions_at_end': len(self.subs),
                'subscribed_wall_s': round(self.subscribed_s, 3),
                'unreadable_messages': self.view.bad_messages,
                'serving_wall_s': round(time.monotonic() - self._serving[0], 3),
                'serving_cpu_s': round(time.process_time() - self._serving[1], 3),
            }
            Path(self.report_path).write_text(json.dumps(rep, indent=1))


def _spin(nodes, ex) -> None:
    node = nodes[0]
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.05)
        if node.reconcile():
            # New subscriptions: hand the node to the executor again so it sees them.
            ex.remove_node(node)
            ex.add_node(node)
        node.tick()


def main(args=None) -> int:
    return run_node(ViewerNode, 'viewer', (ValueError,), lambda node, _code: node.close(), args,
                    run=_spin)


if __name__ == '__main__':
    sys.exit(main())
