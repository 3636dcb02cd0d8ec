"""
rclpy message objects of the fleet's schemas (the builders beside the byte codec).

:mod:`uuv_msgs_py.cdr` documents the schemas and builds and reads their bytes
without ROS; this module builds and reads the same messages as rclpy objects,
for the latched topics published once and for tests that pin the codec to
rclpy's serializer.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from sensor_msgs.msg import TimeReference

from .cdr import (BROADCAST_KEYS, CHANNEL_KEYS, stamp_parts, SYNC_DONE, trigger_fields,
                  TRIGGER_KEYS)
from .cdr import quaternion_to_yaw as _yaw
from .cdr import yaw_to_quaternion
from .names import base_frame, vehicle_name, WORLD_FRAME

__all__ = [
    'to_time',
    'stamp_ns',
    'quaternion_to_yaw',
    'odometry',
    'odometry_arrays',
    'accel',
    'accel_array',
    'wrench',
    'wrench_array',
    'trigger_event',
    'path_message',
    'path_arrays',
    'formation_message',
    'formation_offsets',
    'sync_message',
]


def to_time(t_s: float) -> Time:
    """builtin_interfaces/Time of t_s (s), rounded to the nanosecond."""
    sec, nsec = stamp_parts(t_s)
    return Time(sec=sec, nanosec=nsec)


def stamp_ns(stamp) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def quaternion_to_yaw(q) -> float:
    """Yaw (rad) of a geometry_msgs/Quaternion."""
    return _yaw(q.x, q.y, q.z, q.w)


def odometry(i: int, t_s: float, eta, nu) -> Odometry:
    m = Odometry()
    m.header.stamp = to_time(t_s)
    m.header.frame_id = WORLD_FRAME
    m.child_frame_id = base_frame(i)
    p = m.pose.pose
    p.position.x, p.position.y = float(eta[0]), float(eta[1])
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = yaw_to_quaternion(
        float(eta[2])
    )
    m.twist.twist.linear.x, m.twist.twist.linear.y = float(nu[0]), float(nu[1])
    m.twist.twist.angular.z = float(nu[2])
    return m


def odometry_arrays(m: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """(eta, nu); yaw in (-pi, pi]."""
    p = m.pose.pose
    eta = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])
    tw = m.twist.twist
    return eta, np.array([tw.linear.x, tw.linear.y, tw.angular.z])


def _planar(msg, group: str, lin: str, ang: str, i: int, t_s: float, xyz):
    """Fill a stamped planar pair: header (vehicle i's body frame, t_s), lin.x/y and ang.z."""
    msg.header.stamp = to_time(t_s)
    msg.header.frame_id = base_frame(i)
    body = getattr(msg, group)
    getattr(body, lin).x, getattr(body, lin).y = float(xyz[0]), float(xyz[1])
    getattr(body, ang).z = float(xyz[2])
    return msg


def _planar_array(linear, angular) -> np.ndarray:
    return np.array([linear.x, linear.y, angular.z])


def accel(i: int, t_s: float, a_b) -> AccelStamped:
    """Build the AccelStamped of vehicle i: a_b = [ax, ay (m/s^2, body), r_dot (rad/s^2)]."""
    return _planar(AccelStamped(), 'accel', 'linear', 'angular', i, t_s, a_b)


def accel_array(m: AccelStamped) -> np.ndarray:
    return _planar_array(m.accel.linear, m.accel.angular)


def wrench(i: int, t_s: float, tau) -> WrenchStamped:
    """Build the WrenchStamped of vehicle i: tau = [X, Y (N, body), N (N m)]."""
    return _planar(WrenchStamped(), 'wrench', 'force', 'torque', i, t_s, tau)


def wrench_array(m: WrenchStamped) -> np.ndarray:
    return _planar_array(m.wrench.force, m.wrench.torque)


def _vehicle_event(i: int, t_s: float, leaf: str, message: str, keys, vals) -> DiagnosticArray:
    """Return one OK status ``uuv_i/<leaf>`` with key/value pairs, stamped t_s, frame base_link."""
    name = vehicle_name(i)
    st = DiagnosticStatus()
    st.level = DiagnosticStatus.OK
    st.name = f'{name}/{leaf}'
    st.hardware_id = name
    st.message = message
    st.values = [KeyValue(key=k, value=str(v)) for k, v in zip(keys, vals)]
    m = DiagnosticArray()
    m.header.stamp = to_time(t_s)
    m.header.frame_id = base_frame(i)
    m.status = [st]
    return m


def trigger_event(
    i: int,
    t_s: float,
    index: int,
    chi: float,
    L: float,
    inter_event_s: float,
    e0_norm: float,
    cause: str,
) -> DiagnosticArray:
    message, vals = trigger_fields(index, t_s, chi, L, inter_event_s, e0_norm, cause)
    return _vehicle_event(i, t_s, 'trigger', message, TRIGGER_KEYS, vals)


def broadcast_event(i: int, t_s: float, seq: int, drift_m: float, threshold_m: float,
                    cause: str) -> DiagnosticArray:
    """Return a broadcast trigger event of vehicle i (keys cdr.BROADCAST_KEYS)."""
    vals = (seq, f'{t_s:.6f}', f'{drift_m:.9g}', f'{threshold_m:.9g}', cause)
    return _vehicle_event(
        i, t_s, 'broadcast_trigger',
        f'broadcast {seq} at t={t_s:.3f} s: {cause} '
        f'(drift={drift_m:.4g} m, threshold={threshold_m:.4g} m)', BROADCAST_KEYS, vals)


def channel_log(t_s: float, outcomes) -> DiagnosticArray:
    """
    Return the channel's accounting of the receptions resolved at t_s (cdr.CHANNEL_KEYS).

    ``outcomes``: uuv_plant.channel.Outcome-like objects (sender, receiver, seq, t_send_ns,
    t_end_ns, t_delivered_ns (-1: not delivered), range_m, outcome).
    """
    m = DiagnosticArray()
    m.header.stamp = to_time(t_s)
    m.header.frame_id = WORLD_FRAME
    for o in outcomes:
        st = DiagnosticStatus()
        st.level = DiagnosticStatus.OK if o.outcome == 'delivered' else DiagnosticStatus.WARN
        st.name = 'channel'
        st.hardware_id = vehicle_name(o.receiver)
        st.message = f'{vehicle_name(o.sender)} -> {vehicle_name(o.receiver)}: {o.outcome}'
        deliv = 'nan' if o.t_delivered_ns < 0 else f'{o.t_delivered_ns * 1e-9:.9f}'
        vals = (o.sender, o.receiver, o.seq, f'{o.t_send_ns * 1e-9:.9f}',
                f'{o.t_end_ns * 1e-9:.9f}', deliv, f'{o.range_m:.6f}', o.outcome)
        st.values = [KeyValue(key=k, value=str(v)) for k, v in zip(CHANNEL_KEYS, vals)]
        m.status.append(st)
    return m


def path_message(times_s, poses, t0_s: float = 0.0) -> Path:
    """nav_msgs/Path in ``world``; pose k stamped t0 + times[k] (the time parametrisation)."""
    m = Path()
    m.header.stamp = to_time(t0_s)
    m.header.frame_id = WORLD_FRAME
    out = []
    for t, (x, y, psi) in zip(times_s, poses):
        ps = PoseStamped()
        ps.header.stamp = to_time(t0_s + float(t))
        ps.header.frame_id = WORLD_FRAME
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        (
            ps.pose.orientation.x,
            ps.pose.orientation.y,
            ps.pose.orientation.z,
            ps.pose.orientation.w,
        ) = yaw_to_quaternion(float(psi))
        out.append(ps)
    m.poses = out
    return m


def path_arrays(m) -> tuple[np.ndarray, np.ndarray]:
    """Return (times (K,), poses (K, 3)) from a Path (rclpy or rosbags message)."""
    t = np.array([p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in m.poses])
    poses = np.array(
        [
            [p.pose.position.x, p.pose.position.y, quaternion_to_yaw(p.pose.orientation)]
            for p in m.poses
        ]
    )
    return t, poses.reshape(-1, 3)


def formation_message(offsets) -> PoseArray:
    """geometry_msgs/PoseArray in ``world``: poses[i-1] is the offset of uuv_i (x, y, yaw)."""
    m = PoseArray()
    m.header.frame_id = WORLD_FRAME
    out = []
    for dx, dy, dpsi in offsets:
        p = Pose()
        p.position.x, p.position.y = float(dx), float(dy)
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = yaw_to_quaternion(
            float(dpsi)
        )
        out.append(p)
    m.poses = out
    return m


def formation_offsets(m) -> np.ndarray:
    return np.array(
        [[p.position.x, p.position.y, quaternion_to_yaw(p.orientation)] for p in m.poses]
    ).reshape(-1, 3)


def sync_message(
    i: int, t_s: float, last_wrench_t_s: float, source: str = SYNC_DONE
) -> TimeReference:
    m = TimeReference()
    m.header.stamp = to_time(t_s)
    m.header.frame_id = vehicle_name(i)
    m.time_ref = to_time(last_wrench_t_s)
    m.source = source
    return m
