"""The recorder's side of the flow control (uuv_bringup.record.flow), without ROS."""

from __future__ import annotations

import random
from types import SimpleNamespace

from uuv_bringup.record.flow import HEARTBEAT_S, Taken, TAKEN_EVERY_S
from uuv_msgs_py import cdr


class _Node:
    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def create_publisher(self, *_args):
        return SimpleNamespace(publish=self.sent.append)


def test_the_taken_stamp_is_the_minimum_over_the_streams():
    """Kept as the streams advance (in any order, with repeats), it equals min() each time."""
    rng = random.Random(25)
    for _ in range(100):
        taken = Taken(_Node(), rng.randint(1, 4))
        for _ in range(200):
            topic = rng.choice(taken.streams)
            taken.took(topic, taken.latest[topic] + rng.choice((-10, 0, 10, 20, 100)), 0.0)
            assert taken.taken_ns() == min(taken.latest.values())


def test_progress_at_most_every_taken_every_s_and_a_heartbeat():
    node = _Node()
    taken = Taken(node, 1)
    taken.tick(now=1.0)  # nothing taken yet: said so (time_ref 1 s)
    assert cdr.sync_from_cdr(node.sent[-1]) == (0, 1_000_000_000, 'recorder')
    for topic in taken.streams:
        taken.took(topic, 10_000_000, 1.0 + TAKEN_EVERY_S / 2)
    assert len(node.sent) == 1  # advanced, but within TAKEN_EVERY_S of the last report
    taken.tick(now=1.0 + TAKEN_EVERY_S)
    assert cdr.sync_from_cdr(node.sent[-1]) == (10_000_000, 0, 'recorder')
    taken.tick(now=1.0 + 2 * TAKEN_EVERY_S)  # not advanced: no report before the heartbeat
    assert len(node.sent) == 2
    taken.tick(now=1.0 + TAKEN_EVERY_S + HEARTBEAT_S)
    assert len(node.sent) == 3 and cdr.sync_from_cdr(node.sent[-1])[0] == 10_000_000
