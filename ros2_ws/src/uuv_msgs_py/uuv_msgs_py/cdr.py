"""
The wire codec: serialized CDR bytes of the fleet's messages, built and read with struct.

No ROS Python package is imported here (no rclpy, no message modules), so the
nodes' hot paths and the offline analysis share this one codec. Schemas
(README "Topics"):

* ``nav_msgs/Odometry`` /uuv_i/odom: header.frame_id ``world`` (ENU),
  child_frame_id ``uuv_i/base_link`` (FLU); pose.position.x/y = eta[0:2] (m),
  orientation = yaw eta[2] as a quaternion about z; twist.linear.x/y = u, v
  (m/s, body), twist.angular.z = r (rad/s).
* ``geometry_msgs/AccelStamped`` /uuv_i/accel: frame ``uuv_i/base_link``;
  linear.x/y = inertial acceleration in body axes (m/s^2, gravity excluded),
  angular.z = r_dot (rad/s^2). The observer's acceleration measurement.
* ``geometry_msgs/WrenchStamped`` /uuv_i/wrench: frame ``uuv_i/base_link``;
  force.x/y = X, Y (N), torque.z = N (N m). Published only at trigger instants.
* ``diagnostic_msgs/DiagnosticArray`` /uuv_i/trigger: one status named
  ``uuv_i/trigger`` whose ``values`` are the keys of :data:`TRIGGER_KEYS`.
* ``sensor_msgs/TimeReference`` /uuv_i/sync (controller to plant, not recorded):
  source ``ready`` = the readiness hand-shake (both modes, before the first
  sample; time_ref 1 s if the controller subscribes its accel topic, 0 if not);
  ``done`` = lockstep acknowledgement, header.stamp = sample handled,
  time_ref = stamp of the last wrench published (0 if none); ``alive`` = the
  real-time liveness heartbeat (time_ref as for ``done``); ``applied`` = lockstep
  receipt of the ``wrench_applied`` echo stamped header.stamp.
* ``geometry_msgs/WrenchStamped`` /uuv_i/wrench_applied (plant to controller): the
  wrench the vehicle applies from header.stamp on (after the link model and the
  actuator limits), published only when it changes, as thruster feedback would.
* ``nav_msgs/Path`` /reference/path, ``geometry_msgs/PoseArray``
  /reference/formation, ``std_msgs/String`` /mission/config: read here
  (:func:`path_from_cdr`, :func:`formation_from_cdr`, :func:`string_from_cdr`),
  built as message objects in :mod:`uuv_msgs_py.messages` (published once).

``Publisher.publish`` sends ``bytes`` as they are and a ``raw=True``
subscription hands them over, so neither rclpy's Python<->C message conversion
nor its CDR (de)serializer runs on the per-sample path. The object builders of
:mod:`uuv_msgs_py.messages` carry the same schema; the tests check these bytes
against ``rclpy.serialization.serialize_message`` and the parsers against
``deserialize_message``.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from .names import base_frame, vehicle_name, WORLD_FRAME

__all__ = [
    'TRIGGER_KEYS',
    'SYNC_READY',
    'SYNC_DONE',
    'SYNC_ALIVE',
    'SYNC_APPLIED',
    'UNSTAMPED',
    'yaw_to_quaternion',
    'quaternion_to_yaw',
    'stamp_parts',
    'CDR_HEADER',
    'odometry_cdr_prefix',
    'odometry_cdr',
    'odometry_from_cdr',
    'odometry_lists_from_cdr',
    'stamped_list_from_cdr',
    'stamped_cdr_prefix',
    'accel_cdr',
    'accel_from_cdr',
    'wrench_cdr',
    'wrench_from_cdr',
    'sync_cdr',
    'sync_from_cdr',
    'time_reference_cdr',
    'bundle_cdr',
    'trigger_fields',
    'event_cdr',
    'trigger_event_cdr',
    'bundle_parts',
    'clock_cdr',
    'stamp_from_cdr',
    'path_from_cdr',
    'formation_from_cdr',
    'odometry_child_frame',
    'SYNC_BROADCAST',
    'SYNC_INBOX',
    'SYNC_AIDING',
    'SYNC_BATCH',
    'batch_source',
    'batch_refs',
    'BROADCAST_KEYS',
    'CHANNEL_KEYS',
    'string_from_cdr',
]

TRIGGER_KEYS = ('event_index', 't_s', 'chi', 'threshold_L', 'inter_event_s', 'e0_norm', 'cause')
"""Keys of a trigger event, in order: index (1-based), sample time (s), chi at the event,
L, time since the previous event (s; 0 for the first), |e0| before the update, and the
cause (``initial``, ``chi>=L`` or ``time`` for the time-triggered baseline)."""

SYNC_READY = 'ready'
"""``sync`` source: the controller can take samples (readiness hand-shake, both modes)."""
SYNC_DONE = 'done'
"""``sync`` source: lockstep acknowledgement of the sample in header.stamp."""
SYNC_ALIVE = 'alive'
"""``sync`` source: real-time liveness heartbeat (about every 0.1 s wall)."""
SYNC_APPLIED = 'applied'
"""``sync`` source: lockstep receipt of the ``wrench_applied`` echo stamped header.stamp."""
SYNC_BROADCAST = 'broadcast'
"""``sync`` source: the controller broadcast its state at header.stamp (lockstep: the plant's
channel node waits for that broadcast before it moves on); time_ref = its sequence number (s)."""
SYNC_INBOX = 'inbox'
"""``sync`` source: lockstep receipt of inbox messages; time_ref = how many it has taken (s)."""
SYNC_AIDING = 'aiding'
"""``sync`` source: lockstep receipt of DVL pings and USBL fixes (``sensors``); time_ref = how
many it has taken (s). The plant publishes a sample's IMU only once they are taken."""
SYNC_BATCH = 'batch:'
"""``sync`` source prefix: one lockstep acknowledgement of sample header.stamp for every
vehicle of a composed process, sent on its first vehicle's sync topic; the rest of the source
names each vehicle and the stamp of its last wrench (:func:`batch_source`)."""

