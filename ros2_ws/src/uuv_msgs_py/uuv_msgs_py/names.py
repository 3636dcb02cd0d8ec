"""Topic and frame names (REP-103 ENU world, FLU body; one namespace per vehicle)."""

from __future__ import annotations

import os

__all__ = [
    'RECORDER_TAKEN',
    'SAMPLES_TOPIC',
    'bundled_topics',
    'samples_bundled',
    'BUNDLE_ENV',
    'WORLD_FRAME',
    'vehicle_name',
    'base_frame',
    'vehicle_index',
    'ODOM',
    'ACCEL',
    'WRENCH',
    'WRENCH_APPLIED',
    'TRIGGER',
    'SYNC',
    'PATH_TOPIC',
    'FORMATION_TOPIC',
    'CONFIG_TOPIC',
    'LATCHED_TOPICS',
    'vehicle_topic',
    'parse_vehicle_topic',
    'recorded_topics',
    'BROADCAST',
    'INBOX',
    'BROADCAST_TRIGGER',
    'CHANNEL_LOG',
    'CONTACTS',
    'POSE_GT',
    'NAV',
    'IMU',
    'DVL',
    'USBL',
]

WORLD_FRAME = 'world'
"""World frame: ENU, z up, fixed (REP-103); the odometry parent frame."""

ODOM = 'odom'
ACCEL = 'accel'
WRENCH = 'wrench'
WRENCH_APPLIED = 'wrench_applied'
TRIGGER = 'trigger'
SYNC = 'sync'
BROADCAST = 'broadcast'
"""A vehicle's own state, sent to the acoustic channel only at its broadcast events."""
INBOX = 'inbox'
"""What the channel delivers to a vehicle: its neighbours' broadcasts (sender in
child_frame_id)."""
BROADCAST_TRIGGER = 'broadcast_trigger'
"""One DiagnosticArray per broadcast event (cdr.BROADCAST_KEYS)."""
CHANNEL_LOG = '/channel/log'
"""The channel's accounting: one DiagnosticStatus per resolved reception (cdr.CHANNEL_KEYS)."""
CONTACTS = 'contacts'
"""What a vehicle's range-and-bearing sensor sees (geometry_msgs/PoseArray, body frame,
uuv_msgs_py.contacts), from the channel node, with ``content: path`` and safety on."""
POSE_GT = 'pose_gt'
"""The true state (nav_msgs/Odometry, as uuv_simulator's ``pose_gt``), published by the plant
at every sample when its measurements are not the truth (a ``noise`` or ``sensors`` section)."""
NAV = 'nav'
"""A controller's navigation estimate (nav_msgs/Odometry), every sample (``navigation``)."""
IMU = 'imu'
"""IMU + AHRS (sensor_msgs/Imu), every sample, with a ``sensors`` section (instead of odom)."""
DVL = 'dvl'
"""DVL body velocity (geometry_msgs/TwistWithCovarianceStamped) at its rate (``sensors``)."""
USBL = 'usbl'
"""USBL position fix (geometry_msgs/PoseWithCovarianceStamped), stamped at its measurement
time, published when it arrives (``sensors``)."""
PATH_TOPIC = '/reference/path'
FORMATION_TOPIC = '/reference/formation'
CONFIG_TOPIC = '/mission/config'
LATCHED_TOPICS = (PATH_TOPIC, FORMATION_TOPIC, CONFIG_TOPIC)
"""Topics published once, transient-local (``uuv_msgs_py.qos.LATCHED``); the rest stream."""
RECORDER_TAKEN = '/recorder/taken'
"""The recorder's flow control (TimeReference, not recorded): header.stamp = the newest sample
it has taken of every per-sample stream (odom, accel of each vehicle, or imu with a ``sensors``
section; -1 ns: none yet)."""

SAMPLES_TOPIC = '/plant/samples'
"""The plant's per-sample streams for the recorder, one message per sample (std_msgs/
UInt8MultiArray, not recorded itself; :func:`uuv_msgs_py.cdr.bundle_cdr`): the CDR bytes of
every vehicle's odometry and acceleration as published on their topics, in the order of
:func:`bundled_topics`. The recorder writes each under its own topic; the controllers
subscribe their own vehicle's topics as before (not with a ``sensors`` section)."""


BUNDLE_ENV = 'UUV_RECORD_BUNDLE'
"""Measurement setting: ``off`` (in every node's environment) makes the recorder subscribe the
odometry and acceleration topics themselves again, no :data:`SAMPLES_TOPIC`."""


def samples_bundled() -> bool:
    """Return True unless :data:`BUNDLE_ENV` is ``off`` (plant and recorder read it alike)."""
    return os.environ.get(BUNDLE_ENV, '') != 'off'


