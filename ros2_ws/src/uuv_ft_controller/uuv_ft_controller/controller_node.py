"""
Controller node (one per vehicle, node ``controller`` in namespace ``/uuv_<i>``).

A controller knows only its slice of the mission (uuv_ft_controller.slice: its slot,
its neighbours' indices and slots, its gains; the launcher writes one file per controller).
Subscribes ``odom`` and ``accel`` (its own vehicle; with a ``sensors`` section ``imu``, ``dvl``
and ``usbl`` instead, node_sensors.py, the IMU pacing it) and, in a consensus mission, its
``inbox``: its neighbours' broadcasts as
the acoustic channel delivers them, the only way it hears of another vehicle; a pinned
controller evaluates the reference from the path geometry of its slice. At every
sample (an odom/accel pair with the same stamp) it steps the controller (the fused
one-vehicle step of scalar.py where it covers the gains, else :class:`FixedTimeController`
with N = 1, which a test pins it to) and, only when the trigger fires, publishes
``wrench`` and a ``trigger`` event; in a consensus mission its broadcast trigger then
decides whether it sends its state on ``broadcast`` (with a ``broadcast_trigger`` event);
with ``content: path`` its error source, frames and range-and-bearing contacts are
node_path.py's.
On ``sync`` it announces that it is ready (both modes), acknowledges each sample (lockstep,
and in real time with ``acknowledge_samples``, so that the plant times its response) and
sends a liveness heartbeat (real time). At exit it writes a JSON report
(published counts, samples, events, inter-event times, final error).
Every stream it subscribes must have exactly one publisher (uuv_node_runtime.runguard): a second
one ends it with status 6 (FOREIGN_PUBLISHER) and one line naming it, checked from the spin
loop's wall-clock hook, never per sample.

Its gains are ROS parameters ``gains.<field>`` (gain_params.py, the slice's values unless given
with ``-p``); ``gains.L`` and ``gains.trigger`` can be set while the fleet runs (validated) and
take effect at the next sample the node handles.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import TimeReference
from uuv_msgs_py import cdr, messages, names, qos
from uuv_msgs_py.reference import PathReference
from uuv_node_runtime.lifecycle import (declare_parameters, emit, ExitCode, NodeFailure, Param,
                                        run_node, spin_until_shutdown, wait_for_readers)
from uuv_node_runtime.runguard import run_id, StreamGuard

from .ack_batch import batch_if_composed
from .consensus import BroadcastTrigger, ConsensusTracking
from .error_source import ReferenceTracking
from .gain_params import check_change, coerce_numbers, declare_gains
from .gains import ObserverKind
from .node_navigation import NodeNavigation
from .node_path import NodePath
from .node_sensors import NodeSensors
from .scalar import vehicle_step
from .scenario import load_scenario, Scenario, ScenarioError
from .slice import load_slice, slice_for

ABSURD_POSITION_M = 1e6
"""Positions beyond this (m) are corrupt, not physics."""
ABSURD_SPEED = 1e3
"""Speeds beyond this (m/s, rad/s) are corrupt."""
ABSURD_ACCEL = 1e4
"""Accelerations beyond this (m/s^2, rad/s^2) are corrupt."""
MAX_VEHICLES = 9999
"""Largest fleet (and vehicle index) the parameters accept."""
MAX_WAIT_S = 1e9
"""Largest end time or timeout the parameters accept (s; the mission's cap on its duration)."""
DELIVER_TIMEOUT_S = 5.0
"""A controller that ends on its own waits at most this long (wall) after the mission's last
sample until every reliable reader (the plant, the recorder) has acknowledged every message it
sent (``wait_for_all_acked``; measured: about 2.7 s, Fast DDS's readers acknowledge at its
writers' 3 s heartbeat). The plant waits for its own readers likewise before it ends, so the
plant host's readers are still there; one that has gone would hold the wait until its lease
ends (20 s), hence the bound, after which the controller ends anyway and says so."""
PARAMETERS = (
    Param('scenario', '', "scenario file (YAML, or the launcher's JSON); empty: the built-in "
          'paper mission'),
    Param('lockstep', True, 'true: acknowledge every sample on sync (lockstep); false: real time, '
          'send a liveness heartbeat instead'),
    Param('record', True, 'a recorder subscribes too: wait for its wrench and trigger '
          'subscriptions before saying ready'),
    Param('report', '', 'path of the JSON report written at exit; empty: none'),
    Param('acknowledge_samples', False, 'real time: also acknowledge every sample on sync, so '
          'that the plant can time the controller response (lockstep always does)'),
    Param('slice', '', "this controller's slice of the mission (JSON written by the launcher); "
          "empty: cut from 'scenario' (a node started by hand)"),
    Param('vehicle_index', 0, "this controller's vehicle i (1..N of the scenario); 0: from the "
          'namespace /uuv_<i>', f'0..{MAX_VEHICLES}', 0, MAX_VEHICLES),
    Param('end_at_s', -1.0, "the mission's last sample time (s): once the sample stamped then "
          'is handled, wait until its readers have every message it sent (at most '
          f'{DELIVER_TIMEOUT_S:g} s), then exit 0; < 0: run until stopped (a controller on the '
          "plant's host, which the launcher stops)", f'in [-1, {MAX_WAIT_S:g}] s', -1.0,
          MAX_WAIT_S),
    Param('start_timeout_s', 0.0, 'with end_at_s: exit 4 if no sample has come this many wall '
          'seconds after the start (the plant never started); 0: wait for ever',
          f'in [0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S),
    Param('idle_exit_s', 0.0, 'with end_at_s: exit 1 if no sample has come this many wall '
          'seconds after the last one (the plant or the link is gone); 0: wait for ever',
          f'in [0, {MAX_WAIT_S:g}] s', 0.0, MAX_WAIT_S),
)
"""A controller node's ROS parameters (read-only, validated by rclpy and here)."""
COMPOSED_PARAMETERS = (
    Param('vehicles', 1, 'N: the controllers of uuv_1..uuv_N run in this process',
          f'1..{MAX_VEHICLES}', 1, MAX_VEHICLES),
    Param('report_dir', '', 'folder of the reports (uuv_<i>_controller.json); empty: none'),
    Param('slice_dir', '', 'folder of the slices (uuv_<i>_slice.json); empty: cut from scenario'),
    Param('only', '', "the vehicles of this process, e.g. '1,3'; empty: 1..vehicles"),
)
"""The parameters of a process of composed controllers (``--composed``)."""


def _finite_or_none(x: float) -> float | None:
    """Return ``x``, or None if it is not finite (the linear baseline has no T_max)."""
    return x if math.isfinite(x) else None


def finite_within(x, bound: float) -> bool:
    """Return True if every entry (a sequence of floats) is finite and |x| < bound."""
    for v in x:  # a plain loop: per message, cheaper than all() over a generator
        if not abs(v) < bound:  # NaN compares False, inf is not < bound
            return False
    return True


class ControllerNode(Node):
    def __init__(
        self, namespace: str | None = None, overrides: list[Parameter] | None = None
    ) -> None:
        """``namespace``/``overrides``: for composition (several controllers in one process)."""
        kw = {} if namespace is None else {'namespace': namespace}
        super().__init__(
            'controller',
            parameter_overrides=[Parameter('use_sim_time', value=False), *(overrides or [])],
            **kw,
        )
        v = declare_parameters(self, PARAMETERS)
        self.lockstep = bool(v['lockstep'])
        self.record = bool(v['record'])
        self.ack_samples = self.lockstep or bool(v['acknowledge_samples'])
        self.ack_batch = None  # composed: one acknowledgement per process and sample (ack_batch)
        self._alive_samples = 0  # samples handled at the last liveness heartbeat (real time)
        self.report_path = v['report']
        # Ending on its own (a controller on another host: run_fleet --role controllers).
        self.end_at_s = float(v['end_at_s'])
        self.start_timeout_s = float(v['start_timeout_s'])
        self.idle_exit_s = float(v['idle_exit_s'])
        self.last_sample_wall = time.monotonic()  # the start, until the first sample
        self.finished = False  # the sample at end_at_s handled
        idx = int(v['vehicle_index'])
        if v['slice']:
            sl = load_slice(v['slice'])
            if idx > 0 and idx != sl.vehicle:
                raise ScenarioError(f'vehicle_index = {idx}: the slice is of uuv_{sl.vehicle}')
        else:
            sc: Scenario = load_scenario(v['scenario']) if v['scenario'] else Scenario()
            sl = slice_for(sc, idx if idx > 0 else names.vehicle_index(self.get_namespace()))
        # The gains as ROS parameters gains.<field> (gain_params.py): the slice's unless given
        # on the command line (validated: a bad one is one line, exit 2).
        gains = declare_gains(self, sl.gains)
        if gains != sl.gains:
            sl = dataclasses.replace(sl, gains=gains)
        self.slice = sl
        self.started_with = {'scenario': v['scenario'], 'slice': v['slice']}
        self.i = sl.vehicle
        nominal = sl.model  # the mission's vehicle (VehicleParams() unless it names one)
        # One vehicle's step: the fused float path where it covers the gains (scalar.py).
        self.ctrl = vehicle_step(sl.gains, nominal, sl.saturate,
                                 sample_period_s=sl.sample_period_s)
        self.dt_ns = int(round(sl.sample_period_s * 1e9))
        # The stamp of the last sample, on the plant's grid (k * dt_ns), if this node ends itself.
        self.end_at_ns = (int(round(self.end_at_s * 1e9 / self.dt_ns)) * self.dt_ns
                          if self.end_at_s >= 0 else None)
        self.run_id = run_id()
        # The backstop: each subscription reports every publisher matched (runguard).
        self.guard = StreamGuard(self)
        self.foreign_raised = False
        # Per-sample values are lists of 3 floats (the fused step's inputs).
        self._odom: dict[int, tuple[list, list] | None] = {}
        self._accel: dict[int, list | None] = {}
        self._last_good: tuple[list, list, list] | None = None
        # The wrench the vehicle applies (the plant's echo; zero until the first one).
        self._applied = [0.0, 0.0, 0.0]
        self.echoes = 0
        self.samples = 0
        self.events = 0
        self.rejected = 0
        self.last_event_t: float | None = None
        self.inter_event: list[float] = []
        self.last_wrench_t = 0.0
        self.last_eta_e = None
        self.published = {names.WRENCH: 0, names.TRIGGER: 0}
        # The navigation filter between measurements and law (node_navigation.py), if any.
        self.nav = NodeNavigation(self, sl, nominal) if sl.navigation.active else None
        self.consensus = sl.consensus
        self.inbox_taken = 0  # inbox messages taken (lockstep receipts count them)
        self.path: NodePath | None = None  # content: path (node_path.py)
        self.heard: dict[int, int] = {}  # neighbour -> broadcasts of it taken
        # Per-sample messages travel as CDR bytes (uuv_msgs_py.cdr): odom/accel
        # subscriptions are raw, wrench and sync are published as bytes built with struct.
        self._wrench_prefix = cdr.stamped_cdr_prefix(names.base_frame(self.i))
        self.wrench_pub = self.create_publisher(WrenchStamped, names.WRENCH, qos.CONTROL)
        self.trigger_pub = self.create_publisher(DiagnosticArray, names.TRIGGER, qos.CONTROL)
        self.sync_pub = self.create_publisher(TimeReference, names.SYNC, qos.CONTROL)
        # Real time: only the newest sample waits (a late controller skips, qos.LATEST).
        sensor = qos.SENSOR if self.lockstep else qos.LATEST
        self.sensors = None
        if sl.sensors:  # the IMU paces the controller; its readings go to the filter
            self.sensors = NodeSensors(self, self._on_sensor_sample, self.lockstep, self.dt_ns,
                                       ABSURD_ACCEL)
        else:
            self.create_subscription(Odometry, names.ODOM, self._on_odom, sensor, raw=True,
                                     event_callbacks=self.guard.callbacks(names.ODOM))
        # The odometry-only observer needs no acceleration: no subscription at all then.
        self.uses_accel = sl.gains.observer is not ObserverKind.ODOMETRY and not sl.sensors
        if self.uses_accel:
            self.create_subscription(AccelStamped, names.ACCEL, self._on_accel, sensor,
                                     raw=True, event_callbacks=self.guard.callbacks(names.ACCEL))
        # Only a pinned vehicle knows the reference (its slice holds the path's geometry).
        reference = PathReference(sl.reference) if sl.pinned else None
        if self.consensus:
            self._create_consensus_endpoints(sl)
        self.create_subscription(WrenchStamped, names.WRENCH_APPLIED, self._on_applied,
                                 qos.CONTROL, raw=True,
                                 event_callbacks=self.guard.callbacks(names.WRENCH_APPLIED))
        self.source: ReferenceTracking | ConsensusTracking
        self._errors1 = None  # the float form of the error source, where it has one
        if not self.consensus:
            self.source = ReferenceTracking(reference, np.array([sl.offset]))
            self._errors1 = self.source.errors1
        elif self.path is not None:
            self.source = self.path.source
        else:
            self.source = ConsensusTracking(sl.offset, sl.neighbours, sl.pinning_gain,
                                            reference, sl.formation_frame,
                                            sl.broadcast.predictor)
        # gains.L and gains.trigger can change while running: validated here, applied after
        # rclpy has stored them (between two samples: from the next one on). Registered last,
        # so that the declarations above do not run them.
        self._retuned = None
        self.add_pre_set_parameters_callback(coerce_numbers)
        self.add_on_set_parameters_callback(self._check_gains)
        self.add_post_set_parameters_callback(self._apply_gains)

    def _create_consensus_endpoints(self, sl) -> None:
        """Create the broadcast trigger, the broadcast publishers and the inbox subscription."""
        if sl.path_scheme:
            self.path = NodePath(self, sl)
            self.bcast = self.path.trigger
        else:
            self.bcast = BroadcastTrigger(sl.broadcast, sl.channel, self.i, sl.team_size,
                                          sl.sample_period_s)
        self._bcast_prefix = cdr.odometry_cdr_prefix(self.i)
        self.broadcast_pub = self.create_publisher(Odometry, names.BROADCAST, qos.CONTROL)
        self.btrig_pub = self.create_publisher(DiagnosticArray, names.BROADCAST_TRIGGER,
                                               qos.CONTROL)
        self.published[names.BROADCAST] = 0
        self.published[names.BROADCAST_TRIGGER] = 0
        self.create_subscription(Odometry, names.INBOX, self._on_inbox, qos.CONTROL,
                                 raw=True, event_callbacks=self.guard.callbacks(names.INBOX))

    def _check_gains(self, params: list[Parameter]) -> SetParametersResult:
        """Refuse a change of gains.L or gains.trigger that the gains do not allow (why)."""
        gains, why = check_change(self.slice.gains, params)
        self._retuned = gains
        return SetParametersResult(successful=gains is not None, reason=why)

    def _apply_gains(self, params: list[Parameter]) -> None:
        """Switch the trigger rule to the accepted gains from the next sample on."""
        gains, self._retuned = self._retuned, None
        if gains is None or gains == self.slice.gains:
            return
        self.ctrl.retune(gains)
        self.slice = dataclasses.replace(self.slice, gains=gains)  # threshold_L of the events
        said = ', '.join(f'{p.name} = {p.value}' for p in params if p.name.startswith('gains.'))
        self.get_logger().info(f'{said}: from the next sample on ({self.samples} handled)')

    @property
    def channel_taken(self) -> int:
        """Messages taken from the channel node: inbox, and contacts (the receipts count them)."""
        return self.inbox_taken + (0 if self.path is None else self.path.contacts_taken)

    def _on_inbox(self, data: bytes) -> None:
        """Take a neighbour's broadcast as the channel delivered it (sender in child_frame_id)."""
        if self.path is not None:
            self.inbox_taken += 1
            stamp, j = self.path.take_frame(data)
            self._inbox_receipt(stamp, j)
            return
        stamp, eta, nu = cdr.odometry_from_cdr(data)
        self.inbox_taken += 1
        try:
            j = names.vehicle_index(cdr.odometry_child_frame(data))
        except ValueError:
            j = 0
        if not (finite_within(eta[:2], ABSURD_POSITION_M) and finite_within(eta[2:], 1e3)
                and finite_within(nu, ABSURD_SPEED)) or j == 0:
            self._reject('inbox message', stamp, f'eta={eta.tolist()} nu={nu.tolist()}')
        elif self.source.receive(j, stamp * 1e-9, eta, nu):
            self._inbox_receipt(stamp, j)
            return
        self._inbox_receipt(stamp, 0)

    def _inbox_receipt(self, stamp: int, j: int) -> None:
        """Count a broadcast of j taken (0: none); in lockstep, acknowledge it to the plant."""
        if j:
            self.heard[j] = self.heard.get(j, 0) + 1
        if self.lockstep:  # the plant's channel waits for this receipt before the next sample
            self.sync_pub.publish(cdr.sync_cdr(self.i, stamp * 1e-9, float(self.channel_taken),
                                               cdr.SYNC_INBOX))

    def announce(self) -> None:
        """
        Announce readiness, then liveness; the spin loop calls this every 0.1 s (wall).

        Before the first sample: the readiness hand-shake. The controller tells the plant on
        ``sync`` (source ``ready``) that its wrench (and, when recording, trigger; in a
        consensus mission, broadcast) subscribers are matched; repeated until the first sample
        arrives.
        After it, in real time only: a liveness heartbeat (source ``alive``) so that the plant can
        declare a silent controller dead as lockstep does from its acknowledgements.
        """
        if self.samples > 0:
            # Real time: a controller that acknowledged a sample since the last heartbeat has
            # told the plant that it lives (an acknowledgement counts as heard, uuv_plant.acks).
            acked = self.ack_samples and self.samples > self._alive_samples
            if not self.lockstep and not acked:
                self.sync_pub.publish(
                    cdr.sync_cdr(self.i, 0.0, self.last_wrench_t, cdr.SYNC_ALIVE)
                )
            self._alive_samples = self.samples
            return
        need = 2 if self.record else 1
        matched = self.wrench_pub.get_subscription_count() >= need and (
            not self.record or self.trigger_pub.get_subscription_count() >= 1
        ) and (self.nav is None or self.nav.matched(self.record))
        if self.consensus:  # the channel (and the recorder) hear the broadcasts
            matched = matched and self.broadcast_pub.get_subscription_count() >= need and (
                not self.record or self.btrig_pub.get_subscription_count() >= 1)
        if matched:
            # time_ref 1 s: this controller subscribes /uuv_i/accel (the plant waits for it).
            uses = 1.0 if self.uses_accel else 0.0
            self.sync_pub.publish(cdr.sync_cdr(self.i, 0.0, uses, cdr.SYNC_READY))

    # --- samples -----------------------------------------------------------------------------
    def _on_odom(self, data: bytes) -> None:
        """Take serialized Odometry of this vehicle; a non-finite or absurd one is rejected."""
        stamp, eta, nu = cdr.odometry_lists_from_cdr(data)
        if not (
            finite_within(eta[:2], ABSURD_POSITION_M)
            and finite_within(eta[2:], 1e3)
            and finite_within(nu, ABSURD_SPEED)
        ):
            self._reject('odometry', stamp, f'eta={eta} nu={nu}')
            self._odom[stamp] = None
        else:
            self._odom[stamp] = (eta, nu)
        self._try_sample(stamp)

    def _on_accel(self, data: bytes) -> None:
        """Take serialized AccelStamped of this vehicle; non-finite or absurd: rejected at once."""
        stamp, a_b = cdr.stamped_list_from_cdr(data)
        if not finite_within(a_b, ABSURD_ACCEL):
            self._reject('acceleration', stamp, f'a_b={a_b}')
            self._accel[stamp] = None
        else:
            self._accel[stamp] = a_b
        self._try_sample(stamp)

    def check_graph(self) -> None:
        """
        Raise NodeFailure(FOREIGN_PUBLISHER) if a subscribed stream has a second publisher.

        From the spin loop's hook (every 0.1 s wall): the matches are known at once, the
        graph's publisher counts are looked at once per wall second (runguard.StreamGuard).
        """
        v = self.guard.check()
        if v is None or self.foreign_raised:
            return
        self.foreign_raised = True
        node = f'/{names.vehicle_name(self.i)}/controller'
        t = round((self.samples - 1) * self.dt_ns * 1e-9, 6) if self.samples else None
        emit('foreign_publisher', by=node, t_s=t, **v.to_dict())
        self.get_logger().error(v.line())
        raise NodeFailure(ExitCode.FOREIGN_PUBLISHER, v.line())

    def check_alone(self) -> None:
        """
        Raise NodeFailure if a controller that ends on its own waited too long for a sample.

        Only with ``end_at_s`` (a controller on another host than the plant, which no launcher
        stops): ``start_timeout_s`` before the first sample (exit 4), ``idle_exit_s`` after it
        (exit 1), both on the wall clock; 0 disables each.
        """
        if self.end_at_ns is None or self.finished:
            return
        waited = time.monotonic() - self.last_sample_wall
        node = f'/{names.vehicle_name(self.i)}/controller'
        if self.samples == 0 and 0 < self.start_timeout_s < waited:
            raise NodeFailure(ExitCode.NOT_READY, (
                f'{node}: no sample within {self.start_timeout_s:g} s of the start: the plant '
                'never started the mission (is every controller of the fleet running?)'))
        if self.samples > 0 and 0 < self.idle_exit_s < waited:
            t = (self.samples - 1) * self.dt_ns * 1e-9
            raise NodeFailure(ExitCode.FAILURE, (
                f'{node}: no sample for {self.idle_exit_s:g} s after t = {t:.3f} s: the plant '
                'or the link to it is gone'))

    def deliver(self, deadline: float) -> None:
        """Wait until ``deadline`` (monotonic) at most for every reader to have every message."""
        late = wait_for_readers(self, deadline)
        if late:
            self.get_logger().warning(f'not every message acknowledged within '
                                      f'{DELIVER_TIMEOUT_S:g} s on {", ".join(late)}')

    def _reject(self, what: str, stamp: int, values: str) -> None:
        self.rejected += 1
        self.get_logger().warning(
            f'rejected {what} at t={stamp * 1e-9:.3f} s (non-finite or '
            f'absurd: {values}); the last good value stays in use '
            f'({self.rejected} rejected so far)'
        )

    def _try_sample(self, stamp: int) -> None:
        if stamp not in self._odom:
            return
        if self.uses_accel and stamp not in self._accel:
            return
        odom = self._odom.pop(stamp)
        a_b = self._accel.pop(stamp) if self.uses_accel else [0.0, 0.0, 0.0]
        self._arrived(stamp)
        for d in (self._odom, self._accel):  # drop anything older (real-time mode may skip)
            if d:
                for s in [s for s in d if s < stamp]:
                    del d[s]
        if odom is None or a_b is None:
            if self._last_good is None:  # nothing good yet: no control at this sample
                self._ack(stamp)
                return
            last_eta, last_nu, last_a = self._last_good
            eta, nu = odom if odom is not None else (last_eta, last_nu)
            a_b = a_b if a_b is not None else last_a
        else:
            eta, nu = odom
        self._last_good = (eta, nu, a_b)
        if self.samples == 0:
            self._unwrapped_psi = eta[2]
        # Keep yaw continuous across +-pi so the observer's eta_dot/eta stay consistent.
        self._unwrapped_psi += math.remainder(eta[2] - self._unwrapped_psi, 2 * math.pi)
        eta = [eta[0], eta[1], self._unwrapped_psi]
        self._step(stamp, eta, nu, a_b)

    def _arrived(self, stamp: int) -> None:
        """Note a sample's arrival (wall clock; the last one, with ``end_at_s``)."""
        self.last_sample_wall = time.monotonic()
        if self.end_at_ns is not None and stamp >= self.end_at_ns:
            self.finished = True

    def _on_sensor_sample(self, stamp: int, reading: dict) -> None:
        """Step a sample of the sensors (an IMU message and the aiding held for it)."""
        self._arrived(stamp)
        self._step(stamp, None, None, None, reading)

    def _step(self, stamp: int, eta, nu, a_b, reading: dict | None = None) -> None:
        """Navigation (if any), law, trigger of one sample; ``reading``: the sensors' input."""
        t = stamp * 1e-9
        self.samples += 1
        L_noise = None
        if self.nav is not None:  # the estimate, not the measurement, goes to the law
            tau_nav = (0.0, 0.0, 0.0) if self.samples == 1 else self._applied
            if reading is not None:
                eta, nu, a_b, L_noise = self.nav.sample_reading(t, tau_nav, reading)
            else:
                eta, nu, a_b, L_noise = self.nav.sample(t, tau_nav, eta, nu, a_b)
        if self._errors1 is not None:
            eta_e, nu_d = self._errors1(t, eta)
        else:
            e, nd = self.source.errors(t, np.array([eta]))
            eta_e, nu_d = e[0].tolist(), nd[0].tolist()
        applied = None if self.samples == 1 else self._applied
        out = self.ctrl.step(eta, nu, a_b, eta_e, nu_d, tau_applied=applied, L_noise=L_noise)
        self.last_eta_e = out.eta_e
        if out.event:
            self.events += 1
            inter = 0.0 if self.last_event_t is None else t - self.last_event_t
            if self.last_event_t is not None:
                self.inter_event.append(inter)
            self.last_event_t = t
            self.wrench_pub.publish(cdr.wrench_cdr(self._wrench_prefix, t, list(out.tau)))
            self.trigger_pub.publish(
                cdr.trigger_event_cdr(
                    self.i,
                    t,
                    self.events,
                    float(out.chi),
                    self.slice.gains.L,
                    inter,
                    out.e0_norm,
                    out.cause,
                )
            )
            self.published[names.WRENCH] += 1
            self.published[names.TRIGGER] += 1
            self.last_wrench_t = t
        if self.consensus:
            self._maybe_broadcast(stamp, t, np.array(eta), np.array(nu), np.array(out.eta_e),
                                  np.array(nu_d))
        self._ack(stamp)

    def _maybe_broadcast(self, stamp: int, t: float, eta: np.ndarray, nu: np.ndarray,
                         eta_e: np.ndarray, nu_d: np.ndarray) -> None:
        k = int(round(stamp / self.dt_ns))
        if self.path is not None:
            said = self.path.speak(k, stamp, eta)
            if said is None:
                return
            data, drift, cause = said
            self.broadcast_pub.publish(data)
            self.btrig_pub.publish(messages.broadcast_event(
                self.i, t, self.bcast.seq, drift, self.bcast.spec.drift_m, cause))
        else:
            said = self.bcast.speak(k, self.source.informed, eta, nu, eta_e, nu_d)
            if said is None:
                return
            d, b_eta, b_nu = said
            self.broadcast_pub.publish(cdr.odometry_cdr(self._bcast_prefix, t, b_eta, b_nu))
            self.btrig_pub.publish(messages.broadcast_event(self.i, t, d.seq, d.drift_m,
                                                            d.threshold_m, d.cause))
        self.published[names.BROADCAST] += 1
        self.published[names.BROADCAST_TRIGGER] += 1
        if self.lockstep:  # before the acknowledgement, on the same (ordered) topic
            self.sync_pub.publish(cdr.sync_cdr(self.i, t, float(self.bcast.seq),
                                               cdr.SYNC_BROADCAST))

    def _on_applied(self, data: bytes) -> None:
        """Take the plant's wrench_applied echo: what the vehicle applies from its stamp on."""
        stamp, tau = cdr.wrench_from_cdr(data)
        if not finite_within(tau, 1e6):
            self._reject('applied wrench', stamp, f'tau={tau.tolist()}')
            return
        self._applied = tau.tolist()
        self.echoes += 1
        if self.lockstep:  # the plant waits for this receipt before the next sample
            self.sync_pub.publish(cdr.sync_cdr(self.i, stamp * 1e-9, self.last_wrench_t,
                                               cdr.SYNC_APPLIED))

    def _ack(self, stamp: int) -> None:
        if self.ack_batch is not None:
            self.ack_batch.ack(self.i, stamp, self.last_wrench_t)
        elif self.ack_samples:
            self.sync_pub.publish(cdr.sync_cdr(self.i, stamp * 1e-9, self.last_wrench_t))

    def report(self) -> dict:
        ie = self.inter_event
        e = self.last_eta_e
        rep = {
            'node': f'/{names.vehicle_name(self.i)}/controller',
            'run_id': self.run_id,
            'vehicle': names.vehicle_name(self.i),
            'samples': self.samples,
            'events': self.events,
            'rejected_measurements': self.rejected,
            'applied_echoes': self.echoes,
            'published': {
                f'/{names.vehicle_name(self.i)}/{k}': v for k, v in {
                    **self.published,
                    **({} if self.nav is None else {names.NAV: self.nav.published})}.items()
            },
            'min_inter_event_s': min(ie) if ie else None,
            'mean_inter_event_s': (sum(ie) / len(ie)) if ie else None,
            'final_position_error_m': None if e is None else float(math.hypot(e[0], e[1])),
            'final_yaw_error_rad': None if e is None else float(e[2]),
            'fixed_time_bound_s': _finite_or_none(self.ctrl.fixed_time_bound_s),
            'pinned': self.slice.pinned,
            'started_with': self.started_with,  # the files this node read
            'neighbours': [j for j, _, _ in self.slice.neighbours],
            # What this node listens to (a test checks that nothing leaks past the channel).
            'subscribed': sorted(sub.topic_name for sub in self.subscriptions
                                 if sub.topic_name != '/parameter_events'),
            'foreign': None if self.guard.violation is None else self.guard.violation.to_dict(),
        }
        if self.consensus:
            rep['broadcasts'] = self.bcast.seq
            rep['broadcast_opportunities'] = getattr(self.bcast, 'opportunities', None)
            rep['inbox_taken'] = self.inbox_taken
            rep['heard'] = {names.vehicle_name(j): c for j, c in sorted(self.heard.items())}
            if self.path is not None:
                rep['path'] = self.path.report()
        if self.report_path:
            Path(self.report_path).write_text(json.dumps(rep, indent=1))
        return rep


class _MissionOver(Exception):
    """Every node of the process has handled the mission's last sample (``end_at_s``)."""


def _spin(nodes: list[ControllerNode], ex) -> None:
    # The hand-shake runs on the wall clock (before /clock exists), from the spin loop, not a
    # timer.
    # The backstop's check rides on the same hook (runguard: at most once per wall second).
    def hook() -> None:
        for node in nodes:
            node.announce()
            node.check_graph()
            node.check_alone()
        if nodes[0].ack_batch is not None and not nodes[0].lockstep:
            nodes[0].ack_batch.flush_stale()  # real time: a gathering the rest skipped
        if all(n.end_at_ns is not None and n.finished for n in nodes):
            raise _MissionOver

    try:
        spin_until_shutdown(nodes, 0.1, hook, executor=ex)
    except _MissionOver:
        deadline = time.monotonic() + DELIVER_TIMEOUT_S
        for node in nodes:
            node.deliver(deadline)


def _finish(node: ControllerNode, _code) -> None:
    """Write the report; a second publisher matched after the last hook still ends it (6)."""
    node.report()
    if node.guard.violation is not None and not node.foreign_raised:
        node.foreign_raised = True
        raise NodeFailure(ExitCode.FOREIGN_PUBLISHER, node.guard.violation.line())


def _run(make, args) -> int:
    return run_node(make, 'controller', (ScenarioError, ValueError), _finish, args, run=_spin)


def main(args=None) -> int:
    """One controller node in this process (namespace from --ros-args -r __ns:=/uuv_<i>)."""
    return _run(ControllerNode, args)


def composed_main(args=None) -> int:
    """
    Composition: the controllers of vehicles 1..N as N nodes in one process and one executor.

    Parameters (global ``-p``): ``vehicles`` N, ``report_dir`` (reports as
    uuv_<i>_controller.json), and the ones of :class:`ControllerNode` (scenario, lockstep,
    record).
    """

    def make():
        probe = rclpy.create_node('controllers_config')
        try:
            v = declare_parameters(probe, COMPOSED_PARAMETERS)
            n, report_dir = int(v['vehicles']), v['report_dir']
        finally:
            probe.destroy_node()
        nodes = []
        slice_dir = v['slice_dir']
        try:
            only = [int(x) for x in v['only'].split(',')] if v['only'].strip() else []
        except ValueError:
            only = [0]
        if any(not 1 <= i <= MAX_VEHICLES for i in only):
            raise ValueError(f"parameter only = {v['only']!r}: allowed vehicle indices joined "
                             'by commas, e.g. 1,3')
        for i in only or range(1, n + 1):
            vn = names.vehicle_name(i)
            rep = str(Path(report_dir) / f'{vn}_controller.json') if report_dir else ''
            sl = str(Path(slice_dir) / f'{vn}_slice.json') if slice_dir else ''
            nodes.append(
                ControllerNode(
                    namespace='/' + vn,
                    overrides=[
                        Parameter('vehicle_index', value=i),
                        Parameter('report', value=rep),
                        Parameter('slice', value=sl),
                    ],
                )
            )
        batch_if_composed(nodes)
        return nodes

    return _run(make, args)


if __name__ == '__main__':
    sys.exit(composed_main() if '--composed' in sys.argv else main())
