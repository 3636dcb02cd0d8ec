"""
The live view's logic, without ROS: what it serves, when it subscribes, what it draws.

The viewer node (:mod:`uuv_bringup.viewer.viewer_node`) is a thin shell around this module:

* :func:`channels`: every channel the viewer advertises to Foxglove / Lichtblick, with the
  fleet topics it needs. The fleet's own topics are forwarded as they arrive (``cdr``
  payloads, ``ros2msg`` schemas, as foxglove_bridge serves them); three derived channels
  are built here: ``/viewer/scene`` (a ``foxglove.SceneUpdate``: each vehicle's pose and
  trail, the path, each formation slot), ``/viewer/position_error`` and
  ``/viewer/uuv_<i>/trigger`` (JSON numbers the plot panels can draw; the trigger's own
  values are strings).
* :class:`Demand`: which fleet topics some connected client needs, from the server's
  subscribe / unsubscribe callbacks (they run on the server's threads). With no client the
  answer is none, and the viewer holds no subscription at all.
* :class:`Throttle`: at most ``rate_hz`` messages per wall second on each channel, the latest
  one kept and sent when the channel's period has passed, so the view never ends on a stale
  message. The bag keeps every message; the view shows what a browser can draw.
* :class:`FleetView`: the state the scene and the errors are built from. The slot of uuv_i at
  time t is the reference at t plus its formation offset, and its position error the distance
  to that slot, as ``analyze_bag`` computes them (the reference from ``/mission/config``;
  ``/reference/path`` if the config is missing).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
import socket
import struct
import threading
from typing import Any, Callable, Iterable, Mapping

import numpy as np
from uuv_bringup.cli import port_number  # noqa: F401 - the option type lives with the others
from uuv_msgs_py import names
from uuv_msgs_py.cdr import formation_from_cdr, odometry_from_cdr, path_from_cdr
from uuv_msgs_py.cdr import string_from_cdr, TRIGGER_KEYS, yaw_to_quaternion

__all__ = [
    'DEFAULT_HOST',
    'DEFAULT_PORT',
    'DEFAULT_RATE_HZ',
    'SCENE_TOPIC',
    'ERROR_TOPIC',
    'ChannelSpec',
    'channels',
    'pose_leaf',
    'trigger_view_topic',
    'layout_topics',
    'ros2msg_schema',
    'port_number',
    'check_bind',
    'view_url',
    'Demand',
    'Throttle',
    'FleetView',
    'trigger_record',
    'UNREADABLE',
    'scene_update',
    'json_bytes',
]

DEFAULT_HOST = '127.0.0.1'
"""The viewer listens on loopback only unless told otherwise (``--view-host``)."""
DEFAULT_PORT = 8765
"""foxglove_bridge's port, which Foxglove and Lichtblick propose for a WebSocket connection."""
DEFAULT_RATE_HZ = 20.0
"""Messages per wall second per channel: what a browser draws smoothly for a few vehicles."""
SCENE_TOPIC = '/viewer/scene'
ERROR_TOPIC = '/viewer/position_error'
TRAIL_SPACING_S = 0.5
"""Simulated seconds between two points of a vehicle's trail."""
TRAIL_POINTS = 600
"""Points kept per trail (the last 300 simulated seconds)."""
PATH_POINTS = 400
"""At most this many points of /reference/path are drawn (the path is decimated)."""


@dataclass(frozen=True)
class ChannelSpec:
    """
    One channel the viewer advertises.

    ``ros_type`` is the ROS 2 type of a forwarded fleet topic (encoding ``cdr``, schema
    ``ros2msg``), '' for a derived channel; ``needs``: the fleet topics it is made from;
    ``latched``: a forwarded topic published once (sent again to each new subscriber).
    """

    topic: str
    ros_type: str
    needs: frozenset[str]
    latched: bool = False


def trigger_view_topic(i: int) -> str:
    """Return the derived (JSON numbers) channel of vehicle i's trigger events."""
    return f'/viewer/{names.vehicle_name(i)}/trigger'


def pose_leaf(truth: bool) -> str:
    """
    Return the leaf of the odometry the scene is drawn from: ``odom``, or ``pose_gt`` (truth).

    A run with measurement noise or a ``sensors`` section publishes the truth as
    /uuv_i/pose_gt (a sensors run has no /uuv_i/odom at all); the view shows the truth then.
    """
    return names.POSE_GT if truth else names.ODOM


