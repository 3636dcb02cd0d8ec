"""
Plant node: integrates the fleet, is the clock, publishes odometry and acceleration.

Lockstep (default): sample k is published (``/clock``, ``/uuv_i/odom``,
``/uuv_i/accel``, all stamped t_k); the plant then waits until every live
controller has acknowledged t_k on ``/uuv_i/sync`` and until the wrench named
by that acknowledgement has arrived (DDS does not order messages across
topics), applies the wrenches through the link model, and integrates to
t_{k+1}. A controller that stays silent for ``ack_timeout_s`` (wall) is
declared dead: its vehicle gets zero thrust for the rest of the mission and
the node exits with status 3 naming it.

The recorder gets a sample's odometry and acceleration (the same bytes) in one message on
/plant/samples (names.SAMPLES_TOPIC). With a ``sensors`` section it publishes /uuv_i/imu
(which paces the controllers), dvl and usbl instead of odom and accel, the aiding messages
of a sample taken before its IMU (sensor_topics.py).

Real time (``lockstep: false``): the plant advances one sample every
``sample_period / rate_factor`` wall seconds with whatever wrench has arrived.
It never runs ahead of the wall clock; when it falls behind (a slow machine)
it catches up as fast as it can, and the report gives the worst lag of the
plant clock behind the wall clock. Controllers send a liveness heartbeat on
``sync`` instead of acknowledgements; one silent for ``ack_timeout_s`` is
declared dead, as in lockstep.

Both modes start with the same readiness hand-shake: the first sample is
published only when every controller has said ``ready`` on ``sync`` and every
subscriber (controllers, recorder) is matched. Every failure exit logs a
one-line cause as its last log line, which the launcher quotes.

The run owns its graph (uuv_node_runtime.runguard). The plant checks, from the hand-shake on
and once per wall second while the mission runs (from its loops, never per sample), that
every topic of the fleet (the streams, /uuv_i/sync, /clock, the latched topics) has at most
one publisher and that no node of the fleet's names belongs to another run; its own
subscriptions report each matched publisher at once. A violation ends the plant with
status 6 (FOREIGN_PUBLISHER) and one line naming the topic and the foreign endpoint. It
watches at least ``runguard.GRAPH_WATCH_S`` from its start before it ends with status 0
(the discovery latency of a participant that was already there; a short mission waits for
the rest at its end, the start-up is not delayed).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import sys
import time

from geometry_msgs.msg import AccelStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import TimeReference
from std_msgs.msg import UInt8MultiArray
from uuv_msgs_py import cdr, names, qos
from uuv_msgs_py.contacts import scanned
from uuv_msgs_py.mission import load_mission, Mission, MissionError
from uuv_node_runtime.gcwatch import GcWatch
from uuv_node_runtime.lifecycle import (
    declare_parameters,
    emit,
    ExitCode,
    NodeFailure,
    Param,
    run_node,
    status_word,
    wait_for_readers,
)
from uuv_node_runtime.runguard import (CHECK_EVERY_S, foreign_participants, GRAPH_WATCH_S, run_id,
                                       StreamGuard, Violation)

from .acks import RESPONSE_RING, take_sync
from .channel_node import ChannelNode
from .fleet import FleetPlant
from .link import WrenchLink
from .noise import MeasurementNoise
from .recorder_flow import DEFAULT_TIMEOUT_S, DEFAULT_WINDOW, RecorderFlow
from .sensor_topics import SensorTopics
from .timing import LagWindows, LatencyHistogram

LAG_WINDOW_S = 10.0
"""Real time: the worst lag is also kept per window of this many simulated seconds."""
ABSURD_FACTOR = 100.0
"""A received wrench beyond this multiple of the actuator limit is rejected as corrupt."""
MAX_RATE_FACTOR = 1000.0
"""Largest ``rate_factor`` accepted (simulated seconds per wall second)."""
DELIVER_TIMEOUT_S = 5.0
"""At the end, how long the plant waits for its readers to acknowledge every message (s):
more than Fast DDS's heartbeat period (3 s), after which a lost sample is sent again."""
MAX_WAIT_S = 86400.0
"""Largest timeout or progress interval accepted (s)."""
_POSITIVE = 'a finite number > 0'

