"""
A controller node's coordinated path following (``communication.broadcast.content: path``).

The vehicle's :class:`~uuv_ft_controller.path_consensus.CoordinatedPathFollowing` and
:class:`~uuv_ft_controller.path_consensus.PathBroadcastTrigger`, built from its slice exactly
as the batch core builds them from the scenario (uuv_bringup.sim.path_network), and the wire
forms of what it sends and hears (docs/consensus.md, "Through the graph"):

* ``broadcast`` / ``inbox``: nav_msgs/Odometry carrying a :class:`PathFrame` with the values
  the 29-byte modem frame holds (the quantised frame): header.stamp the sample (the channel
  times the frame from it; the frame's ms stamp is its rounding), child_frame_id the sender's
  base frame, pose the sender's (x, y, psi), twist.twist.linear (gamma s, pace, change pace),
  twist.twist.angular (change t_apply s, change version, seq mod 256). A receiver decodes
  exactly the frame the batch core hands over.
* ``contacts``: geometry_msgs/PoseArray, the range-and-bearing scan the channel node takes on
  the true positions (uuv_plant.channel_node): one position per vehicle seen, in the body
  frame (r cos b, r sin b); the vehicle places it in the world with its own estimate of its
  pose at the scan (:func:`to_world`, the formula of uuv_plant.range_sensor, which a
  controller may not import).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from uuv_msgs_py import cdr, names, qos
from uuv_msgs_py.contacts import contacts_readings
from uuv_msgs_py.coordination import CoordinationSpec
from uuv_msgs_py.schema import MissionError

from .path_consensus import (CoordinatedPathFollowing, PaceKnowledge, PathBroadcastTrigger,
                             PathFrame)
from .slice import ControllerSlice

__all__ = ['NodePath', 'path_scheme', 'frame_to_odometry', 'frame_from_odometry',
           'to_world']


def path_scheme(sl: ControllerSlice) -> tuple[CoordinatedPathFollowing, PathBroadcastTrigger]:
    """Return vehicle ``sl.vehicle``'s error source and broadcast trigger from its slice."""
    if sl.reference is None:
        raise MissionError(f'slice of uuv_{sl.vehicle}: content path needs the path '
                           '(reference); allowed a slice written by the launcher')
    spec, b = sl.coordination or CoordinationSpec(), sl.pinning_gain
    pace = PaceKnowledge([g for g in sl.speed_profile if g.announced],
                         [g for g in sl.speed_profile if not g.announced] if b > 0 else (),
                         spec.pace_lead_s)
    source = CoordinatedPathFollowing(
        sl.vehicle, sl.reference, np.array(sl.offset), [(j, a) for j, a, _ in sl.neighbours],
        b, pace, spec, sl.sample_period_s, sl.formation_frame, sl.safety)
    trigger = PathBroadcastTrigger(spec, sl.channel, sl.vehicle, sl.team_size,
                                   sl.sample_period_s, sl.reference.speed_mps, sl.listeners)
    return source, trigger


def frame_to_odometry(frame: PathFrame, stamp_ns: int) -> Odometry:
    """Return the Odometry that carries ``frame`` (module docstring), stamped at the sample."""
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    m.header.frame_id = names.WORLD_FRAME
    m.child_frame_id = names.base_frame(frame.sender)
    m.pose.pose.position.x, m.pose.pose.position.y = float(frame.x), float(frame.y)
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = cdr.yaw_to_quaternion(frame.psi)
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    lin.x, lin.y, lin.z = float(frame.gamma), float(frame.pace), float(frame.change_pace)
    ang.x, ang.y, ang.z = float(frame.t_apply_s), float(frame.version), float(frame.seq % 256)
    return m