def _fleet_topics(n: int, truth: bool) -> list[tuple[str, str]]:
    """(topic, ROS 2 type) of the fleet topics the viewer forwards, for n vehicles."""
    out = [
        (names.PATH_TOPIC, 'nav_msgs/msg/Path'),
        (names.FORMATION_TOPIC, 'geometry_msgs/msg/PoseArray'),
        (names.CONFIG_TOPIC, 'std_msgs/msg/String'),
    ]
    for i in range(1, n + 1):
        out += [
            (names.vehicle_topic(i, pose_leaf(truth)), 'nav_msgs/msg/Odometry'),
            (names.vehicle_topic(i, names.WRENCH), 'geometry_msgs/msg/WrenchStamped'),
            (names.vehicle_topic(i, names.TRIGGER), 'diagnostic_msgs/msg/DiagnosticArray'),
        ]
    return out


def channels(n: int, truth: bool = False) -> list[ChannelSpec]:
    """
    Return every channel the viewer advertises for a fleet of n vehicles, in order.

    ``truth``: the vehicles' odometry is /uuv_i/pose_gt (:func:`pose_leaf`).
    """
    if n < 1:
        raise ValueError(f'vehicles = {n}: allowed >= 1')
    out = [ChannelSpec(t, typ, frozenset({t}), t in names.LATCHED_TOPICS)
           for t, typ in _fleet_topics(n, truth)]
    odom = {names.vehicle_topic(i, pose_leaf(truth)) for i in range(1, n + 1)}
    world = {names.PATH_TOPIC, names.FORMATION_TOPIC, names.CONFIG_TOPIC}
    out.append(ChannelSpec(SCENE_TOPIC, '', frozenset(odom | world)))
    out.append(ChannelSpec(ERROR_TOPIC, '', frozenset(odom | world)))
    for i in range(1, n + 1):
        out.append(ChannelSpec(trigger_view_topic(i), '',
                               frozenset({names.vehicle_topic(i, names.TRIGGER)})))
    return out


def layout_topics(layout: Mapping[str, Any]) -> set[str]:
    """
    Return every topic a Foxglove layout file reads (docs/foxglove-layout.json).

    The 3D panels' ``topics``, the plot series' message paths (the topic is what comes before
    the first ``.``, ``{`` or ``[``), a raw-messages panel's ``topicPath``.
    """
    import re

    head = re.compile(r'(/[^.{\[\s]+)')
    out: set[str] = set()
    for cfg in layout['configById'].values():
        out |= set(cfg.get('topics', {}))
        paths = [p['value'] for p in cfg.get('paths', [])]
        paths += [cfg['topicPath']] if 'topicPath' in cfg else []
        for value in paths:
            m = head.match(value)
            if m is None:
                raise ValueError(f'{value!r} is not a message path (/topic.field...)')
            out.add(m.group(1))
    return out


def error_schema(n: int) -> dict:
    """Return the JSON schema of ``/viewer/position_error`` for n vehicles."""
    props = {'t_s': {'type': 'number', 'description': 'simulated time of the samples (s)'}}
    for i in range(1, n + 1):
        props[names.vehicle_name(i)] = {
            'type': 'number', 'description': f'|position - slot| of uuv_{i} (m)'}
    return {'title': 'uuv.PositionError', 'type': 'object', 'properties': props}


TRIGGER_SCHEMA = {
    'title': 'uuv.TriggerEvent',
    'type': 'object',
    'properties': {
        'event_index': {'type': 'integer', 'description': 'events so far (1-based)'},
        't_s': {'type': 'number', 'description': 'sample time of the event (s)'},
        'chi': {'type': 'number'},
        'threshold_L': {'type': 'number'},
        'inter_event_s': {'type': 'number', 'description': 'time since the previous event'},
        'e0_norm': {'type': 'number', 'description': '|tau_ref - tau_c| before the update'},
        'cause': {'type': 'string'},
    },
}
"""JSON schema of ``/viewer/uuv_<i>/trigger``: the values of ``/uuv_i/trigger`` as numbers."""


