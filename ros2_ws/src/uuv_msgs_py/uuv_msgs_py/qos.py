"""QoS profiles chosen on purpose (rclpy needed)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['CONTROL', 'LATCHED', 'LATEST', 'SENSOR']

DEPTH = 1000
"""History depth of the streaming topics: 10 s of samples at 100 Hz.

KEEP_ALL would also lose nothing, but Fast DDS then blocks ``publish`` while
unacknowledged samples pile up (measured: the lockstep graph ran 10x slower);
with KEEP_LAST a sample is lost only if a reader falls 1000 samples behind,
which lockstep excludes."""

CONTROL = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Wrench, trigger and sync: reliable."""

SENSOR = CONTROL
"""Odometry and acceleration: reliable too, so the recorder and lockstep see every sample."""

LATEST = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""A real-time controller's odometry and acceleration: only the newest sample waits.

A controller that falls behind the wall clock then skips to the latest sample instead of
working through a backlog of stale ones (the recorder still subscribes with SENSOR and
gets every sample; the plant counts the samples a controller never acknowledged)."""

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Path, formation offsets and mission config: sent once, delivered to late joiners."""