def frame_from_odometry(m: Odometry) -> PathFrame:
    """Return the frame an Odometry carries (ValueError: not a vehicle's, or not finite)."""
    sender = names.vehicle_index(m.child_frame_id)
    stamp_ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    p, o = m.pose.pose.position, m.pose.pose.orientation
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    values = (p.x, p.y, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
    if not all(math.isfinite(v) and abs(v) < 1e9 for v in values):
        raise ValueError(f'non-finite or absurd path frame {values}')
    frame = PathFrame(sender, int(ang.z), round(stamp_ns * 1e-6) / 1e3, lin.x, lin.y,
                      int(ang.y), ang.x, lin.z, p.x, p.y,
                      cdr.quaternion_to_yaw(o.x, o.y, o.z, o.w))
    return frame.quantised()


def to_world(eta_i, readings) -> list[np.ndarray]:
    """Return the world positions of ``readings`` seen from (an estimate of) ``eta_i``."""
    x, y, psi = (float(v) for v in np.asarray(eta_i, dtype=float).reshape(3))
    return [np.array([x + r * np.cos(psi + b), y + r * np.sin(psi + b)])
            for _, r, b in readings]


class NodePath:
    """The path scheme of one controller node (module docstring); the node publishes."""

    def __init__(self, node, sl: ControllerSlice) -> None:
        self.node = node
        self.source, self.trigger = path_scheme(sl)
        self.speed = sl.reference.speed_mps
        self.contacts_taken = 0
        # The pose estimate of the last sample (the node calls speak at every sample): the
        # scan of that sample, which arrives before the next one, is placed with it.
        self._eta = None
        if sl.safety is not None and sl.safety.enabled:
            node.create_subscription(PoseArray, names.CONTACTS, self._on_contacts, qos.CONTROL,
                                     raw=True,
                                     event_callbacks=node.guard.callbacks(names.CONTACTS))

    def speak(self, k: int, stamp_ns: int, eta) -> tuple[bytes, float, str] | None:
        """Return (serialized Odometry, drift m, cause) of the frame sent at sample k, or None."""
        src, trig = self.source, self.trigger
        self._eta = np.asarray(eta, dtype=float)
        W = src.pace.integral
        t = k * trig.dt
        drift = self.speed * abs(trig.last.gamma + W(t) - W(trig.last.stamp_s) - src.gamma_t)
        before = dict(trig.causes)
        frame = trig.speak(k, src, eta)
        if frame is None:
            return None
        cause = next(c for c, m in trig.causes.items() if m != before.get(c, 0))
        return serialize_message(frame_to_odometry(frame, stamp_ns)), drift, cause

    def take_frame(self, data: bytes) -> tuple[int, int]:
        """Return (stamp ns, sender if the frame was news, else 0) of an inbox message."""
        m = deserialize_message(data, Odometry)
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        try:
            frame = frame_from_odometry(m)
        except ValueError as err:
            self.node._reject('inbox message', stamp, str(err))
            return stamp, 0
        return stamp, frame.sender if self.source.receive(frame) else 0

    def _on_contacts(self, data: bytes) -> None:
        m = deserialize_message(data, PoseArray)
        readings = contacts_readings(m)
        node = self.node
        if not all(math.isfinite(r) and math.isfinite(b) for _, r, b in readings):
            node._reject('contacts', m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                         f'{readings}')
        elif self._eta is not None:
            self.source.sensed = to_world(self._eta, readings)
        self.contacts_taken += 1
        if node.lockstep:  # the plant waits for every message of the channel to be taken
            stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            node.sync_pub.publish(cdr.sync_cdr(node.i, stamp, float(node.channel_taken),
                                               cdr.SYNC_INBOX))

    def report(self) -> dict:
        """Broadcast causes, how often the safety filter acted, gamma at the end."""
        safe = self.source.safe
        return {'causes': dict(self.trigger.causes), 'gamma': self.source.gamma,
                'contacts_taken': self.contacts_taken,
                'safety_acted': None if safe is None else safe.acted,
                'safety_samples': None if safe is None else safe.samples}