def ros2msg_schema(msgtype: str) -> str:
    """
    Return the ``ros2msg`` schema text of ``msgtype`` (e.g. nav_msgs/msg/Odometry).

    The text the bag writer stores for the same type (rosbags' ROS 2 Jazzy type store): the
    type's definition, then every type it uses after a line of ``=``, as rosbag2 and
    foxglove_bridge write it.
    """
    from rosbags.typesys import get_typestore, Stores

    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(msgtype, ros_version=2)
    return text


# --------------------------------------------------------------------------- options


def check_bind(host: str, port: int) -> None:
    """
    Raise ValueError (one line) unless the viewer can listen on ``host``:``port`` now.

    Checked before anything starts, so a busy port or an unknown host is bad input (exit 2)
    rather than a viewer that dies after the mission has begun.
    """
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as err:
        raise ValueError(f'--view-host {host!r}: unknown host ({err}); allowed a host name or '
                         'address of this machine, e.g. 127.0.0.1 or 0.0.0.0') from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind(addr)
        except OSError as err:
            what = 'in use' if err.errno == 98 else err.strerror
            raise ValueError(f'--view {port} on {host}: cannot listen ({what}); allowed a free '
                             'port, or 0 for any free one') from None


def view_url(host: str, port: int) -> str:
    """Return the ws:// URL a client opens (this machine's name for a wildcard address)."""
    if host in ('0.0.0.0', '::', ''):
        host = socket.gethostname()
    if ':' in host:
        host = f'[{host}]'
    return f'ws://{host}:{port}'


# --------------------------------------------------------------------------- demand


class Demand:
    """
    The fleet topics the connected clients need, from the server's subscribe callbacks.

    Thread-safe: the server calls :meth:`subscribe` and :meth:`unsubscribe` from its own
    threads (an unsubscribe also for each channel of a client that disconnects); the node
    reads :meth:`wanted` and :meth:`take_resends` from its spin loop.
    """

    def __init__(self, specs: Iterable[ChannelSpec]) -> None:
        self._specs = {s.topic: s for s in specs}
        self._lock = threading.Lock()
        self._clients: dict[str, set[int]] = {t: set() for t in self._specs}
        self._resend: set[str] = set()
        self.changes = 0
        """How many times the set of subscribed channels changed (the node compares it)."""

    def subscribe(self, client_id: int, topic: str) -> None:
        """Client ``client_id`` subscribed channel ``topic`` (an unknown topic is ignored)."""
        spec = self._specs.get(topic)
        if spec is None:
            return
        with self._lock:
            self._clients[topic].add(client_id)
            if spec.latched:
                self._resend.add(topic)
            self.changes += 1

    def unsubscribe(self, client_id: int, topic: str) -> None:
        """Client ``client_id`` unsubscribed channel ``topic`` (or disconnected)."""
        if topic not in self._specs:
            return
        with self._lock:
            self._clients[topic].discard(client_id)
            self.changes += 1

    def subscribed(self) -> set[str]:
        """Return the channels at least one client subscribes now."""
        with self._lock:
            return {t for t, c in self._clients.items() if c}

    def wanted(self) -> set[str]:
        """Return the fleet topics some subscribed channel needs (empty with no client)."""
        out: set[str] = set()
        for t in self.subscribed():
            out |= self._specs[t].needs
        return out

    def take_resends(self) -> set[str]:
        """Return (and forget) the latched channels a client has newly subscribed."""
        with self._lock:
            out, self._resend = self._resend, set()
        return out


# --------------------------------------------------------------------------- throttle