PARAMETERS = (
    Param('scenario', '', "mission file (YAML, or the launcher's JSON); empty: the built-in "
          'paper mission'),
    Param('lockstep', True, "true: each sample waits for every live controller's "
          'acknowledgement; false: real time, one sample every sample_period / rate_factor wall '
          'seconds'),
    Param('rate_factor', 1.0, 'real time only: simulated seconds per wall second',
          f'in (0, {MAX_RATE_FACTOR:g}]', 0.0, MAX_RATE_FACTOR, positive=True),
    Param('record', True, 'a recorder subscribes too: wait for its odom and accel subscriptions '
          'before the first sample'),
    Param('report', '', 'path of the JSON report written at exit; empty: none'),
    Param('ack_timeout_s', 5.0, 'wall seconds of silence (no acknowledgement or heartbeat) after '
          'which a controller is declared dead and its vehicle gets zero thrust',
          f'in (0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S, positive=True),
    Param('ready_timeout_s', 120.0, 'wall seconds to wait for the readiness hand-shake before '
          'giving up (exit 4)', f'in (0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S, positive=True),
    Param('recorder_timeout_s', DEFAULT_TIMEOUT_S, 'wall seconds of silence after which the '
          'recorder is declared dead (exit 3)', f'in (0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S,
          positive=True),
    Param('recorder_window', DEFAULT_WINDOW, 'lockstep with a recorder: samples the plant may '
          'run ahead of what the recorder has taken', f'1..{qos.DEPTH // 2}', 1, qos.DEPTH // 2),
    Param('progress_every_s', 10.0, 'simulated seconds between progress lines',
          f'in (0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S, positive=True),
)
"""The plant's ROS parameters (read-only, validated by rclpy and here)."""


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__('plant', parameter_overrides=[Parameter('use_sim_time', value=False)])
        self.created = time.monotonic()
        self.run_id = run_id()
        # The backstop: every subscription reports each publisher matched (runguard).
        self.guard = StreamGuard(self)
        self.next_graph = 0.0  # wall clock of the next graph check
        self.foreign: Violation | None = None
        self.unacknowledged: list[str] = []  # topics not acknowledged at the end (deliver)
        self.deliver_s: float | None = None
        v = declare_parameters(self, PARAMETERS)
        self.scenario = load_mission(v['scenario']) if v['scenario'] else Mission()
        self.lockstep = bool(v['lockstep'])
        self.rate_factor = float(v['rate_factor'])
        self.record = bool(v['record'])
        self.report_path = v['report']
        self.ack_timeout_s = float(v['ack_timeout_s'])
        self.ready_timeout_s = float(v['ready_timeout_s'])
        self.progress_every_s = float(v['progress_every_s'])
        # The flow control: in lockstep, at most a window ahead of the recorder (recorder_flow).
        self.flow = RecorderFlow(self, self.record, int(round(
            self.scenario.sample_period_s * 1e9)), int(v['recorder_window']),
            float(v['recorder_timeout_s']))

        sc = self.scenario
        self.n = sc.n_vehicles
        self.dt = sc.sample_period_s
        self.dt_ns = int(round(self.dt * 1e9))
        self.K = sc.n_samples
        nominal = sc.vehicle
        self.plant = FleetPlant(
            nominal.scaled(sc.mass_scale),
            sc.eta0(),
            sc.nu0(),
            sc.disturbance_delta,
            sc.plant_substep_s,
            saturate=sc.saturate,
            current=sc.current,
        )
        self.tau_limit = np.asarray(nominal.tau_max)
        self.links = [
            WrenchLink(i, sc.link.drop_probability, sc.link.delay_s, sc.link.seed)
            for i in range(1, self.n + 1)
        ]

        self.noise = MeasurementNoise(sc.noise, self.n)
        # A sensors section: /uuv_i/imu, dvl, usbl instead of odom and accel (sensor_topics).
        self.sensors = (None if sc.sensors is None
                        else SensorTopics(self, sc.sensors, self.n, self.dt))
        # The truth beside noisy measurements: /uuv_i/pose_gt (names.POSE_GT).
        self.gt_pubs: list = []
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.odom_pubs, self.accel_pubs, self.applied_pubs = [], [], []
        self.stream_keys: list[str] = []  # the topics published at every sample
        self.ack_stamp = [-1] * self.n
        self.ack_ref = [0] * self.n
        self.applied_ack = [-1] * self.n  # lockstep: latest wrench_applied echo acknowledged
        self.echo_pending = [-1] * self.n  # lockstep: stamp of the latest echo sent
        self.ready = [False] * self.n
        self.subscribers_at_start: dict[str, int] = {}  # odom/accel subscriptions at t = 0
        self.accel_needed = [True] * self.n  # until a controller says it does not subscribe
        self.last_wrench_stamp = [-1] * self.n
        # Wall time (monotonic) of the last message from each controller.
        self.last_heard = [0.0] * self.n
        self.worst_lag_s = 0.0  # real time: worst lag of the plant clock behind the wall clock
        self.lag_windows = LagWindows(LAG_WINDOW_S)  # real time: the worst lag per window
        # Controller response: sample k's odometry published -> its acknowledgement received
        # (every sample in lockstep; in real time when the controllers acknowledge samples).
        self.response = LatencyHistogram()
        self.acknowledged = 0  # vehicle-samples acknowledged (a late real-time one may skip)
        self._pub_wall = [[0.0] * self.n for _ in range(RESPONSE_RING)]
        self.late_samples = 0  # real time: samples published more than one period late
        self.dead: list[int] = []
        self.rejected = 0
        self.published = {'/clock': 0}
        # Outgoing samples are published as CDR bytes built with struct (uuv_msgs_py.cdr),
        # incoming wrench/sync taken raw: no message objects on the per-sample path.
        self.odom_prefix = [cdr.odometry_cdr_prefix(i) for i in range(1, self.n + 1)]
        self.accel_prefix = [
            cdr.stamped_cdr_prefix(names.base_frame(i)) for i in range(1, self.n + 1)
        ]
        self._create_vehicle_endpoints(sc)
        # The recorder takes odometry and acceleration in one message per sample (names.
        # SAMPLES_TOPIC: the same bytes), not from the N + N topics; not with a sensors section.
        self.bundle_pub = None
        self.bundled = 0  # samples sent on it
        if self.record and self.sensors is None and names.samples_bundled():
            self.bundle_pub = self.create_publisher(UInt8MultiArray, names.SAMPLES_TOPIC,
                                                    qos.SENSOR)
        self.stream_keys = [k for k in self.published if k.endswith(
            ('/' + names.ODOM, '/' + names.ACCEL, '/' + names.POSE_GT, '/' + names.IMU))]
        # Consensus: the acoustic channel, a node of its own in this process (channel_node.py).
        self.channel: ChannelNode | None = None
        if sc.communication is not None:
            self.channel = ChannelNode(sc.communication, self.dt, lambda: self.plant.eta,
                                       self.guard, sc.safety)
        # Every topic of the fleet: at most one publisher each (checked once per wall second).
        self.fleet_topics = [t for t, _ in names.recorded_topics(
            self.n, sc.communication is not None, sc.ground_truth, sc.navigation.active,
            sc.sensors is not None, scanned(sc.communication, sc.safety))] + [
            names.vehicle_topic(i, names.SYNC) for i in range(1, self.n + 1)] + [
            '/clock', names.SAMPLES_TOPIC]
        self.bcast_claim = [0] * self.n  # lockstep: the broadcast seq each controller claimed
        self.inbox_ack = [0] * self.n  # lockstep: inbox messages each controller has taken
        self.k = 0
        self.progress_k = -1  # the sample of the last progress line
        self.failure = ''  # the one-line cause of a failure exit
        self.wall0: float | None = None  # wall clock at the mission start
        self.wall_last = 0.0  # wall clock at the last sample published
        self.gc_watch = GcWatch()  # the collector's pauses over the mission (real-time lag)

    def _create_vehicle_endpoints(self, sc) -> None:
        """Create each vehicle's publishers and its wrench and sync subscriptions."""
        for i in range(1, self.n + 1):
            ns = '/' + names.vehicle_name(i)
            if self.sensors is not None:
                self.published[f'{ns}/{names.IMU}'] = 0
            else:
                self.odom_pubs.append(
                    self.create_publisher(Odometry, f'{ns}/{names.ODOM}', qos.SENSOR))
                self.accel_pubs.append(
                    self.create_publisher(AccelStamped, f'{ns}/{names.ACCEL}', qos.SENSOR))
                self.published[f'{ns}/{names.ODOM}'] = 0
                self.published[f'{ns}/{names.ACCEL}'] = 0
            if sc.ground_truth:
                self.gt_pubs.append(
                    self.create_publisher(Odometry, f'{ns}/{names.POSE_GT}', qos.SENSOR))
                self.published[f'{ns}/{names.POSE_GT}'] = 0
            self.applied_pubs.append(
                self.create_publisher(WrenchStamped, f'{ns}/{names.WRENCH_APPLIED}', qos.CONTROL)
            )
            self.published[f'{ns}/{names.WRENCH_APPLIED}'] = 0
            for typ, topic, handler in ((WrenchStamped, names.WRENCH, self._on_wrench),
                                        (TimeReference, names.SYNC, self._on_sync)):
                self.create_subscription(typ, f'{ns}/{topic}',
                                         lambda m, j=i - 1, h=handler: h(j, m), qos.CONTROL,
                                         raw=True,
                                         event_callbacks=self.guard.callbacks(f'{ns}/{topic}'))

    # --- callbacks -------------------------------------------------------------------------
    def _on_wrench(self, j: int, data: bytes) -> None:
        """Return serialized WrenchStamped from uuv_<j+1>'s controller."""
        self.last_heard[j] = time.monotonic()
        stamp, tau = cdr.wrench_from_cdr(data)
        if not np.all(np.isfinite(tau)) or np.any(np.abs(tau) > ABSURD_FACTOR * self.tau_limit):
            self.rejected += 1
            self.get_logger().warning(
                f'rejected wrench from uuv_{j + 1} at '
                f't={stamp * 1e-9:.3f} s: {tau.tolist()} (non-finite or '
                f'beyond {ABSURD_FACTOR:g}x the actuator limit)'
            )
            self.last_wrench_stamp[j] = max(self.last_wrench_stamp[j], stamp)
            return
        self.last_wrench_stamp[j] = max(self.last_wrench_stamp[j], stamp)
        if j not in self.dead:
            self.links[j].push(stamp, tau)

    def _on_sync(self, j: int, data: bytes) -> None:
        """Take a serialized TimeReference from uuv_<j+1>'s controller (:mod:`.acks`)."""
        take_sync(self, j, data)

    # --- mission ---------------------------------------------------------------------------
    def publish_aiding(self) -> None:
        """Publish (a sensors mission) sample k's DVL pings and USBL fixes (before its IMU)."""
        self.sensors.publish_aiding(self.k, self.plant.measure())

    def publish_sample(self) -> None:
        self.wall_last = time.monotonic()
        true = self.plant.measure()
        meas = self.noise.apply(true)
        t = self.k * self.dt
        eta, nu, a_b = meas.eta.tolist(), meas.nu.tolist(), meas.a_b.tolist()
        sent = self._pub_wall[self.k % RESPONSE_RING]
        if self.gt_pubs:
            gt_eta, gt_nu = true.eta.tolist(), true.nu.tolist()
            for j, pub in enumerate(self.gt_pubs):
                pub.publish(cdr.odometry_cdr(self.odom_prefix[j], t, gt_eta[j], gt_nu[j]))
        if self.sensors is not None:  # the IMU instead of odom and accel: it paces the law
            self.sensors.publish_imu(self.k)
            for j in range(self.n):
                sent[j] = time.monotonic()
        parts = []
        for j in range(len(self.odom_pubs)):
            odom = cdr.odometry_cdr(self.odom_prefix[j], t, eta[j], nu[j])
            accel = cdr.accel_cdr(self.accel_prefix[j], t, a_b[j])
            self.odom_pubs[j].publish(odom)
            self.accel_pubs[j].publish(accel)
            sent[j] = time.monotonic()
            parts += (odom, accel)
        if self.bundle_pub is not None:  # the recorder's copy, after the controllers' own
            self.bundle_pub.publish(cdr.bundle_cdr(parts))
            self.bundled += 1
        # /clock last: only the recorder (and tools) read it, the controllers start meanwhile.
        self.clock_pub.publish(cdr.clock_cdr(t))
        self.published['/clock'] += 1
        for key in self.stream_keys:
            self.published[key] += 1

    def apply_due_wrenches(self) -> None:
        """Apply the wrenches due at t_k; echo each vehicle's applied wrench where it changed."""
        now = self.k * self.dt_ns
        before = self.plant.tau.copy()
        for j in range(self.n):
            if j in self.dead:
                self.plant.set_tau(np.zeros(3), rows=j)
                continue
            tau = self.links[j].pop_due(now)
            if tau is not None:
                self.plant.set_tau(tau, rows=j)
        after = self.plant.tau
        t = self.k * self.dt
        for j in np.nonzero(np.any(after != before, axis=1))[0].tolist():
            msg = cdr.wrench_cdr(self.accel_prefix[j], t, after[j].tolist())
            self.applied_pubs[j].publish(msg)
            self.published[names.vehicle_topic(j + 1, names.WRENCH_APPLIED)] += 1
            self.echo_pending[j] = now

    def subscribers_matched(self) -> bool:
        rec = 1 if self.record else 0
        # The recorder takes odom and accel from the bundle (SAMPLES_TOPIC) where there is one.
        stream_rec = 0 if self.bundle_pub is not None else rec
        if any(p.get_subscription_count() < rec for p in self.gt_pubs):
            return False
        if self.sensors is not None and not self.sensors.subscribers_matched(self.record):
            return False
        if self.bundle_pub is not None and self.bundle_pub.get_subscription_count() < 1:
            return False
        return all(p.get_subscription_count() >= 1 + stream_rec for p in self.odom_pubs) and all(
            p.get_subscription_count() >= 1 + rec for p in self.applied_pubs) and all(
            p.get_subscription_count() >= stream_rec + int(self.accel_needed[j])
            for j, p in enumerate(self.accel_pubs)) and (
            self.channel is None or self.channel.subscribers_matched(self.record))

    def check_graph(self, force: bool = False, final: bool = False) -> None:
        """
        Check the graph (once per wall second unless ``force``); a violation ends the plant.

        A publisher matched by a subscription of the plant is known at once; the rest (every
        fleet topic's publisher count, the fleet's node names in another run's enclave) is
        looked at once per :data:`CHECK_EVERY_S`. A violation is raised once its publishers
        are named (runguard.NAME_WAIT_S), or at once if ``final`` (before the first sample,
        at the end). Raises NodeFailure(FOREIGN_PUBLISHER).
        """
        now = time.monotonic()
        if self.guard.violation is None and (force or now >= self.next_graph):
            self.next_graph = now + CHECK_EVERY_S
            self.guard.found(foreign_participants(self.guard)
                             or self.guard.sweep(self.fleet_topics))
        v = self.guard.check(now, force=force)
        if v is None and final:
            v = self.guard.violation
        if v is None:
            return
        self.foreign = v
        emit('foreign_publisher', by='/plant', t_s=round(self.k * self.dt, 6),
             started=self.wall0 is not None, **v.to_dict())
        self.get_logger().error(v.line())
        raise NodeFailure(ExitCode.FOREIGN_PUBLISHER, v.line())

    def deliver(self) -> None:
        """
        Wait (up to DELIVER_TIMEOUT_S) until every reliable reader has every message sent.

        The plant does not wait for the recorder during the mission; a sample the recorder's
        DDS reader lost (a full shared-memory queue under load) is sent again only when this
        writer's heartbeat brings the reader's request, so the plant stays until then rather
        than take the repair with it (measured once: a bag missing every acceleration sample
        from t = 0.8 s on after a plant that ended at once). The readers are all there: the
        launchers stop them only after the plant has ended.
        """
        t0 = time.monotonic()
        # A dead controller's reader is gone without a word: it would hold the wait.
        self.unacknowledged = wait_for_readers(
            self, t0 + DELIVER_TIMEOUT_S, skip=lambda topic: _vehicle_of(topic) - 1 in self.dead)
        self.deliver_s = time.monotonic() - t0
        if self.unacknowledged:
            self.get_logger().warning(
                f'not every message acknowledged within {DELIVER_TIMEOUT_S:g} s on '
                f'{", ".join(self.unacknowledged)}')

    def watch_graph(self, ex: Executor) -> None:
        """Keep checking until the plant has watched for GRAPH_WATCH_S since its start."""
        while time.monotonic() < self.created + GRAPH_WATCH_S:
            ex.spin_once(timeout_sec=0.05)
            self.check_graph()
        self.check_graph(force=True, final=True)

    def report(self, status: str) -> dict:
        rep = {
            'node': '/plant',
            'run_id': self.run_id,
            'status': status,
            'samples': self.k + (1 if status == 'completed' else 0),
            'sim_time_s': self.k * self.dt,
            # From the first sample to the last one published.
            'mission_wall_s': None if self.wall0 is None else self.wall_last - self.wall0,
            'real_time_factor': None
            if not self.wall0 or self.k == 0
            else self.k * self.dt / max(self.wall_last - self.wall0, 1e-9),
            'subscribers_at_start': self.subscribers_at_start,
            'mode': 'lockstep' if self.lockstep else 'real_time',
            'niceness': os.getpriority(os.PRIO_PROCESS, 0),  # launch.plan.REAL_TIME_NICE
            'rate_factor': None if self.lockstep else self.rate_factor,
            'worst_lag_s': None if self.lockstep or self.wall0 is None else self.worst_lag_s,
            'late_samples': None if self.lockstep or self.wall0 is None else self.late_samples,
            # Worst lag per LAG_WINDOW_S of simulated time, and its least-squares trend.
            'lag_window_s': None if self.lockstep else LAG_WINDOW_S,
            'worst_lag_per_window_s': None if self.lockstep else [
                round(v, 6) for v in self.lag_windows.worst],
            'lag_trend_ms_per_min': None if self.lockstep else self.lag_windows.slope_ms_per_min(),
            'controller_response_ms': self.response.summary_ms(),
            'acknowledged_vehicle_samples': self.acknowledged,
            'published': self.published if self.sensors is None else {
                **self.published, **self.sensors.counts},
            'bundled_samples': self.bundled,  # sent to the recorder on names.SAMPLES_TOPIC
            'rejected_wrenches': self.rejected,
            'dead_controllers': [f'/{names.vehicle_name(j + 1)}/controller' for j in self.dead],
            'link': [
                {'vehicle': names.vehicle_name(j + 1), 'received': lk.sent, 'dropped': lk.dropped}
                for j, lk in enumerate(self.links)
            ],
            'final_eta': self.plant.eta.tolist(),
            'graph_watched_s': time.monotonic() - self.created,
            'deliver_s': self.deliver_s,
            'unacknowledged_at_end': self.unacknowledged,
            'foreign': None if self.foreign is None else self.foreign.to_dict(),
            'recorder_flow': self.flow.report(),
            'gc_pauses': self.gc_watch.summary(),
        }
        if self.channel is not None:
            rep['channel'] = self.channel.report()
        if self.report_path:
            Path(self.report_path).write_text(json.dumps(rep, indent=1))
        return rep


def _progress(node: PlantNode, wall0: float) -> None:
    node.progress_k = node.k
    t = node.k * node.dt
    total = (node.K - 1) * node.dt
    wall = time.monotonic() - wall0
    rtf = t / wall if wall > 0 else float('nan')
    emit('progress', t_s=round(t, 6), total_s=round(total, 6), real_time_factor=round(rtf, 3))


def wait_ready(node: PlantNode, ex: Executor) -> bool:
    """
    Run the readiness hand-shake of both modes: every controller ready, every subscriber matched.

    False (after logging the one-line cause) when that has not happened within ``ready_timeout_s``.
    """
    deadline = time.monotonic() + node.ready_timeout_s
    while not (all(node.ready) and node.subscribers_matched()):
        ex.spin_once(timeout_sec=0.05)
        node.check_graph()
        if time.monotonic() > deadline:
            missing = [names.vehicle_name(j + 1) for j in range(node.n) if not node.ready[j]]
            node.failure = (
                f'not ready after {node.ready_timeout_s:g} s: controllers not ready '
                f'{", ".join(missing) or "none"}; subscribers matched: '
                f'{node.subscribers_matched()}'
            )
            node.get_logger().error(node.failure)
            return False
    # Every node of this run is matched: look once more at the whole graph before the first
    # sample (what discovery has found by now; the watch goes on, runguard.GRAPH_WATCH_S).
    node.check_graph(force=True, final=True)
    emit('ready')
    node.subscribers_at_start = {
        names.vehicle_topic(j + 1, leaf): pubs[j].get_subscription_count()
        for leaf, pubs in ((names.ODOM, node.odom_pubs), (names.ACCEL, node.accel_pubs),
                           (names.IMU, node.sensors.imu_pubs if node.sensors else [])) if pubs
        for j in range(node.n)}
    node.wall0 = time.monotonic()
    node.last_heard = [node.wall0] * node.n
    node.gc_watch.start()
    return True


def _declare_dead(node: PlantNode, j: int, how: str) -> None:
    node.dead.append(j)
    node.plant.set_tau(np.zeros(3), rows=j)
    node.get_logger().error(
        f'/{names.vehicle_name(j + 1)}/controller {how} for {node.ack_timeout_s:g} s at '
        f't={node.k * node.dt:.2f} s: declared dead, zero thrust on {names.vehicle_name(j + 1)}'
    )


def _vehicle_of(topic: str) -> int:
    """Return i of a topic /uuv_i/..., or 0 for a topic of no vehicle."""
    try:
        return names.vehicle_index(topic)
    except ValueError:
        return 0


def _end_mission(node: PlantNode, wall0: float, ex: Executor) -> ExitCode:
    if node.progress_k != node.k:
        _progress(node, wall0)
    node.deliver()  # every reader has every sample before the plant leaves
    node.watch_graph(ex)  # no foreign publisher at the end either, after a long enough watch
    if node.dead:
        names_dead = ', '.join(f'/{names.vehicle_name(j + 1)}/controller' for j in node.dead)
        node.get_logger().error(f'mission ended with dead controller(s): {names_dead}')
        return ExitCode.DEAD_CONTROLLER
    return ExitCode.OK


def _owes_sample(node: PlantNode, j: int) -> str | None:
    t_ns = node.k * node.dt_ns
    if node.ack_stamp[j] < t_ns:
        return 'no acknowledgement'
    if node.last_wrench_stamp[j] < node.ack_ref[j]:
        return 'the wrench its acknowledgement names never arrived'
    if node.channel is not None and node.channel.received[j] < node.bcast_claim[j]:
        return 'the broadcast it claimed never reached the channel'
    return None


def _owes_echo(node: PlantNode, j: int) -> str | None:
    if node.applied_ack[j] < node.echo_pending[j]:
        return 'no receipt of its wrench_applied echo'
    if node.channel is not None and node.inbox_ack[j] < node.channel.owed(j):
        return 'no receipt of its inbox'
    return None


def _owes_aiding(node: PlantNode, j: int) -> str | None:
    return node.sensors.owes(j)


def _wait_lockstep(node: PlantNode, ex: Executor, owes) -> None:
    """
    Spin until no live controller owes anything; declare dead those that owe and stay silent.

    ``owes(node, j)`` names what controller j still owes (None: nothing): the acknowledgement
    of t_k and the wrench it names (:func:`_owes_sample`), or the receipt of the latest
    wrench_applied echo (:func:`_owes_echo`). Dead = still owing and not heard from at all
    for ``ack_timeout_s``; one whose message is merely late is waited for.
    """
    t_wait = time.monotonic()
    while any(j not in node.dead and owes(node, j) is not None for j in range(node.n)):
        ex.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        if now - t_wait > node.ack_timeout_s:
            for j in range(node.n):
                if j in node.dead or now - node.last_heard[j] <= node.ack_timeout_s:
                    continue
                what = owes(node, j)
                if what is not None:
                    _declare_dead(node, j, f'silent ({what})')


def _check_state(node: PlantNode) -> None:
    """End the mission (exit 1, one line) if a vehicle's state turned non-finite."""
    p = node.plant
    if math.isfinite(float(p.eta.sum()) + float(p.nu.sum())):  # a few us per sample
        return
    bad = [j for j in range(node.n)
           if not (np.all(np.isfinite(p.eta[j])) and np.all(np.isfinite(p.nu[j])))]
    raise NodeFailure(ExitCode.FAILURE, (
        f'the state of {names.vehicle_name(bad[0] + 1)} turned non-finite at '
        f't = {node.k * node.dt:.3f} s (eta = {p.eta[bad[0]].tolist()}, nu = '
        f'{p.nu[bad[0]].tolist()}); the plant stops'))


def run_lockstep(node: PlantNode, ex: Executor) -> ExitCode:
    if not wait_ready(node, ex):
        raise NodeFailure(ExitCode.NOT_READY, node.failure)
    wall0 = node.wall0
    next_progress = 0.0
    node.flow.start()
    while True:
        node.flow.wait(ex, node.k)  # at most a window ahead of the recorder
        if node.sensors is not None:  # the aiding messages taken before the IMU goes out
            node.publish_aiding()
            _wait_lockstep(node, ex, _owes_aiding)
        node.publish_sample()
        if node.wall_last >= node.next_graph or node.guard.violation is not None:
            node.check_graph()
        _wait_lockstep(node, ex, _owes_sample)
        if node.k * node.dt >= next_progress:
            _progress(node, wall0)
            next_progress += node.progress_every_s
        if node.k >= node.K - 1:
            break
        node.apply_due_wrenches()
        if node.channel is not None:  # due by t_{k+1}: delivered before step k + 1
            node.channel.deliver(node.k + 1)
        _wait_lockstep(node, ex, _owes_echo)
        node.plant.advance(node.dt)
        node.k += 1
        _check_state(node)
    node.flow.wait_all(ex, node.k)  # the recorder has taken the last sample
    return _end_mission(node, wall0, ex)


def run_real_time(node: PlantNode, ex: Executor) -> ExitCode:
    """One sample every dt / rate_factor wall seconds, with whatever wrench has arrived."""
    if not wait_ready(node, ex):
        raise NodeFailure(ExitCode.NOT_READY, node.failure)
    period = node.dt / node.rate_factor
    wall0 = node.wall0
    next_progress = 0.0
    node.flow.start()
    while True:
        node.flow.check_silence(node.k * node.dt)
        lag = time.monotonic() - (wall0 + node.k * period)
        node.worst_lag_s = max(node.worst_lag_s, lag)
        node.lag_windows.add(node.k * node.dt, lag)
        node.late_samples += lag > period
        if node.sensors is not None:
            node.publish_aiding()
        node.publish_sample()
        if node.wall_last >= node.next_graph or node.guard.violation is not None:
            node.check_graph()
        if node.k * node.dt >= next_progress:
            _progress(node, wall0)
            next_progress += node.progress_every_s
        if node.k >= node.K - 1:
            break
        target = wall0 + (node.k + 1) * period
        ex.spin_once(timeout_sec=0.0)  # take what has arrived even when behind the wall clock
        while True:
            remaining = target - time.monotonic()
            if remaining <= 0:
                break
            ex.spin_once(timeout_sec=remaining)
        now = time.monotonic()
        for j in range(node.n):
            if j not in node.dead and now - node.last_heard[j] > node.ack_timeout_s:
                _declare_dead(node, j, 'sent no heartbeat')
        node.apply_due_wrenches()
        if node.channel is not None:
            node.channel.deliver(node.k + 1)
        node.plant.advance(node.dt)
        node.k += 1
        _check_state(node)
    # Let the controllers handle the last sample before stopping.
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    return _end_mission(node, wall0, ex)


def _finish(node: PlantNode, code: ExitCode) -> None:
    rep = node.report(status_word(code))
    if rep['dead_controllers']:
        print(f'plant: dead controllers: {", ".join(rep["dead_controllers"])}', file=sys.stderr)


def _run(nodes, ex) -> ExitCode:
    node = nodes[0]
    if node.channel is not None:
        ex.add_node(node.channel)
    return run_lockstep(node, ex) if node.lockstep else run_real_time(node, ex)


def main(args=None) -> int:
    return run_node(
        PlantNode,
        'plant',
        (MissionError,),
        _finish,
        args,
        run=_run,
        on_signal=ExitCode.INTERRUPTED,
    )


if __name__ == '__main__':
    sys.exit(main())