BROADCAST_KEYS = ('seq', 't_s', 'drift_m', 'threshold_m', 'cause')
"""Keys of a broadcast trigger event, in order: sequence number (1-based), sample time (s),
drift of the neighbours' prediction from the measured state (m), the threshold (m), cause
(``first``, ``drift``, ``silence`` or ``periodic``)."""

CHANNEL_KEYS = ('sender', 'receiver', 'seq', 't_send_s', 't_end_s', 't_delivered_s', 'range_m',
                'outcome')
"""Keys of a channel outcome (``/channel/log``): t_delivered_s is nan when not delivered."""

UNSTAMPED = frozenset({'std_msgs/msg/String'})
"""Recorded types without a leading header; the recorder stamps them 0 (mission start)."""


def yaw_to_quaternion(psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by psi (rad) about z."""
    return 0.0, 0.0, math.sin(0.5 * psi), math.cos(0.5 * psi)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, in (-pi, pi]) of the quaternion (x, y, z, w): the rotation about world z."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# --- layout ----------------------------------------------------------------------------------
# XCDR1 little endian as rmw_fastrtps writes it: a 4-byte encapsulation header, then
# every primitive aligned to its own size counted from the byte after the header;
# a string is a uint32 length (bytes + NUL), the bytes and the NUL. The layouts:
#
# * Odometry: stamp (int32 sec, uint32 nanosec) | frame_id | child_frame_id |
#   pose.pose (7 float64: position xyz, orientation xyzw) | pose.covariance (36 float64) |
#   twist.twist (6 float64: linear xyz, angular xyz) | twist.covariance (36 float64).
# * AccelStamped / WrenchStamped: stamp | frame_id | 6 float64 (linear/force, angular/torque).
# * TimeReference: stamp | frame_id | time_ref (sec, nanosec) | source.
# * Clock: clock (sec, nanosec).
#
# Padding bytes are written as zeros (rmw_fastrtps leaves them uninitialised, so
# they are the only bytes that may differ from its output).

CDR_HEADER = b'\x00\x01\x00\x00'
"""Encapsulation: CDR little endian (0x0001), options 0."""

_NS_PER_S = 1_000_000_000
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_BUNDLE_HEAD = struct.Struct('<III')  # layout.dim length, layout.data_offset, data length
_ODOM_TAIL = struct.Struct('<7d288x6d288x')
_SIX = struct.Struct('<6d')
_POSE = struct.Struct('<7d')
_COV_BYTES = 36 * 8


def _pad(pos: int, size: int) -> int:
    """Return the padding bytes before a primitive of ``size`` bytes at body offset ``pos``."""
    return -pos % size


def _cdr_string(pos: int, text: str) -> bytes:
    """``text`` as a CDR string at body offset ``pos`` (leading padding included)."""
    raw = text.encode() + b'\x00'
    return b'\x00' * _pad(pos, 4) + _U32.pack(len(raw)) + raw


def stamp_parts(t_s: float) -> tuple[int, int]:
    """(sec, nanosec) of t_s (s), rounded to the nanosecond (builtin_interfaces/Time)."""
    return divmod(int(round(t_s * 1e9)), _NS_PER_S)


def _strings_then(pos: int, texts: tuple[str, ...], align: int) -> bytes:
    """Return the strings from body offset ``pos`` on, then the padding to ``align``."""
    out = b''
    for text in texts:
        piece = _cdr_string(pos, text)
        out += piece
        pos += len(piece)
    return out + b'\x00' * _pad(pos, align)


def odometry_cdr_prefix(i: int) -> bytes:
    """Return the bytes of vehicle i's Odometry between stamp and pose (frame ids, padding)."""
    return _strings_then(8, (WORLD_FRAME, base_frame(i)), 8)


def stamped_cdr_prefix(frame_id: str) -> bytes:
    """Return the bytes after the stamp of an AccelStamped/WrenchStamped with ``frame_id``."""
    return _strings_then(8, (frame_id,), 8)


def _stamped_cdr(prefix: bytes, t_s: float, six) -> bytes:
    sec, nsec = stamp_parts(t_s)
    return CDR_HEADER + _STAMP.pack(sec, nsec) + prefix + _SIX.pack(*six)


def odometry_cdr(prefix: bytes, t_s: float, eta, nu) -> bytes:
    """
    Return the CDR bytes of ``messages.odometry(i, t_s, eta, nu)``.

    ``prefix`` = :func:`odometry_cdr_prefix` (i).

    ``eta`` = [x, y, psi] (m, m, rad), ``nu`` = [u, v, r] (m/s, m/s, rad/s); covariances zero.
    """
    sec, nsec = stamp_parts(t_s)
    x, y, psi = float(eta[0]), float(eta[1]), float(eta[2])
    qz, qw = math.sin(0.5 * psi), math.cos(0.5 * psi)
    return (
        CDR_HEADER
        + _STAMP.pack(sec, nsec)
        + prefix
        + _ODOM_TAIL.pack(
            x, y, 0.0, 0.0, 0.0, qz, qw, float(nu[0]), float(nu[1]), 0.0, 0.0, 0.0, float(nu[2])
        )
    )


def accel_cdr(prefix: bytes, t_s: float, a_b) -> bytes:
    """
    Return the CDR bytes of ``messages.accel(i, t_s, a_b)``.

    ``prefix`` = :func:`stamped_cdr_prefix` (base_frame(i)).

    ``a_b`` = [a_x, a_y, r_dot] (m/s^2, m/s^2, rad/s^2), body axes.
    """
    return _stamped_cdr(prefix, t_s, (float(a_b[0]), float(a_b[1]), 0.0, 0.0, 0.0, float(a_b[2])))


def wrench_cdr(prefix: bytes, t_s: float, tau) -> bytes:
    """
    Return the CDR bytes of ``messages.wrench(i, t_s, tau)``.

    ``prefix`` = :func:`stamped_cdr_prefix` (base_frame(i)).

    ``tau`` = [X, Y, N] (N, N, N m), body axes.
    """
    return _stamped_cdr(prefix, t_s, (float(tau[0]), float(tau[1]), 0.0, 0.0, 0.0, float(tau[2])))


def sync_cdr(i: int, t_s: float, last_wrench_t_s: float, source: str = SYNC_DONE) -> bytes:
    """Return the CDR bytes of ``messages.sync_message(i, t_s, last_wrench_t_s, source)``."""
    head = _strings_then(8, (vehicle_name(i),), 4)
    tail = _cdr_string(8 + len(head) + 8, source)
    return (
        CDR_HEADER
        + _STAMP.pack(*stamp_parts(t_s))
        + head
        + _STAMP.pack(*stamp_parts(last_wrench_t_s))
        + tail
    )


def time_reference_cdr(stamp_ns: int, frame_id: str, ref_ns: int, source: str) -> bytes:
    """Return the CDR bytes of a sensor_msgs/TimeReference (header, time_ref, source; ns)."""
    head = _strings_then(8, (frame_id,), 4)
    tail = _cdr_string(8 + len(head) + 8, source)
    return (CDR_HEADER + _STAMP.pack(*divmod(stamp_ns, _NS_PER_S)) + head
            + _STAMP.pack(*divmod(ref_ns, _NS_PER_S)) + tail)


def trigger_fields(index: int, t_s: float, chi: float, L: float, inter_event_s: float,
                   e0_norm: float, cause: str) -> tuple[str, tuple[str, ...]]:
    """Return (status message, values as text in :data:`TRIGGER_KEYS` order) of a trigger event."""
    vals = (str(index), f'{t_s:.6f}', f'{chi:.9g}', f'{L:.9g}', f'{inter_event_s:.6f}',
            f'{e0_norm:.9g}', cause)
    return f'event {index} at t={t_s:.3f} s: {cause} (chi={chi:.4g}, L={L:.4g})', vals


def event_cdr(i: int, t_s: float, leaf: str, message: str, keys, vals) -> bytes:
    """
    Return the CDR bytes of a diagnostic_msgs/DiagnosticArray event of vehicle i.

    As ``messages._vehicle_event``: stamp t_s, frame ``uuv_i/base_link``, one status (level OK,
    name ``uuv_i/<leaf>``, ``message``, hardware_id ``uuv_i``) whose values are ``keys`` and
    ``vals`` (text).
    """
    name = vehicle_name(i)
    out = [_STAMP.pack(*stamp_parts(t_s))]
    pos = 8

    def put(piece: bytes) -> None:
        nonlocal pos
        out.append(piece)
        pos += len(piece)

    put(_cdr_string(pos, base_frame(i)))
    put(b'\x00' * _pad(pos, 4) + _U32.pack(1) + b'\x00')  # one status, level OK (0)
    for text in (f'{name}/{leaf}', message, name):
        put(_cdr_string(pos, text))
    put(b'\x00' * _pad(pos, 4) + _U32.pack(len(keys)))
    for k, v in zip(keys, vals):
        put(_cdr_string(pos, k))
        put(_cdr_string(pos, v))
    return CDR_HEADER + b''.join(out)


def trigger_event_cdr(i: int, t_s: float, index: int, chi: float, L: float,
                      inter_event_s: float, e0_norm: float, cause: str) -> bytes:
    """Return the CDR bytes of ``messages.trigger_event`` (same arguments)."""
    message, vals = trigger_fields(index, t_s, chi, L, inter_event_s, e0_norm, cause)
    return event_cdr(i, t_s, 'trigger', message, TRIGGER_KEYS, vals)


def bundle_cdr(parts: list[bytes]) -> bytes:
    """
    Return the CDR bytes of a std_msgs/UInt8MultiArray whose data holds ``parts``.

    Layout empty (no dimensions, data_offset 0); data = each part as a uint32 length
    (little endian) and its bytes (names.SAMPLES_TOPIC: whole serialized messages).
    """
    payload = b''.join([_U32.pack(len(p)) + p for p in parts])
    return CDR_HEADER + _BUNDLE_HEAD.pack(0, 0, len(payload)) + payload


def bundle_parts(data: bytes) -> list[bytes]:
    """Return the parts of a :func:`bundle_cdr` message (ValueError if it is not one)."""
    _check_le(data)
    dims, _, size = _BUNDLE_HEAD.unpack_from(data, 4)
    if dims != 0 or 16 + size != len(data):
        raise ValueError(f'not a bundle: {dims} dimensions, {size} data bytes in {len(data)}')
    out, pos, end = [], 16, len(data)
    while pos < end:
        (n,) = _U32.unpack_from(data, pos)
        if pos + 4 + n > end:
            raise ValueError(f'bundle part of {n} bytes at {pos} does not fit in {end}')
        out.append(bytes(data[pos + 4:pos + 4 + n]))
        pos += 4 + n
    return out


def batch_source(refs: list[tuple[int, float]]) -> str:
    """``sync`` source of a batch: (vehicle index, last wrench stamp s) each, as ``i=ns``."""
    parts = []
    for i, t in refs:
        sec, ns = stamp_parts(t)
        parts.append(f'{i}={sec * _NS_PER_S + ns}')
    return SYNC_BATCH + ','.join(parts)


def batch_refs(source: str) -> list[tuple[int, int]]:
    """(vehicle index, last wrench stamp ns) of each vehicle a batch source names."""
    out = []
    for part in source[len(SYNC_BATCH):].split(','):
        i, _, ns = part.partition('=')
        out.append((int(i), int(ns)))
    return out


def clock_cdr(t_s: float) -> bytes:
    """Return the CDR bytes of a rosgraph_msgs/Clock at t_s (s)."""
    return CDR_HEADER + _STAMP.pack(*stamp_parts(t_s))


def _skip_string(data: bytes, pos: int) -> int:
    """Body offset after the CDR string at body offset ``pos`` (padding before it included)."""
    pos += _pad(pos, 4)
    return pos + 4 + _U32.unpack_from(data, 4 + pos)[0]


def _check_le(data: bytes) -> None:
    """Return the parsers read little-endian CDR only (what every rmw on x86/ARM writes)."""
    if data[:2] != CDR_HEADER[:2]:
        raise ValueError(f'not little-endian CDR: encapsulation {bytes(data[:4]).hex()}')


def _stamp_ns_at(data: bytes, pos: int) -> int:
    sec, nsec = _STAMP.unpack_from(data, 4 + pos)
    return sec * _NS_PER_S + nsec


def odometry_from_cdr(data: bytes) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, eta, nu) of serialized Odometry, as ``messages.stamp_ns``/``odometry_arrays``."""
    stamp, eta, nu = odometry_lists_from_cdr(data)
    return stamp, np.array(eta), np.array(nu)


def odometry_lists_from_cdr(data: bytes) -> tuple[int, list, list]:
    """(stamp ns, eta, nu) of serialized Odometry as lists of 3 floats (a node's hot path)."""
    _check_le(data)
    pos = _skip_string(data, _skip_string(data, 8))
    pos += _pad(pos, 8)
    x, y, _, qx, qy, qz, qw = _POSE.unpack_from(data, 4 + pos)
    pos += 56 + _COV_BYTES
    u, v, _, _, _, r = _SIX.unpack_from(data, 4 + pos)
    psi = quaternion_to_yaw(qx, qy, qz, qw)
    return _stamp_ns_at(data, 0), [x, y, psi], [u, v, r]


def odometry_child_frame(data: bytes) -> str:
    """Return the child_frame_id of serialized Odometry (whose state it carries)."""
    _check_le(data)
    pos = _skip_string(data, 8)
    pos += _pad(pos, 4)
    n = _U32.unpack_from(data, 4 + pos)[0]
    start = 8 + pos
    return data[start:start + n - 1].decode()


def _stamped_from_cdr(data: bytes) -> tuple[int, np.ndarray]:
    stamp, six = stamped_list_from_cdr(data)
    return stamp, np.array(six)


def stamped_list_from_cdr(data: bytes) -> tuple[int, list]:
    """(stamp ns, [x, y, z-angular]) of a serialized AccelStamped/WrenchStamped, as floats."""
    _check_le(data)
    pos = _skip_string(data, 8)
    pos += _pad(pos, 8)
    ax, ay, _, _, _, az = _SIX.unpack_from(data, 4 + pos)
    return _stamp_ns_at(data, 0), [ax, ay, az]


def accel_from_cdr(data: bytes) -> tuple[int, np.ndarray]:
    """(stamp ns, a_b) of serialized AccelStamped, as :func:`stamp_ns` and :func:`accel_array`."""
    return _stamped_from_cdr(data)


def wrench_from_cdr(data: bytes) -> tuple[int, np.ndarray]:
    """(stamp ns, tau) of serialized WrenchStamped, as ``messages.stamp_ns``/``wrench_array``."""
    return _stamped_from_cdr(data)


def sync_from_cdr(data: bytes) -> tuple[int, int, str]:
    """(stamp ns, time_ref ns, source) of a serialized TimeReference (messages.sync_message)."""
    _check_le(data)
    pos = _skip_string(data, 8)
    pos += _pad(pos, 4)
    ref = _stamp_ns_at(data, pos)
    pos += 8
    pos += _pad(pos, 4)
    n = _U32.unpack_from(data, 4 + pos)[0]
    start = 8 + pos
    source = data[start:start + n - 1].decode()
    return _stamp_ns_at(data, 0), ref, source


def stamp_from_cdr(data: bytes, msgtype: str) -> int:
    """
    Nanoseconds of the leading builtin_interfaces/Time of a serialized message.

    Every stamped type the fleet records starts with its header; the types of
    :data:`UNSTAMPED` give 0. This is how the recorder stamps bag messages, and
    how a repaired bag re-derives them.
    """
    if msgtype in UNSTAMPED:
        return 0
    return _stamp_ns_at(data, 0)


def _pose_at(data: bytes, pos: int) -> tuple[int, tuple[float, float, float]]:
    """Body offset after a geometry_msgs/Pose at ``pos`` (padding included) and its (x, y, yaw)."""
    pos += _pad(pos, 8)
    x, y, _, qx, qy, qz, qw = _POSE.unpack_from(data, 4 + pos)
    return pos + 56, (x, y, quaternion_to_yaw(qx, qy, qz, qw))


def _sequence_length(data: bytes, pos: int, min_item_bytes: int) -> int:
    """
    Return the uint32 length of the sequence at body offset ``pos``, checked against the data left.

    ``min_item_bytes``: the fewest bytes one element takes, so a corrupt length is refused
    before anything is allocated for it.
    """
    (count,) = _U32.unpack_from(data, 4 + pos)
    left = len(data) - 8 - pos
    if count * min_item_bytes > left:
        raise ValueError(f'sequence of {count} elements does not fit in the {left} bytes left')
    return count


_POSE_STAMPED_MIN = 8 + 4 + 1 + 56
"""Fewest bytes of a PoseStamped: stamp, empty frame_id (length + NUL), 7 float64."""


def path_from_cdr(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (times (K,) s, poses (K, 3) x, y, yaw) of a serialized nav_msgs/Path.

    The times are the pose stamps, ``sec + nanosec * 1e-9`` as
    ``uuv_msgs_py.messages.path_arrays`` computes them; yaw in (-pi, pi].
    """
    _check_le(data)
    pos = _skip_string(data, 8)
    pos += _pad(pos, 4)
    count = _sequence_length(data, pos, _POSE_STAMPED_MIN)
    pos += 4
    t = np.empty(count)
    poses = np.empty((count, 3))
    for k in range(count):
        pos += _pad(pos, 4)
        sec, nsec = _STAMP.unpack_from(data, 4 + pos)
        t[k] = sec + nsec * 1e-9
        pos = _skip_string(data, pos + 8)
        pos, poses[k] = _pose_at(data, pos)
    return t, poses


def formation_from_cdr(data: bytes) -> np.ndarray:
    """
    Offsets (N, 3) x, y, yaw of a serialized geometry_msgs/PoseArray (/reference/formation).

    Row i-1 is the offset of uuv_i (``uuv_msgs_py.messages.formation_message``).
    """
    _check_le(data)
    pos = _skip_string(data, 8)
    pos += _pad(pos, 4)
    count = _sequence_length(data, pos, _POSE.size)
    pos += 4
    out = np.empty((count, 3))
    for k in range(count):
        pos, out[k] = _pose_at(data, pos)
    return out


def string_from_cdr(data: bytes) -> str:
    """Return the text of a serialized std_msgs/String (UTF-8; a bad byte raises ValueError)."""
    _check_le(data)
    (n,) = _U32.unpack_from(data, 4)
    if not 1 <= n <= len(data) - 8 or data[8 + n - 1] != 0:
        raise ValueError(f'string length {n} does not fit a {len(data)}-byte message')
    end = 7 + n
    return bytes(data[8:end]).decode()
