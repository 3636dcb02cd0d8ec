"""
The Fast DDS profile of the project's processes: a participant lease longer than any stall.

Fast DDS drops a participant silent for its lease (20 s by default) and matches it again when
it comes back; what a volatile writer had in flight is then not sent again, and the
backstop saw the re-match as a second publisher (issue 21). The project detects dead nodes
itself (the plant's ``ack_timeout_s``, the launcher's ``--recorder-timeout``), so its
processes run with a lease that outlasts both: :func:`apply` (called by
``lifecycle.run_node`` before ``rclpy.init``) writes a default participant profile with
``leaseDuration`` = ``UUV_DDS_LEASE_S`` (:data:`LEASE_ENV`; the launcher sets it, default
:data:`DEFAULT_LEASE_S`) and points ``FASTRTPS_DEFAULT_PROFILES_FILE`` at it (the variable
Fast DDS 2.14 reads). A profile the user gives (that variable, or Fast DDS 3's
``FASTDDS_DEFAULT_PROFILES_FILE``, already set) is left alone.

Test setting: ``UUV_DDS_HEARTBEAT_S`` (:data:`HEARTBEAT_ENV`) adds a default writer profile with
that heartbeat period. Fast DDS's readers acknowledge at the writers' heartbeat (3 s by
default), so the end of a run waits about 2.7 s for the last acknowledgements; the suite sets
0.05 s where that wait is not what is under test. Unset in production.

Measurement setting: ``UUV_DDS_SHM_MB`` (:data:`SHM_ENV`) replaces the built-in transports by a
shared-memory one with a segment of that many MB (Fast DDS's default is 0.5 MB per process;
at 10 vehicles the recorder's 100-sample window holds about 0.8 MB) and UDPv4; with
``UUV_DDS_HEARTBEAT_S`` it is meant to bound the repair of a delivery lost to a full segment
(docs/speed.md, round four, says what they measured). Unset in production.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import tempfile

__all__ = ['LEASE_ENV', 'HEARTBEAT_ENV', 'SHM_ENV', 'PROFILE_ENVS', 'DEFAULT_LEASE_S', 'lease_for',
           'profile_xml', 'apply']

LEASE_ENV = 'UUV_DDS_LEASE_S'
"""Wall seconds of the participant lease (a positive number)."""
HEARTBEAT_ENV = 'UUV_DDS_HEARTBEAT_S'
"""Test setting: the writers' heartbeat period (wall s; unset: Fast DDS's 3 s)."""
SHM_ENV = 'UUV_DDS_SHM_MB'
"""Measurement setting: the shared-memory segment per process (MB; unset: Fast DDS's)."""
PROFILE_ENVS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
"""The variable Fast DDS 2.14 reads its XML profiles from (first; measured: 2.14.5 ignores the
second, which Fast DDS 3 reads), and both as a user's own profile left alone."""
DEFAULT_LEASE_S = 150.0
"""The lease without a launcher: past the default ``--recorder-timeout`` (60 s) twice, plus
margin."""
MARGIN_S = 30.0
"""What :func:`lease_for` adds to twice the longest tolerated stall (wall s)."""


def lease_for(*timeouts_s: float) -> float:
    """Return the lease (wall s) that outlasts every one of ``timeouts_s``: twice, plus margin."""
    return 2.0 * max(timeouts_s, default=0.0) + MARGIN_S


def _duration(s: float) -> str:
    return f'<sec>{int(s)}</sec><nanosec>{int(round((s % 1.0) * 1e9))}</nanosec>'


def _transports(shm_mb: float | None) -> tuple[str, str]:
    """Return the transport descriptors and the participant's use of them (empty: built-in)."""
    if shm_mb is None:
        return '', ''
    size = int(shm_mb * 1024 * 1024)
    return f"""
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>uuv_shm</transport_id>
      <type>SHM</type>
      <segment_size>{size}</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>uuv_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>""", """
      <userTransports><transport_id>uuv_shm</transport_id><transport_id>uuv_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>"""


def profile_xml(lease_s: float, heartbeat_s: float | None = None,
                shm_mb: float | None = None) -> str:
    """
    Return the XML of the default profiles.

    A participant lease of ``lease_s`` seconds; given ``heartbeat_s``, a writer heartbeat
    period of that many seconds; given ``shm_mb``, a shared-memory segment of that many MB.
    """
    descriptors, use = _transports(shm_mb)
    sec = max(1, int(math.ceil(lease_s)))
    # Announce a few times per lease, at most every 3 s (Fast DDS's default announcement).
    announce = min(3.0, sec / 4.0)
    a_sec, a_ns = int(announce), int(round((announce % 1.0) * 1e9))
    writer = '' if heartbeat_s is None else f"""
  <publisher profile_name="uuv_fleet_writer" is_default_profile="true">
    <times><heartbeatPeriod>{_duration(heartbeat_s)}</heartbeatPeriod></times>
  </publisher>"""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<profiles>{descriptors}
  <participant profile_name="uuv_fleet_participant" is_default_profile="true">
    <rtps>{use}
      <builtin>
        <discovery_config>
          <leaseDuration><sec>{sec}</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>{a_sec}</sec><nanosec>{a_ns}</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>{writer}
</profiles>
</dds>
"""


def _setting(env, name: str, lo: float, hi: float, unit: str,
             default: float | None = None) -> float | None:
    """Return the number env[name] in [lo, hi] (default when unset); ValueError (one line)."""
    raw = env.get(name, '')
    try:
        value = float(raw) if raw else default
    except ValueError:
        value = math.nan
    if value is not None and not (math.isfinite(value) and lo <= value <= hi):
        unset = '' if default is not None else ' (or unset)'
        span = ', '.join(f'{b:g}'.replace('e+0', 'e') for b in (lo, hi))
        raise ValueError(f'{name} = {raw[:40]!r}: allowed a number of {unit} in [{span}]{unset}')
    return value


def apply(environ=None) -> str | None:
    """
    Point Fast DDS at the project's profile before ``rclpy.init``; return its path.

    None (nothing done) when the user has a profile of their own. ValueError (one line) for a
    malformed ``UUV_DDS_LEASE_S``.
    """
    env = os.environ if environ is None else environ
    if any(env.get(k) for k in PROFILE_ENVS):
        return None
    lease = _setting(env, LEASE_ENV, 1.0, 1e6, 'seconds', DEFAULT_LEASE_S)
    heartbeat = _setting(env, HEARTBEAT_ENV, 0.001, 10.0, 'seconds')
    shm = _setting(env, SHM_ENV, 0.5, 1024.0, 'MB')
    text = profile_xml(lease, heartbeat, shm)
    tag = '' if heartbeat is None else f'_hb{int(round(heartbeat * 1e3))}ms'
    tag += '' if shm is None else f'_shm{int(round(shm * 1024))}k'
    path = Path(tempfile.gettempdir()) / f'uuv_fastdds_lease_{int(math.ceil(lease))}s{tag}.xml'
    if not (path.is_file() and path.read_text() == text):
        tmp = path.with_name(f'.{path.name}.{os.getpid()}')
        tmp.write_text(text)
        os.replace(tmp, path)  # atomic: processes starting at once read a whole file
    env[PROFILE_ENVS[0]] = str(path)
    return str(path)
