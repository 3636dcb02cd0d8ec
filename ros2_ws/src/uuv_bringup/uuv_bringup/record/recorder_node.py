"""
Recorder node: writes the fleet's topics, as received (raw CDR), to a rosbag2 folder (MCAP).

Each message is stamped with its ``header.stamp``; the bag is flushed every ``flush_every_s``,
so a killed recorder loses at most that much. Drain on SIGUSR1, a full disk, a foreign
publisher, the parameters: docs/bags.md.
The flow control (:mod:`uuv_bringup.record.flow`): it tells the plant on ``/recorder/taken``
what it has taken; a latched sample sent again after a DDS re-match is written once.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import signal
import sys
import time

from rcl_interfaces.msg import ParameterEvent
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameter_events, QoSProfile
from rclpy.serialization import deserialize_message
from uuv_bringup.record import BagError, BagWriteError, BagWriter, qos_profile
from uuv_bringup.record.flow import Taken, TAKEN_EVERY_S
from uuv_msgs_py import cdr, names, qos
from uuv_msgs_py.cdr import stamp_from_cdr
from uuv_node_runtime.lifecycle import (declare_parameters, emit, ExitCode, NodeFailure, Param,
                                        run_node, say, spin_for, write_failure)
from uuv_node_runtime.runguard import run_id, StreamGuard

_INT64_MAX = 2**63 - 1
"""Largest ROS 2 integer parameter (int64): no upper limit on the fleet size."""
BUNDLE_TYPE = 'std_msgs/msg/UInt8MultiArray'
"""The type of names.SAMPLES_TOPIC (not recorded itself: its parts are)."""
PARAMETER_EVENTS = ('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')
"""Every node's parameter changes (rclpy publishes them), e.g. a gain set while running.

Their stamp is the publishing node's wall clock (no node uses sim time), so the recorder
stamps each with the newest bag time it has written (simulated: the last sample it had
recorded when the event arrived); :func:`uuv_bringup.analysis.bag_analysis.analyze_bag` reads them.
Only changes and deletions are written (:func:`parameter_event_is_change`): declarations are
dropped, and counted under the report's ``not_recorded``."""


def parameter_event_is_change(data: bytes) -> bool:
    """
    Tell whether a serialized ParameterEvent changes or deletes a parameter (what is recorded).

    A node's declarations (``new_parameters`` only, published as it starts) are not: their
    arrival races with the recorder's subscription, so a bag that kept them would differ from
    run to run. Deserialized by rclpy (these events are few: a node's start, a change); bytes
    that do not read as a ParameterEvent give True (kept, for the analysis to name), so nothing
    is dropped unread.
    """
    try:
        event = deserialize_message(bytes(data), ParameterEvent)
    except Exception:  # noqa: B902 - rclpy raises its own error types for corrupt bytes
        return True
    return bool(event.changed_parameters or event.deleted_parameters)


def _ros_type(name: str):
    pkg, _, typ = name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[typ])
    return getattr(module, typ)


def offered_qos(profile: QoSProfile) -> list[dict]:
    """Return the rosbag2 (metadata version 9) offered-QoS list of one rclpy profile."""
    return [
        qos_profile(
            profile.history.name.lower(),
            profile.depth,
            profile.reliability.name.lower(),
            profile.durability.name.lower(),
            liveliness=profile.liveliness.name.lower(),
            deadline_ns=profile.deadline.nanoseconds,
            lifespan_ns=profile.lifespan.nanoseconds,
            liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
            avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
        )
    ]


