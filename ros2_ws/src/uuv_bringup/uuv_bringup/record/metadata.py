"""
rosbag2 metadata: offered QoS profiles in metadata.yaml's layout, ``custom_data``, the type store.

The layouts are rosbag2's (metadata version 9); docs/bags.md says what a bag holds.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Mapping, Sequence

from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import get_typestore, Stores
import yaml

__all__ = [
    'qos_profile',
    'qos_metadata',
    'qos_of_channel',
    'custom_data',
    'mark_suspect',
    'set_custom_data',
    'jazzy_typestore',
    'dump_yaml',
]


@functools.lru_cache(maxsize=1)
def jazzy_typestore():
    """Return the ROS 2 Jazzy type store (the message definitions of the bag's schemas)."""
    return get_typestore(Stores.ROS2_JAZZY)


def qos_profile(
    history: str,
    depth: int,
    reliability: str,
    durability: str,
    *,
    liveliness: str = 'system_default',
    deadline_ns: int = 0,
    lifespan_ns: int = 0,
    liveliness_lease_duration_ns: int = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """
    One offered QoS profile in the layout of rosbag2 metadata version 9.

    Policies by their rmw names in lower case (``keep_last``, ``reliable``,
    ``transient_local``, ``system_default``, ...); durations in ns, 0 = the rmw default.
    """

    def duration(ns: int) -> dict[str, int]:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}

    return {
        'history': history,
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': duration(deadline_ns),
        'lifespan': duration(lifespan_ns),
        'liveliness': liveliness,
        'liveliness_lease_duration': duration(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def dump_yaml(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=False, width=1 << 16)


def qos_metadata(profiles: Sequence[Mapping[str, Any]] | str = ()) -> tuple[list[dict], str]:
    """
    (metadata.yaml list, MCAP channel text) of the offered QoS profiles of one topic.

    ``profiles``: mappings as :func:`qos_profile` returns, or their YAML text (version 8 or
    9). Both results are normalised through rosbags' own parser, so AnyReader reads the
    same profiles from metadata.yaml and from the channel and matches the two. Raises
    KeyError on an unknown policy name, ValueError on unreadable YAML text.
    """
    normal = dump_qos_v9(parse_qos(profiles if isinstance(profiles, str) else list(profiles)))
    return normal, dump_yaml(normal).strip()


def qos_of_channel(text: str) -> list[dict]:
    """Return the profiles of an MCAP channel's ``offered_qos_profiles`` text; [] if unreadable."""
    try:
        return qos_metadata(text)[0] if text else []
    except (ValueError, KeyError, TypeError, AttributeError):
        return []


def custom_data(bag: str | Path) -> dict[str, str]:
    """Return the ``custom_data`` of a rosbag2 folder's metadata.yaml ({} if none or no file)."""
    try:
        info = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
        data = info['rosbag2_bagfile_information'].get('custom_data')
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}


def set_custom_data(bag: str | Path, key: str, value: str) -> bool:
    """
    Set ``custom_data[key] = value`` in a closed bag's metadata.yaml (atomically: a new file).

    Returns False if the bag has no metadata.yaml (a killed recorder's) or it cannot be
    rewritten. The rest of the file is kept as it was (rosbags reads it the same).
    """
    path = Path(bag) / 'metadata.yaml'
    try:
        doc = yaml.safe_load(path.read_text())
        info = doc['rosbag2_bagfile_information']
        data = dict(info.get('custom_data') or {})
        data[key] = value
        info['custom_data'] = data
        tmp = path.with_name('metadata.yaml.tmp')
        tmp.write_text(dump_yaml(doc))
        tmp.replace(path)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return False
    return True


def mark_suspect(bag: str | Path, why: str) -> bool:
    """
    Mark a closed bag suspect: ``custom_data.suspect = why`` in its metadata.yaml (atomically).

    Replaces an earlier mark (the launcher's line names the foreign publisher best). Returns
    False if the bag has no metadata.yaml (a killed recorder's: nothing to mark) or it cannot
    be rewritten.
    """
    return set_custom_data(bag, 'suspect', ' '.join(str(why).split()))