def bundled_topics(n: int) -> list[str]:
    """Return the topics of a :data:`SAMPLES_TOPIC` message, in its order (n vehicles)."""
    return [vehicle_topic(i, leaf) for i in range(1, n + 1) for leaf in (ODOM, ACCEL)]


def vehicle_name(i: int) -> str:
    """1-based index -> 'uuv_<i>' (also the namespace)."""
    if i < 1:
        raise ValueError(f'vehicle index must be >= 1, got {i}')
    return f'uuv_{i}'


def vehicle_index(name: str) -> int:
    """'uuv_3' or '/uuv_3' -> 3."""
    base = name.strip('/').split('/')[0]
    if not base.startswith('uuv_') or not base[4:].isdigit():
        raise ValueError(f'not a vehicle name: {name!r} (expected uuv_<i>)')
    return int(base[4:])


def base_frame(i: int) -> str:
    """Body frame of vehicle i: FLU (x forward, y left, z up)."""
    return f'{vehicle_name(i)}/base_link'


def vehicle_topic(i: int, leaf: str) -> str:
    """Topic ``leaf`` (ODOM, ACCEL, ...) of vehicle i: '/uuv_<i>/<leaf>'."""
    return f'/{vehicle_name(i)}/{leaf}'


def parse_vehicle_topic(topic: str) -> tuple[int, str] | None:
    """
    '/uuv_3/odom' -> (3, 'odom'); None if ``topic`` is not '/uuv_<i>/<leaf>' with i >= 1.

    The inverse of :func:`vehicle_topic`: the index is written without leading zeros.
    """
    parts = topic.split('/')
    if len(parts) != 3 or parts[0] or not parts[2]:
        return None
    base = parts[1]
    if not base.startswith('uuv_') or not base[4:].isdigit() or base != f'uuv_{int(base[4:])}':
        return None
    i = int(base[4:])
    return (i, parts[2]) if i >= 1 else None


def recorded_topics(n: int, consensus: bool = False, ground_truth: bool = False,
                    navigation: bool = False, sensors: bool = False,
                    contacts: bool = False) -> list[tuple[str, str]]:
    """
    (topic, ROS 2 type) the recorder writes, in order; ``consensus``: the network's too.

    ``ground_truth``: /uuv_i/pose_gt; ``navigation``: /uuv_i/nav; ``sensors``: /uuv_i/imu,
    dvl and usbl instead of odom and accel; ``contacts``: /uuv_i/contacts (the
    range-and-bearing scans of ``content: path`` with safety on).
    """
    topics = [
        (PATH_TOPIC, 'nav_msgs/msg/Path'),
        (FORMATION_TOPIC, 'geometry_msgs/msg/PoseArray'),
        (CONFIG_TOPIC, 'std_msgs/msg/String'),
    ]
    for i in range(1, n + 1):
        topics += [
            (vehicle_topic(i, IMU), 'sensor_msgs/msg/Imu'),
            (vehicle_topic(i, DVL), 'geometry_msgs/msg/TwistWithCovarianceStamped'),
            (vehicle_topic(i, USBL), 'geometry_msgs/msg/PoseWithCovarianceStamped'),
        ] if sensors else [
            (vehicle_topic(i, ODOM), 'nav_msgs/msg/Odometry'),
            (vehicle_topic(i, ACCEL), 'geometry_msgs/msg/AccelStamped'),
        ]
        if ground_truth:
            topics.append((vehicle_topic(i, POSE_GT), 'nav_msgs/msg/Odometry'))
        if navigation:
            topics.append((vehicle_topic(i, NAV), 'nav_msgs/msg/Odometry'))
        topics += [
            (vehicle_topic(i, WRENCH), 'geometry_msgs/msg/WrenchStamped'),
            (vehicle_topic(i, WRENCH_APPLIED), 'geometry_msgs/msg/WrenchStamped'),
            (vehicle_topic(i, TRIGGER), 'diagnostic_msgs/msg/DiagnosticArray'),
        ]
        if consensus:
            topics += [
                (vehicle_topic(i, BROADCAST), 'nav_msgs/msg/Odometry'),
                (vehicle_topic(i, BROADCAST_TRIGGER), 'diagnostic_msgs/msg/DiagnosticArray'),
                (vehicle_topic(i, INBOX), 'nav_msgs/msg/Odometry'),
            ]
        if contacts:
            topics.append((vehicle_topic(i, CONTACTS), 'geometry_msgs/msg/PoseArray'))
    if consensus:
        topics.append((CHANNEL_LOG, 'diagnostic_msgs/msg/DiagnosticArray'))
    return topics
