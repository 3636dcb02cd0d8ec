"""
The recorder's side of the flow control: what it has taken, told to the plant.

The recorder publishes on ``/recorder/taken`` (:data:`uuv_msgs_py.names.RECORDER_TAKEN`,
sensor_msgs/TimeReference, not recorded, one publisher) the newest simulated stamp it has
written of every per-sample stream (the minimum over odom and accel of each vehicle): when it
advances, at most every :data:`TAKEN_EVERY_S`, and every :data:`HEARTBEAT_S` anyway (so the
plant tells a silent recorder from a slow one). In lockstep the plant runs at most a bounded
number of samples ahead of it (uuv_plant.recorder_flow), so a paused recorder pauses the
mission and its history never overflows (docs/faults.md, "Flow control").
"""

from __future__ import annotations

import time

from sensor_msgs.msg import TimeReference
from uuv_msgs_py import cdr, names, qos

__all__ = ['TAKEN_EVERY_S', 'HEARTBEAT_S', 'Taken']

TAKEN_EVERY_S = 0.01
"""Wall seconds between two reports of progress (at RTF 5 and 100 Hz: 5 samples)."""
HEARTBEAT_S = 0.5
"""Wall seconds between two reports when nothing advances."""
SOURCE = 'recorder'
"""The reports' ``source``."""
_NS_PER_S = 1_000_000_000


class Taken:
    """What the recorder has taken of the per-sample streams, and its publisher."""

    def __init__(self, node, n: int, sensors: bool = False) -> None:
        """``sensors``: the per-sample stream is /uuv_i/imu, not odom and accel."""
        leaves = (names.IMU,) if sensors else (names.ODOM, names.ACCEL)
        self.streams = [names.vehicle_topic(i, leaf) for i in range(1, n + 1) for leaf in leaves]
        self.latest = dict.fromkeys(self.streams, -1)
        # The minimum over the streams and how many are at it, kept as they advance (a sample
        # advances every stream; the minimum moves once the last of them has).
        self._min, self._at_min = -1, len(self.latest)
        self.pub = node.create_publisher(TimeReference, names.RECORDER_TAKEN, qos.CONTROL)
        self.sent_ns = None
        self.sent_wall = 0.0
        self.step: dict[str, int] = {}  # the least step between two stamps of a stream (ns)
        self.gaps: dict[str, list[tuple[int, int]]] = {}  # (before, after) of each hole

    def lost(self) -> dict[str, dict]:
        """Return stream -> {'lost': samples missing, 'holes': [[from_s, to_s], ...]}."""
        out = {}
        for topic, gaps in sorted(self.gaps.items()):
            dt = self.step[topic]
            n = sum(int(round((b - a) / dt)) - 1 for a, b in gaps)
            if n > 0:
                out[topic] = {'lost': n, 'holes': [[round((a + dt) * 1e-9, 6),
                                                    round((b - dt) * 1e-9, 6)] for a, b in gaps]}
        return out

    def took(self, topic: str, t_ns: int, now: float) -> None:
        """Note a message of ``topic`` stamped ``t_ns`` written; report if due."""
        if topic in self.latest and t_ns > self.latest[topic]:
            prev = self.latest[topic]
            if prev >= 0:
                step = t_ns - prev
                least = self.step.get(topic)
                if least is None or step < least:
                    self.step[topic] = step
                if least is not None and step > 1.5 * least:  # samples missing in between
                    self.gaps.setdefault(topic, []).append((prev, t_ns))
            self.latest[topic] = t_ns
            if prev == self._min:
                self._at_min -= 1
                if self._at_min == 0:
                    self._min = min(self.latest.values())
                    self._at_min = sum(1 for v in self.latest.values() if v == self._min)
            if now - self.sent_wall >= TAKEN_EVERY_S:
                self.tick(now)

    def taken_ns(self) -> int:
        """Return the newest stamp taken of every stream (-1: some stream has none yet)."""
        return self._min

    def tick(self, now: float | None = None) -> None:
        """Publish the progress if it advanced (at most every TAKEN_EVERY_S) or the heartbeat."""
        now = time.monotonic() if now is None else now
        since = now - self.sent_wall
        if since < TAKEN_EVERY_S:
            return
        t = self.taken_ns()
        if t == self.sent_ns and since < HEARTBEAT_S:
            return
        # sec 1 in time_ref: nothing taken yet (the stamp is then 0).
        self.pub.publish(cdr.time_reference_cdr(max(t, 0), '', 0 if t >= 0 else _NS_PER_S,
                                                SOURCE))
        self.sent_ns, self.sent_wall = t, now