class Throttle:
    """
    At most ``rate_hz`` items per second on each key, the latest one held back and sent late.

    :meth:`offer` returns the item if the key's period has passed since the last item sent
    (and sends it), else keeps it as the key's pending item (replacing an older one);
    :meth:`due` returns the pending items whose period has passed. ``now`` is a wall
    clock in seconds (time.monotonic).
    """

    def __init__(self, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f'rate = {rate_hz!r}: allowed a finite number > 0 (Hz)')
        self.period = 1.0 / rate_hz
        self._last: dict[str, float] = {}
        self._pending: dict[str, Any] = {}
        self.offered = 0
        self.sent = 0

    def offer(self, key: str, item: Any, now: float) -> Any | None:
        """Return ``item`` if it may go out now (it is then counted as sent), else None."""
        self.offered += 1
        last = self._last.get(key)
        if last is None or now - last >= self.period:
            self._last[key] = now
            self._pending.pop(key, None)
            self.sent += 1
            return item
        self._pending[key] = item
        return None

    def due(self, now: float) -> list[tuple[str, Any]]:
        """Return (key, item) of every pending item whose period has passed (sent now)."""
        out = []
        for key in [k for k in self._pending if now - self._last[k] >= self.period]:
            out.append((key, self._pending.pop(key)))
            self._last[key] = now
            self.sent += 1
        return out

    def forget(self, key: str) -> None:
        """Drop the pending item of ``key`` (its channel lost its last subscriber)."""
        self._pending.pop(key, None)


# --------------------------------------------------------------------------- the fleet's state


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def trigger_record(values: Mapping[str, str]) -> dict:
    """
    Return the JSON message of ``/viewer/uuv_<i>/trigger`` from one trigger status's values.

    ``values``: key -> value (strings) of the status (cdr.TRIGGER_KEYS); numbers become
    numbers (a non-finite or unreadable one: null), ``cause`` stays a string.
    """
    out: dict[str, Any] = {}
    for key in TRIGGER_KEYS:
        if key not in values:
            continue
        if key == 'cause':
            out[key] = str(values[key])
        elif key == 'event_index':
            v = _number(values[key])
            out[key] = None if v is None else int(v)
        else:
            out[key] = _number(values[key])
    return out


UNREADABLE = (ValueError, TypeError, KeyError, IndexError, struct.error)
"""What reading a malformed message raises (the codec, JSON, the scenario's validation)."""


def json_bytes(rec: Mapping[str, Any]) -> bytes:
    """Return a flat record as JSON, a non-finite number as null (JSON has no NaN)."""
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in rec.items()}
    return json.dumps(clean, allow_nan=False).encode()


class _Vehicle:
    __slots__ = ('t', 'eta', 'trail', 'last_trail_t')

    def __init__(self) -> None:
        self.t: float | None = None
        self.eta: tuple[float, float, float] | None = None
        self.trail: list[tuple[float, float]] = []
        self.last_trail_t = -math.inf


