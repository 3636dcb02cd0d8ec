"""
A controller node's coordinated path following (``communication.broadcast.content: path``).

The vehicle's :class:`~uuv_ft_controller.path_consensus.CoordinatedPathFollowing` and
:class:`~uuv_ft_controller.path_consensus.PathBroadcastTrigger`, built from its slice exactly
as the batch core builds them from the scenario (uuv_bringup.sim.path_network), and the wire
forms of what it sends and hears (docs/consensus.md, "Through the graph"):

* ``broadcast`` / ``inbox``: nav_msgs/Odometry carrying a :class:`PathFrame` with the values
  the modem frame holds (the quantised frame): header.stamp the sample (the channel times
  the frame from it), child_frame_id the sender's base frame, pose.position the sender's
  (x, y), and the frame's fields in :class:`PathFrame` order as the first entries of
  pose.covariance (not a covariance: the frame, whatever fields it has; twist zero). A
  receiver decodes exactly the frame the batch core hands over.
* ``contacts``: geometry_msgs/PoseArray, the range-and-bearing scan the channel node takes on
  the true positions (uuv_plant.channel_node): one position per vehicle seen, in the body
  frame (r cos b, r sin b); the vehicle places it in the world with its own estimate of its
  pose at the scan (``uuv_msgs_py.coordination.readings_to_world``, the formula the plant's
  sensor model and the batch core use too).
"""

from __future__ import annotations

from dataclasses import fields
import math

from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from uuv_msgs_py import cdr, names, qos
from uuv_msgs_py.contacts import contacts_readings
from uuv_msgs_py.coordination import CoordinationSpec
from uuv_msgs_py.coordination import readings_to_world as to_world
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


_FIELDS = tuple((f.name, f.type in ('int', int)) for f in fields(PathFrame))
"""The frame's fields in order, and whether each is an integer (the wire carries float64)."""


def frame_to_odometry(frame: PathFrame, stamp_ns: int) -> Odometry:
    """Return the Odometry that carries ``frame`` (module docstring), stamped at the sample."""
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    m.header.frame_id = names.WORLD_FRAME
    m.child_frame_id = names.base_frame(frame.sender)
    m.pose.pose.position.x, m.pose.pose.position.y = float(frame.x), float(frame.y)
    cov = [0.0] * 36
    for k, (name, _) in enumerate(_FIELDS):
        cov[k] = float(getattr(frame, name))
    m.pose.covariance = cov
    return m


def frame_from_odometry(m: Odometry) -> PathFrame:
    """Return the frame an Odometry carries (ValueError: not a vehicle's, or not finite)."""
    sender = names.vehicle_index(m.child_frame_id)
    values = [float(v) for v in m.pose.covariance[:len(_FIELDS)]]
    if not all(math.isfinite(v) and abs(v) < 1e9 for v in values):
        raise ValueError(f'non-finite or absurd path frame {values}')
    kw = {name: int(round(v)) if is_int else v for (name, is_int), v in zip(_FIELDS, values)}
    if kw['sender'] != sender:
        raise ValueError(f"path frame of uuv_{kw['sender']} sent as {m.child_frame_id}")
    return PathFrame(**kw).quantised()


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
