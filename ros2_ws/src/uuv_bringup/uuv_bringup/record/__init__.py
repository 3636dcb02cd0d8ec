"""
The recorder node and the bag: reading, writing and repairing rosbag2 (MCAP) bags without ROS.

Modules: ``reader``, ``writer``, ``repair``, ``metadata`` (QoS profiles, custom_data),
``errors``; ``recorder_node`` (the only one that needs rclpy, not imported here).
"""

from uuv_bringup.record.errors import BagError, BagWriteError, one_line
from uuv_bringup.record.metadata import (custom_data, mark_suspect, qos_metadata, qos_profile,
                                         set_custom_data)
from uuv_bringup.record.reader import MCAP_MAGIC, RawBag, read_bag
from uuv_bringup.record.repair import repair_bag
from uuv_bringup.record.writer import BagWriter, CHUNK_SIZE, METADATA_VERSION

__all__ = [
    'BagError',
    'BagWriteError',
    'RawBag',
    'read_bag',
    'repair_bag',
    'BagWriter',
    'qos_profile',
    'qos_metadata',
    'one_line',
    'custom_data',
    'mark_suspect',
    'set_custom_data',
    'CHUNK_SIZE',
    'METADATA_VERSION',
    'MCAP_MAGIC',
]