class FleetView:
    """
    The state the scene and the position errors are built from.

    The latest pose of each vehicle, its trail, the path, the formation offsets and the
    reference.

    Fed with the serialized messages (:meth:`odometry`, :meth:`path`, :meth:`formation`,
    :meth:`config`); a message that cannot be read is counted in :attr:`bad_messages` and
    ignored (the view must not stop the viewer).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.vehicles = [_Vehicle() for _ in range(n)]
        self.path_points: list[tuple[float, float]] = []
        self.offsets: np.ndarray | None = None  # (N, 3) from /reference/formation
        self._config_offsets: np.ndarray | None = None
        self._reference: Callable[[float], tuple] | None = None
        self._reference_from_config = False
        self.bad_messages = 0
        self.latest_ns = 0

    # ---- inputs

    def odometry(self, i: int, data: bytes) -> float | None:
        """Take the odometry of vehicle i (1-based); return its time (s), None if unreadable."""
        try:
            t_ns, eta, _ = odometry_from_cdr(data)
        except UNREADABLE:
            self.bad_messages += 1
            return None
        v = self.vehicles[i - 1]
        t = t_ns * 1e-9
        v.t, v.eta = t, (float(eta[0]), float(eta[1]), float(eta[2]))
        if t - v.last_trail_t >= TRAIL_SPACING_S or t < v.last_trail_t:
            if t < v.last_trail_t:  # time went back: a new run
                v.trail.clear()
            v.trail.append((v.eta[0], v.eta[1]))
            v.last_trail_t = t
            if len(v.trail) > TRAIL_POINTS:
                del v.trail[:len(v.trail) - TRAIL_POINTS]
        self.latest_ns = max(self.latest_ns, t_ns)
        return t

    def clear_trails(self) -> None:
        """Forget every trail (the odometry subscriptions were dropped: they would jump)."""
        for v in self.vehicles:
            v.trail.clear()
            v.last_trail_t = -math.inf

    def path(self, data: bytes) -> None:
        """Take /reference/path: the line drawn, and the reference if there is no config."""
        try:
            t, poses = path_from_cdr(data)
        except UNREADABLE:
            self.bad_messages += 1
            return
        step = max(1, math.ceil(len(t) / PATH_POINTS))
        pts = poses[::step, :2].tolist()
        if len(t) and (len(t) - 1) % step:
            pts.append(poses[-1, :2].tolist())
        self.path_points = [(float(x), float(y)) for x, y in pts]
        if not self._reference_from_config and len(t) >= 2:
            from uuv_msgs_py.reference import SampledReference

            try:
                ref = SampledReference(t, poses)
            except ValueError:
                return
            self._reference = lambda tq: tuple(ref.evaluate(tq)[0].tolist())

    def formation(self, data: bytes) -> None:
        """Take /reference/formation: row i-1 is uuv_i's offset (x, y, yaw) from the reference."""
        try:
            self.offsets = formation_from_cdr(data)
        except UNREADABLE:
            self.bad_messages += 1

    def config(self, data: bytes) -> None:
        """Take /mission/config: the reference the controllers track, and the offsets."""
        from uuv_msgs_py.mission import Mission
        from uuv_msgs_py.reference import reference_for

        try:
            sc = Mission.from_mapping(json.loads(string_from_cdr(data)))
        except UNREADABLE:
            self.bad_messages += 1
            return
        ref = reference_for(sc)
        self._reference = lambda tq: ref.evaluate1(tq)[0]
        self._reference_from_config = True
        self._config_offsets = sc.offsets()

    # ---- outputs

    def _offset(self, i: int) -> tuple[float, float, float] | None:
        for off in (self.offsets, self._config_offsets):
            if off is not None and len(off) >= i:
                return float(off[i - 1][0]), float(off[i - 1][1]), float(off[i - 1][2])
        return None

    def slot(self, i: int, t: float) -> tuple[float, float, float] | None:
        """Return where the formation wants uuv_i at time t: the reference plus its offset."""
        off = self._offset(i)
        if self._reference is None or off is None:
            return None
        p = self._reference(t)
        return p[0] + off[0], p[1] + off[1], p[2] + off[2]

    def position_errors(self) -> dict | None:
        """Return the JSON message of /viewer/position_error, None before anything is known."""
        out: dict[str, Any] = {}
        t_max = None
        for i, v in enumerate(self.vehicles, start=1):
            if v.t is None:
                continue
            s = self.slot(i, v.t)
            if s is None:
                continue
            out[names.vehicle_name(i)] = math.hypot(v.eta[0] - s[0], v.eta[1] - s[1])
            t_max = v.t if t_max is None else max(t_max, v.t)
        if t_max is None:
            return None
        return {'t_s': round(t_max, 6), **out}

    def scene(self) -> dict:
        """
        Return the scene as a plain dict with the fields of foxglove.SceneUpdate.

        Entities (frame ``world``, ENU): ``path`` (a grey line), and for each vehicle seen
        ``uuv_i`` (an arrow at its pose, its name above it), ``uuv_i/trail`` (its past
        positions, a line in its colour) and ``uuv_i/slot`` (a translucent sphere where the
        formation wants it, and a thin line from the vehicle to it). :func:`scene_update`
        turns it into the SDK's message.
        """
        stamp = _stamp(self.latest_ns)
        ents = []
        if len(self.path_points) >= 2:
            ents.append(_entity('path', stamp, lines=[_line(self.path_points, PATH_COLOR, 0.15)]))
        for i, v in enumerate(self.vehicles, start=1):
            if v.eta is None:
                continue
            name = names.vehicle_name(i)
            color = vehicle_color(i)
            x, y, psi = v.eta
            ents.append(_entity(name, stamp, arrows=[{
                'pose': _pose(x, y, psi), 'shaft_length': 1.4, 'shaft_diameter': 0.35,
                'head_length': 0.8, 'head_diameter': 0.8, 'color': color}],
                texts=[{'pose': _pose(x, y + 1.2, 0.0), 'billboard': True, 'font_size': 14.0,
                        'scale_invariant': True, 'color': color, 'text': name}]))
            if len(v.trail) >= 2:
                ents.append(_entity(f'{name}/trail', stamp,
                                    lines=[_line(v.trail, color, 0.1)]))
            s = self.slot(i, v.t)
            if s is not None:
                ring = dict(color, a=0.35)
                ents.append(_entity(f'{name}/slot', stamp, spheres=[{
                    'pose': _pose(*s), 'size': {'x': 1.0, 'y': 1.0, 'z': 1.0}, 'color': ring}],
                    lines=[_line([(x, y), (s[0], s[1])], ring, 0.05)]))
        return {'deletions': [], 'entities': ents}


