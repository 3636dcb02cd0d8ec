"""
The range-and-bearing sensor's scan on the wire: ``/uuv_i/contacts`` (geometry_msgs/PoseArray).

The channel node takes the scan on the true positions (uuv_plant.range_sensor); each vehicle
gets its own: one pose per vehicle seen, position (r cos b, r sin b, 0) in its body frame
(FLU, header.frame_id ``uuv_i/base_link``), identity orientation (a sonar sees no heading),
stamped at the scan. Contacts carry no identity.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Pose, PoseArray

from .messages import to_time
from .names import base_frame

__all__ = ['contacts_message', 'contacts_readings', 'scanned']


def contacts_message(i: int, t_s: float, readings) -> PoseArray:
    """Return vehicle i's scan (``[(j, range_m, bearing_rad), ...]``) as a PoseArray."""
    m = PoseArray()
    m.header.stamp = to_time(t_s)
    m.header.frame_id = base_frame(i)
    for _, r, b in readings:
        pose = Pose()
        pose.position.x, pose.position.y = r * math.cos(b), r * math.sin(b)
        m.poses.append(pose)
    return m


def contacts_readings(m: PoseArray) -> list[tuple[int, float, float]]:
    """Return the (0, range_m, bearing_rad) of a scan's contacts (the sender is not seen)."""
    return [(0, math.hypot(p.position.x, p.position.y),
             math.atan2(p.position.y, p.position.x)) for p in m.poses]


def scanned(communication, safety) -> bool:
    """Return True if the mission has the sensor: ``content: path`` and safety enabled."""
    return (communication is not None and communication.broadcast.content == 'path'
            and safety is not None and safety.enabled)