PARAMETERS = (
    Param('flush_every_s', 0.5, 'wall-clock period of closing a chunk and flushing the file (s): '
          'a killed recorder loses at most this much', '> 0 s', 0.0, math.inf, positive=True),
    Param('bag', '', 'rosbag2 folder to create (MCAP storage); must not exist yet',
          'a folder path that does not exist yet'),
    Param('vehicles', 3, 'fleet size n: records /uuv_1 .. /uuv_n', '>= 1', 1, _INT64_MAX),
    Param('max_bag_size_mb', 0.0, 'split the bag into files of this many MB of serialized '
          'messages (before compression); 0: one file', '>= 0 MB', 0.0, math.inf),
    Param('max_bag_duration_s', 0.0, 'split the bag into files of this many seconds of bag '
          '(simulated) time; 0: one file', '>= 0 s', 0.0, math.inf),
    Param('consensus', False, 'also record the network: broadcasts, broadcast triggers, inboxes '
          'and /channel/log'),
    Param('ground_truth', False, "also record the plant's true state, /uuv_i/pose_gt"),
    Param('navigation', False, "also record the controllers' navigation estimates, /uuv_i/nav"),
    Param('sensors', False, "record the plant's sensor topics /uuv_i/imu, dvl, usbl instead of "
          'odom and accel'),
    Param('contacts', False, 'also record the range-and-bearing scans /uuv_i/contacts '
          '(content: path with safety on)'),
    Param('report', '', 'JSON report of the messages written per topic, written at exit; '
          "'' = none", "a file path or ''"),
)
"""The recorder's ROS parameters (read-only, validated by rclpy and here)."""


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recorder', parameter_overrides=[Parameter('use_sim_time', value=False)])
        v = declare_parameters(self, PARAMETERS)
        self.flush_every_s = float(v['flush_every_s'])
        self._next_flush = time.monotonic() + self.flush_every_s
        self.last_write_wall = time.monotonic()  # of the last message written (draining)
        bag, n = v['bag'], int(v['vehicles'])
        if not bag:
            raise ValueError('parameter bag: empty; allowed a folder path that does not exist yet')
        self.report_path = v['report']
        self.run_id = run_id()
        self.guard = StreamGuard(self)  # the backstop: one publisher per recorded topic
        self.foreign_raised = False
        self.failure: BagWriteError | None = None
        self.failure_raised = False  # its NodeFailure has ended the run
        try:
            self.writer = BagWriter(
                Path(bag),
                max_bytes=int(v['max_bag_size_mb'] * 1e6) or None,
                max_duration_ns=int(v['max_bag_duration_s'] * 1e9) or None)
        except BagError as err:
            raise ValueError(f'parameter bag: {err}') from None
        except BagWriteError as err:
            self._failed(err)
            raise self.failure_exit() from None
        if self.run_id:
            self.writer.custom_data['run_id'] = self.run_id
        self.counts: dict[str, int] = {}
        self.closed = False
        # The latched topics first; the streams only once all three are in the bag. The plant
        # starts the mission when the recorder has subscribed the odometry and acceleration,
        # so that wait also guarantees the bag holds the reference, the formation and the
        # mission config (a short run under load once ended before they arrived).
        self.pending: list[tuple[str, str, int]] = []
        # Odometry and acceleration come in one message per sample from the plant (names.
        # SAMPLES_TOPIC), each part written under its own topic (not with a sensors section).
        bundled = [] if v['sensors'] or not names.samples_bundled() else names.bundled_topics(n)
        self.bundled: list[tuple[int, str, str]] = []  # (channel, topic, type), bundle order
        for topic, typename in names.recorded_topics(n, bool(v['consensus']),
                                                     bool(v['ground_truth']),
                                                     bool(v['navigation']),
                                                     bool(v['sensors']),
                                                     bool(v['contacts'])):
            profile = qos.LATCHED if topic in names.LATCHED_TOPICS else qos.CONTROL
            channel = self.writer.add_connection(topic, typename, offered_qos(profile))
            self.counts[topic] = 0
            if topic in names.LATCHED_TOPICS:
                self._subscribe(topic, typename, channel, profile)
            elif topic not in bundled:
                self.pending.append((topic, typename, channel))
            else:
                self.bundled.append((channel, topic, typename))
        self.bundled.sort(key=lambda c: bundled.index(c[1]))
        if self.bundled:
            self.pending.append((names.SAMPLES_TOPIC, BUNDLE_TYPE, -1))
        self.bad_bundles = 0  # SAMPLES_TOPIC messages that were not the fleet's bundle
        topic, typename = PARAMETER_EVENTS
        self._events_channel = self.writer.add_connection(
            topic, typename, offered_qos(qos_profile_parameter_events))
        self.counts[topic] = 0
        self.not_recorded = {topic: 0}  # declarations dropped (PARAMETER_EVENTS)
        self.pending.append(PARAMETER_EVENTS + (self._events_channel,))
        # The flow control: what it has taken, told to the plant.
        self.taken = Taken(self, n, bool(v['sensors']))
        self.latched_seen: dict[str, bytes] = {}  # a latched topic sent again after a re-match

    def _subscribe(self, topic: str, typename: str, channel: int, profile) -> None:
        if topic == PARAMETER_EVENTS[0]:
            profile = qos_profile_parameter_events
        self.create_subscription(
            _ros_type(typename),
            topic,
            self._write_bundle if topic == names.SAMPLES_TOPIC else (
                lambda data, c=channel, t=topic, m=typename: self._write(c, t, m, data)),
            profile,
            raw=True,
            event_callbacks=None if topic == PARAMETER_EVENTS[0] else self.guard.callbacks(topic),
        )

    def subscribe_streams(self) -> bool:
        """Subscribe the streams once every latched topic is recorded; True if it did now."""
        if not self.pending or not all(self.counts[t] for t in names.LATCHED_TOPICS):
            return False
        for topic, typename, channel in self.pending:
            self._subscribe(topic, typename, channel, qos.CONTROL)
        self.pending = []
        return True

    def _write_bundle(self, data: bytes) -> None:
        """Write each part of a SAMPLES_TOPIC message under its own topic, in order."""
        try:
            parts = cdr.bundle_parts(data)
        except ValueError:
            parts = []
        if len(parts) != len(self.bundled):
            self.bad_bundles += 1
            if self.bad_bundles == 1:
                self.get_logger().error(
                    f'{names.SAMPLES_TOPIC}: a message of {len(parts)} parts, not the '
                    f'{len(self.bundled)} of this fleet: not written')
            return
        for (channel, topic, msgtype), part in zip(self.bundled, parts):
            self._write(channel, topic, msgtype, part)

    def _write(self, channel: int, topic: str, msgtype: str, data: bytes) -> None:
        if self.closed or self.failure is not None:
            return
        if channel == self._events_channel:  # its own stamp is wall time (PARAMETER_EVENTS)
            if not parameter_event_is_change(data):  # a declaration: not in the bag, not counted
                self.not_recorded[topic] += 1
                return
            t_ns = self.writer.latest_ns or 0
        elif topic in names.LATCHED_TOPICS and self.latched_seen.get(topic) == bytes(data):
            self.not_recorded[topic] = self.not_recorded.get(topic, 0) + 1  # sent again
            return
        else:
            t_ns = stamp_from_cdr(data, msgtype)
        try:
            self.writer.write(channel, t_ns, data)
        except BagWriteError as err:
            self._failed(err)
            return
        self.counts[topic] += 1
        if topic in names.LATCHED_TOPICS:
            self.latched_seen[topic] = bytes(data)
        now = time.monotonic()
        self.last_write_wall = now
        self.taken.took(topic, t_ns, now)
        if now >= self._next_flush:
            self.flush()
            self._next_flush = now + self.flush_every_s

    def flush(self) -> None:
        """Close the open MCAP chunk and push the file to the OS (survives a SIGKILL of us)."""
        if self.failure is not None:
            return
        try:
            self.writer.flush()
        except BagWriteError as err:
            self._failed(err)

    def _failed(self, err: BagWriteError) -> None:
        """Stop writing the bag after a write error, and tell the launcher (a status line)."""
        self.failure = err
        try:
            emit('bag_failed', disk_full=err.disk_full, closing=err.closing,
                 t_s=None if err.failed_ns is None else err.failed_ns * 1e-9,
                 kept_s=None if err.kept_ns is None else err.kept_ns * 1e-9,
                 kept_messages=err.kept_messages, file=str(err.path), error=err.strerror,
                 line=err.line())
        except OSError:  # no launcher to tell (a closed pipe): the exit status and line remain
            pass

    def check_graph(self) -> None:
        """End the recording (exit 6) if a recorded topic has a second publisher (runguard)."""
        v = self.guard.check()
        if v is None or self.foreign_raised:
            return
        self.foreign_raised = True
        self.writer.custom_data['suspect'] = v.line()
        t = self.writer.latest_ns
        emit('foreign_publisher', by='/recorder', t_s=None if t is None else round(t * 1e-9, 6),
             **v.to_dict())
        raise NodeFailure(ExitCode.FOREIGN_PUBLISHER, v.line())

    def failure_exit(self) -> NodeFailure:
        """Return the NodeFailure that ends the recorder after a write error (exit 5 or 1)."""
        self.failure_raised = True
        code = ExitCode.DISK_FULL if self.failure.disk_full else ExitCode.FAILURE
        return NodeFailure(code, self.failure.line())

    def close(self) -> None:
        foreign = self.guard.violation
        if foreign is not None:  # matched after the last check: the bag is suspect all the same
            self.writer.custom_data['suspect'] = foreign.line()
        lost = self.taken.lost()  # holes in the per-sample streams (real time: an overflow)
        if lost:
            self.writer.custom_data['lost_samples'] = json.dumps(
                {t: v['lost'] for t, v in lost.items()}, sort_keys=True)
        if not self.closed:
            self.closed = True
            try:
                self.writer.close()
            except BagWriteError as err:
                self._failed(err)
        report_error = None
        if self.report_path:
            rep = {'node': '/recorder', 'run_id': self.run_id, 'written': self.counts,
                   'not_recorded': self.not_recorded, 'bad_bundles': self.bad_bundles,
                   'foreign': None if foreign is None else foreign.to_dict(),
                   'lost': lost}
            if self.failure is not None:
                f = self.failure
                rep['bag_failure'] = {
                    'line': f.line(), 'disk_full': f.disk_full, 'file': str(f.path),
                    't_s': None if f.failed_ns is None else f.failed_ns * 1e-9,
                    'kept_s': None if f.kept_ns is None else f.kept_ns * 1e-9,
                    'kept_messages': f.kept_messages}
            try:
                Path(self.report_path).write_text(json.dumps(rep, indent=1))
            except OSError as err:
                report_error = err
        if self.failure is not None and not self.failure_raised:
            if report_error is not None:  # named first; the bag's failure is the last line
                say(f'recorder: {write_failure(report_error, f"its report {self.report_path}")}')
            raise self.failure_exit()
        if report_error is not None:
            raise report_error
        if foreign is not None and not self.foreign_raised:
            self.foreign_raised = True
            raise NodeFailure(ExitCode.FOREIGN_PUBLISHER, foreign.line())


