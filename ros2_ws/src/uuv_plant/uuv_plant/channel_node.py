"""
Channel node (``/channel``): the acoustic water between the vehicles, part of the world.

It subscribes every vehicle's ``/uuv_i/broadcast`` and hands each frame to
:class:`uuv_plant.channel.AcousticChannel` with the vehicles' true positions at the
send (ranges, hence delays and losses); what the channel delivers it republishes,
byte for byte, on the receivers' ``/uuv_j/inbox``, and it logs every resolved
reception on ``/channel/log``. A controller hears of another vehicle by no other path.

It runs in the plant's process, with the plant's executor: the plant owns the clock and
the true positions, and lockstep needs the channel's deliveries inside the sample
sequence. The plant node calls :meth:`ChannelNode.deliver` with k + 1 after the
controllers have acknowledged sample k (and the broadcasts they claimed have arrived
here), so every delivery due at or before t_{k+1} reaches its controller before step
k + 1; in lockstep it then waits for the controllers' inbox receipts.

With ``content: path`` and safety on it hosts the range-and-bearing sensor too
(uuv_plant.range_sensor, on the true positions): the scan of sample k goes out with the
deliveries due by k + 1, on each vehicle's ``/uuv_i/contacts`` (uuv_msgs_py.contacts), in the
order of the batch core (the scan after the broadcasts of k, before step k + 1).
"""

from __future__ import annotations

from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from uuv_msgs_py import cdr, messages, names, qos
from uuv_msgs_py.comms import CommSpec
from uuv_msgs_py.contacts import contacts_message, scanned

from .channel import AcousticChannel
from .range_sensor import RangeBearingSensor

__all__ = ['ChannelNode']


class ChannelNode(Node):
    """The channel of a mission with ``communication`` (module docstring)."""

    def __init__(self, comm: CommSpec, sample_period_s: float,
                 positions: Callable[[], np.ndarray], guard=None, safety=None) -> None:
        """
        ``guard``: the plant's StreamGuard (runguard), which watches the broadcasts too.

        ``safety``: the mission's SafetySpec (uuv_msgs_py.coordination; None: no sensor).
        """
        super().__init__('channel', parameter_overrides=[Parameter('use_sim_time', value=False)])
        self.comm = comm
        self.n = comm.n_vehicles
        self.dt_ns = int(round(sample_period_s * 1e9))
        self.positions = positions
        self.channel = AcousticChannel(
            comm.channel, self.n, {j: comm.listeners(j) for j in range(1, self.n + 1)},
            self.dt_ns)
        self.received = [0] * self.n  # broadcasts taken from each vehicle (= its last seq)
        self.refused = [0] * self.n
        self.inbox_sent = [0] * self.n  # inbox messages published to each vehicle
        self.inbox_pubs = []
        for i in range(1, self.n + 1):
            topic = names.vehicle_topic(i, names.BROADCAST)
            self.create_subscription(Odometry, topic,
                                     lambda m, j=i: self._on_broadcast(j, m), qos.CONTROL,
                                     raw=True, event_callbacks=None if guard is None
                                     else guard.callbacks(topic))
            self.inbox_pubs.append(self.create_publisher(
                Odometry, names.vehicle_topic(i, names.INBOX), qos.CONTROL))
        self.log_pub = self.create_publisher(DiagnosticArray, names.CHANNEL_LOG, qos.CONTROL)
        self.logged = 0  # receptions published on /channel/log
        self.log_messages = 0  # messages published on /channel/log (a sample's receptions each)
        sf = safety
        self.sensor = (None if not scanned(comm, sf) else RangeBearingSensor(
            sf.sensing_range_m, sf.sensor_rate_hz, sf.range_noise_m, sf.bearing_noise_rad,
            sample_period_s, sf.seed))
        self.contacts_pubs = [] if self.sensor is None else [
            self.create_publisher(PoseArray, names.vehicle_topic(i, names.CONTACTS),
                                  qos.CONTROL) for i in range(1, self.n + 1)]
        self.contacts_sent = [0] * self.n  # scans published to each vehicle

    def _on_broadcast(self, i: int, data: bytes) -> None:
        stamp, _, _ = cdr.odometry_from_cdr(data)
        self.received[i - 1] += 1
        k = int(round(stamp / self.dt_ns))
        if not self.channel.send(i, self.received[i - 1], k, self.positions(), bytes(data)):
            self.refused[i - 1] += 1
            self.get_logger().warning(
                f'{names.vehicle_name(i)} broadcast at t={stamp * 1e-9:.3f} s outside what the '
                f'medium access allows ({self.comm.channel.access}): not transmitted')

    def deliver(self, k: int) -> None:
        """Publish every delivery due by sample k on its inbox (and scan k - 1); log."""
        if self.sensor is not None and k >= 1 and self.sensor.due(k - 1):
            t = (k - 1) * self.dt_ns * 1e-9
            for i, readings in enumerate(self.sensor.scan(k - 1, self.positions())):
                self.contacts_pubs[i].publish(contacts_message(i + 1, t, readings))
                self.contacts_sent[i] += 1
        for receiver, _sender, _seq, payload in self.channel.deliver_due(k):
            self.inbox_pubs[receiver - 1].publish(payload)
            self.inbox_sent[receiver - 1] += 1
        new = self.channel.outcomes
        if new:
            self.log_pub.publish(messages.channel_log(k * self.dt_ns * 1e-9, new))
            self.logged += len(new)
            self.log_messages += 1
            # Logged, so dropped: memory does not grow with the run (the counts live in
            # channel.stats()).
            self.channel.outcomes = []

    def owed(self, j: int) -> int:
        """Return the messages published to vehicle j + 1 (inbox and contacts): its receipts."""
        return self.inbox_sent[j] + self.contacts_sent[j]

    def subscribers_matched(self, record: bool) -> bool:
        need = 2 if record else 1
        return (all(p.get_subscription_count() >= need
                    for p in self.inbox_pubs + self.contacts_pubs)
                and self.log_pub.get_subscription_count() >= (1 if record else 0))

    def report(self) -> dict:
        stats = self.channel.stats()
        return {
            'node': '/channel',
            'channel': self.comm.channel.to_dict(),
            'airtime_s': self.comm.channel.airtime_s,
            'logged_receptions': self.logged,
            'published': {names.CHANNEL_LOG: self.log_messages,
                          **{names.vehicle_topic(i, names.INBOX): self.inbox_sent[i - 1]
                             for i in range(1, self.n + 1)},
                          **{names.vehicle_topic(i, names.CONTACTS): self.contacts_sent[i - 1]
                             for i in range(1, self.n + 1) if self.sensor is not None}},
            'vehicles': {names.vehicle_name(i): {
                **stats.get(i, {}), 'inbox_sent': self.inbox_sent[i - 1],
                **({} if self.sensor is None else {'contacts_sent': self.contacts_sent[i - 1]})}
                for i in range(1, self.n + 1)},
        }