PATH_COLOR = {'r': 0.6, 'g': 0.6, 'b': 0.6, 'a': 0.9}
_PALETTE = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
            (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5),
            (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))


def vehicle_color(i: int) -> dict:
    """Return uuv_i's colour (the matplotlib tab10 cycle the offline figures use)."""
    r, g, b = _PALETTE[(i - 1) % len(_PALETTE)]
    return {'r': r, 'g': g, 'b': b, 'a': 1.0}


def _stamp(ns: int) -> dict:
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _pose(x: float, y: float, psi: float) -> dict:
    qx, qy, qz, qw = yaw_to_quaternion(psi)
    return {'position': {'x': x, 'y': y, 'z': 0.0},
            'orientation': {'x': qx, 'y': qy, 'z': qz, 'w': qw}}


def _line(points, color: dict, thickness: float) -> dict:
    return {'type': 'LINE_STRIP', 'pose': _pose(0.0, 0.0, 0.0), 'thickness': thickness,
            'scale_invariant': False,
            'points': [{'x': float(x), 'y': float(y), 'z': 0.0} for x, y in points],
            'color': color}


def _entity(eid: str, stamp: dict, **prims) -> dict:
    return {'timestamp': stamp, 'frame_id': names.WORLD_FRAME, 'id': eid,
            'lifetime': {'sec': 0, 'nsec': 0}, 'frame_locked': False, **prims}


def scene_update(scene: Mapping[str, Any]):
    """Return the foxglove SDK's ``SceneUpdate`` message of a :meth:`FleetView.scene` dict."""
    from foxglove import messages as fm

    def vec(d):
        return fm.Vector3(x=d['x'], y=d['y'], z=d['z'])

    def pose(d):
        q = d['orientation']
        return fm.Pose(position=vec(d['position']),
                       orientation=fm.Quaternion(x=q['x'], y=q['y'], z=q['z'], w=q['w']))

    def color(d):
        return fm.Color(r=d['r'], g=d['g'], b=d['b'], a=d['a'])

    def line(d):
        return fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip, pose=pose(d['pose']),
            thickness=d['thickness'], scale_invariant=d['scale_invariant'],
            points=[fm.Point3(x=p['x'], y=p['y'], z=p['z']) for p in d['points']],
            color=color(d['color']))

    def arrow(d):
        return fm.ArrowPrimitive(pose=pose(d['pose']), shaft_length=d['shaft_length'],
                                 shaft_diameter=d['shaft_diameter'],
                                 head_length=d['head_length'], head_diameter=d['head_diameter'],
                                 color=color(d['color']))

    def sphere(d):
        return fm.SpherePrimitive(pose=pose(d['pose']), size=vec(d['size']),
                                  color=color(d['color']))

    def text(d):
        return fm.TextPrimitive(pose=pose(d['pose']), billboard=d['billboard'],
                                font_size=d['font_size'], scale_invariant=d['scale_invariant'],
                                color=color(d['color']), text=d['text'])

    ents = []
    for e in scene['entities']:
        ents.append(fm.SceneEntity(
            timestamp=fm.Timestamp(sec=e['timestamp']['sec'], nsec=e['timestamp']['nsec']),
            frame_id=e['frame_id'], id=e['id'],
            lifetime=fm.Duration(sec=e['lifetime']['sec'], nsec=e['lifetime']['nsec']),
            frame_locked=e['frame_locked'],
            arrows=[arrow(a) for a in e.get('arrows', [])],
            spheres=[sphere(s) for s in e.get('spheres', [])],
            lines=[line(ln) for ln in e.get('lines', [])],
            texts=[text(t) for t in e.get('texts', [])]))
    return fm.SceneUpdate(deletions=[], entities=ents)
