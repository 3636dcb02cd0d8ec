"""
A run as data, what a ROS launch description is: the nodes to start and the files they read.

Pure: nothing is started or written here. launch.supervisor runs a plan, runfolder.write_plan
writes its files. The launch facts (lockstep, recorder, acknowledgements, the plant's timeouts)
travel once, in the mission's ``run.launch`` (:class:`LaunchSettings`); every node parameter
that says them is derived from it here, on the plant's host and on a controllers' host alike.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from uuv_bringup.viewer import viewer_core
from uuv_ft_controller.scenario import Scenario
from uuv_ft_controller.slice import slice_for
from uuv_msgs_py import names
from uuv_msgs_py.contacts import scanned

__all__ = ['LaunchSettings', 'NodeSpec', 'LaunchPlan', 'FleetOptions', 'ViewOptions',
           'fleet_plan', 'join_plan', 'joined_plan', 'controller_params', 'ROLES',
           'DEFAULT_ACK_TIMEOUT_S', 'DEFAULT_RECORDER_TIMEOUT_S', 'DEFAULT_READY_TIMEOUT_S',
           'START_MARGIN_S', 'IDLE_MARGIN_S',
           'CONTROLLER_MODULE', 'RUN_FOLDERS', 'COMPOSE_FROM_VEHICLES', 'composed',
           'REAL_TIME_NICE', 'NICE_ENV', 'nice_for']

COMPOSE_FROM_VEHICLES = 2
"""Teams of this many vehicles or more run their controllers composed (one process, one node per
vehicle) unless ``--separate``: measured in docs/speed.md (round five), a composed process
costs about two thirds of the CPU per graph run at 3 vehicles and half from 10 on. ``--separate``
gives each controller its own process, so one that dies or stalls takes only its vehicle with
it (what the fault and stall tests exercise)."""
REAL_TIME_NICE = MappingProxyType({'plant': -10, 'controller': -5, 'recorder': -5})
"""In real time, the niceness (Linux ``nice``) each role's process asks for; the reference and
the viewer stay at 0. The plant keeps the wall clock, so it gets a core first; the controllers
and the recorder share what is left alike, ahead of other work on the machine (a design
choice: docs/speed.md, round five, has the A/B runs: no difference on a quiet machine, fewer
late samples under load in one of two loaded comparisons).
Raising a priority needs root or CAP_SYS_NICE; without it the run goes on at 0 and says so.
Measurement setting: ``UUV_REAL_TIME_NICE=off`` in the launcher's environment keeps every
process at 0 (docs/speed.md's comparison)."""
NICE_ENV = 'UUV_REAL_TIME_NICE'


def nice_for(role: str, lockstep: bool, env: Mapping[str, str] | None = None) -> int:
    """Return the niceness a node of ``role`` asks for: :data:`REAL_TIME_NICE` in real time."""
    if lockstep or (env or {}).get(NICE_ENV) == 'off':
        return 0
    return REAL_TIME_NICE.get(role, 0)


DEFAULT_ACK_TIMEOUT_S = 5.0
"""The plant's silence timeout (s) before it declares a controller dead."""
DEFAULT_RECORDER_TIMEOUT_S = 60.0
"""``--recorder-timeout``: a recorder silent this long (wall s) is declared dead (exit 3)."""
DEFAULT_READY_TIMEOUT_S = 120.0
"""The plant's wait for the hand-shake (s): the slowest start measured is under 10 s."""
START_MARGIN_S = 30.0
"""A joined controller waits for its first sample the plant's hand-shake timeout and this (s)."""
IDLE_MARGIN_S = 5.0
"""A joined controller gives up after twice the plant's silence timeout and this (s)."""
CONTROLLER_MODULE = 'uuv_ft_controller.controller_node'
RUN_FOLDERS = ('logs', 'reports', 'slices')
"""The folders of a run's work folder, made before anything is written in it."""

ROLES = ('recorder', 'reference', 'viewer', 'controller', 'plant', 'join')
"""What a node is to the supervisor: the plant's end ends the mission; the recorder is
stopped after the nodes it records (and drained at a normal end); the viewer last."""


@dataclass(frozen=True)
class LaunchSettings:
    """
    The plant host's launch facts: ``run.launch`` of the mission (uuv_msgs_py.mission).

    The one carrier, because it is the only one that reaches a controllers' host (hosts share
    no files; /mission/config is latched) and it is recorded in the bag with the run.
    """

    lockstep: bool = True
    record: bool = True
    acknowledge_samples: bool = False
    ack_timeout_s: float = DEFAULT_ACK_TIMEOUT_S
    ready_timeout_s: float = DEFAULT_READY_TIMEOUT_S

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def of(cls, sc: Scenario) -> LaunchSettings:
        """Return the settings in ``sc.run.launch`` (defaults for keys an older run lacks)."""
        launch = dict(sc.run.launch) if sc.run is not None else {}
        kinds = {f.name: type(f.default) for f in fields(cls)}
        return cls(**{k: kinds[k](launch[k]) for k in kinds if k in launch})


@dataclass(frozen=True)
class NodeSpec:
    """One node process: started as ``python -m MODULE [ARGS] --ros-args -p k:=v ...``."""

    name: str
    """The launcher's name of it (``uuv_1/controller``; its log ``logs/uuv_1_controller.log``)."""
    module: str
    role: str
    """One of :data:`ROLES`."""
    params: Mapping[str, Any]
    env: Mapping[str, str]
    namespace: str | None = None
    args: tuple[str, ...] = ()
    """Arguments before ``--ros-args`` (``--composed``)."""
    nice: int = 0
    """The niceness its process asks for at start (:func:`nice_for`)."""


@dataclass(frozen=True)
class LaunchPlan:
    """Nodes in start order and the files they read (path in the work folder -> JSON)."""

    nodes: tuple[NodeSpec, ...]
    files: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    folders: tuple[str, ...] = ()

    def node(self, role: str) -> NodeSpec | None:
        """Return the first node of ``role``, or None."""
        return next((n for n in self.nodes if n.role == role), None)

    def of_role(self, role: str) -> tuple[NodeSpec, ...]:
        return tuple(n for n in self.nodes if n.role == role)


@dataclass(frozen=True)
class ViewOptions:
    """The live view (viewer.viewer_node): where it listens and how often it sends."""

    port: int = viewer_core.DEFAULT_PORT
    host: str = viewer_core.DEFAULT_HOST
    rate_hz: float = viewer_core.DEFAULT_RATE_HZ


@dataclass(frozen=True)
class FleetOptions:
    """What a fleet plan needs besides the mission (whose ``run.launch`` it reads)."""

    work: Path
    """The run's work folder: logs/, reports/, slices/, scenario.json."""
    bag: Path
    env: Mapping[str, str]
    controllers_here: bool = True
    """False: ``--role plant``, the controllers run on other hosts."""
    compose: bool | None = None
    """True: composed; False: one process per controller; None: by team size
    (:func:`composed`)."""
    rate_factor: float = 1.0
    max_bag_size_mb: float = 0.0
    max_bag_duration_s: float = 0.0
    view: ViewOptions | None = None
    recorder_timeout_s: float = DEFAULT_RECORDER_TIMEOUT_S
    """The plant declares a recorder silent this long (wall s) dead (uuv_plant.recorder_flow)."""


def controller_params(sc: Scenario, joined: bool = True) -> dict[str, Any]:
    """
    Return the launch parameters of a controller of ``sc`` (from ``run.launch``).

    ``joined``: a controller on another host than the plant, which ends itself after the
    mission's last sample (``end_at_s``) or when no sample comes (uuv_bringup.launch.remote).
    """
    s = LaunchSettings.of(sc)
    out: dict[str, Any] = {'lockstep': s.lockstep, 'record': s.record,
                           'acknowledge_samples': s.acknowledge_samples}
    if joined:
        out.update(end_at_s=(sc.n_samples - 1) * sc.sample_period_s,
                   start_timeout_s=s.ready_timeout_s + START_MARGIN_S,
                   idle_exit_s=2.0 * s.ack_timeout_s + IDLE_MARGIN_S)
    return out


def _slice_files(sc: Scenario, vehicles) -> dict[str, Any]:
    """Each controller's slice of the mission (uuv_ft_controller.slice), one file each."""
    return {f'slices/{names.vehicle_name(i)}_slice.json': slice_for(sc, i).to_dict()
            for i in vehicles}


def composed(vehicles: int, compose: bool | None) -> bool:
    """Whether ``vehicles`` controllers on one host run composed: as asked, else by team size."""
    return vehicles >= COMPOSE_FROM_VEHICLES if compose is None else bool(compose)


def _controllers(sc: Scenario, work: Path, env: Mapping[str, str], compose: bool | None,
                 only: tuple[int, ...] | None) -> tuple[NodeSpec, ...]:
    """Return the controller nodes: ``only`` None the whole fleet here, else a joined host's."""
    params = controller_params(sc, joined=only is not None)
    slices, reports = work / 'slices', work / 'reports'
    nice = nice_for('controller', params['lockstep'], env)
    if composed(sc.n_vehicles if only is None else len(only), compose):
        extra = {} if only is None else {'only': ','.join(map(str, only))}
        return (NodeSpec('controllers', CONTROLLER_MODULE, 'controller', {
            **params, 'slice_dir': str(slices),
            'vehicles': sc.n_vehicles if only is None else max(only), **extra,
            'report_dir': str(reports)}, env, args=('--composed',), nice=nice),)
    out = []
    for i in only or range(1, sc.n_vehicles + 1):
        vn = names.vehicle_name(i)
        out.append(NodeSpec(f'{vn}/controller', CONTROLLER_MODULE, 'controller', {
            **params, 'slice': str(slices / f'{vn}_slice.json'), 'vehicle_index': i,
            'report': str(reports / f'{vn}_controller.json')}, env, namespace='/' + vn,
            nice=nice))
    return tuple(out)


def fleet_plan(sc: Scenario, o: FleetOptions) -> LaunchPlan:
    """
    Return the plan of ``--role all`` (or ``plant``: no controllers) for the mission ``sc``.

    Start order: recorder, reference, viewer, controllers, plant; the plant starts the
    mission once every controller is ready and every subscriber matched.
    """
    s = LaunchSettings.of(sc)
    scenario, reports = str(o.work / 'scenario.json'), o.work / 'reports'
    nodes = []
    if s.record:
        nodes.append(NodeSpec('recorder', 'uuv_bringup.record.recorder_node', 'recorder', {
            'bag': str(o.bag), 'vehicles': sc.n_vehicles,
            'consensus': sc.communication is not None,
            'ground_truth': sc.ground_truth, 'navigation': sc.navigation.active,
            'sensors': sc.sensors is not None,
            'contacts': scanned(sc.communication, sc.safety),
            'max_bag_size_mb': float(o.max_bag_size_mb),
            'max_bag_duration_s': float(o.max_bag_duration_s),
            'report': str(reports / 'recorder.json')}, o.env,
            nice=nice_for('recorder', s.lockstep, o.env)))
    nodes.append(NodeSpec('reference', 'uuv_ft_controller.reference_node', 'reference', {
        'scenario': scenario, 'report': str(reports / 'reference.json')}, o.env))
    if o.view is not None:  # it serves clients; the mission never waits for it
        nodes.append(NodeSpec('viewer', 'uuv_bringup.viewer.viewer_node', 'viewer', {
            'vehicles': sc.n_vehicles, 'host': o.view.host, 'port': o.view.port,
            'rate_hz': float(o.view.rate_hz), 'report': str(reports / 'viewer.json'),
            'truth': sc.ground_truth}, o.env))
    if o.controllers_here:
        nodes += _controllers(sc, o.work, o.env, o.compose, None)
    nodes.append(NodeSpec('plant', 'uuv_plant.plant_node', 'plant', {
        'scenario': scenario, 'lockstep': s.lockstep, 'record': s.record,
        'rate_factor': o.rate_factor, 'ack_timeout_s': s.ack_timeout_s,
        'ready_timeout_s': s.ready_timeout_s, 'recorder_timeout_s': float(o.recorder_timeout_s),
        'report': str(reports / 'plant.json')}, o.env,
        nice=nice_for('plant', s.lockstep, o.env)))
    files = {'scenario.json': sc.to_dict(), **_slice_files(sc, range(1, sc.n_vehicles + 1))}
    return LaunchPlan(tuple(nodes), MappingProxyType(files), RUN_FOLDERS)


def join_plan(work: Path, env: Mapping[str, str], run_id: str | None,
              timeout_s: float) -> LaunchPlan:
    """Return the plan that takes a run's mission from /mission/config (launch.join_node)."""
    wanted = {'run_id': run_id} if run_id else {}  # '-p run_id:=' does not parse
    return LaunchPlan((NodeSpec('run_fleet_join', 'uuv_bringup.launch.join_node', 'join', {
        **wanted, 'out': str(work / 'scenario.json'), 'timeout_s': float(timeout_s)}, env),),
        folders=RUN_FOLDERS)


def joined_plan(sc: Scenario, only: tuple[int, ...], compose: bool | None, work: Path,
                env: Mapping[str, str]) -> LaunchPlan:
    """Return the plan of a controllers' host: the controllers of ``only`` and their slices."""
    files = {'scenario.json': sc.to_dict(), **_slice_files(sc, only)}
    return LaunchPlan(_controllers(sc, work, env, compose, only), MappingProxyType(files))