DRAIN_SIGNAL = signal.SIGUSR1
"""The launcher's "the mission is over: take what is queued, then close" (docs/bags.md)."""
DRAIN_QUIET_S = 0.3
"""Draining ends once no message has come for this long (wall s): the queues are empty then."""
DRAIN_MAX_S = 30.0
"""Draining ends after this long at most (wall s), whatever still comes."""
SPIN_S = TAKEN_EVERY_S
"""Wall seconds of callbacks between two rounds of the loop's checks (drain, graph, progress):
the progress report that is due goes out at most this late."""


def _spin(nodes, ex) -> None:
    node = nodes[0]
    drain = {'since': None}
    signal.signal(DRAIN_SIGNAL, lambda *_: drain.update(since=drain['since'] or time.monotonic()))
    while rclpy.ok():
        spin_for(ex, SPIN_S)  # every message of the next SPIN_S in one call
        if drain['since'] is not None:
            now = time.monotonic()
            if (now - max(node.last_write_wall, drain['since']) >= DRAIN_QUIET_S
                    or now - drain['since'] >= DRAIN_MAX_S):
                node.get_logger().info(f'drained: {now - drain["since"]:.2f} s after the end')
                return
        if node.failure is not None:  # the bag ended on a write error: so does the recorder
            raise node.failure_exit()
        node.check_graph()  # cheap: a second publisher matched, or the counts once a second
        node.taken.tick()  # the flow control's progress (when it advanced) or its heartbeat
        if node.subscribe_streams():
            # New subscriptions: hand the node to the executor again so it sees them.
            ex.remove_node(node)
            ex.add_node(node)


def main(args=None) -> int:
    return run_node(RecorderNode, 'recorder', (ValueError, FileExistsError),
                    lambda node, _code: node.close(), args, run=_spin)


if __name__ == '__main__':
    sys.exit(main())
