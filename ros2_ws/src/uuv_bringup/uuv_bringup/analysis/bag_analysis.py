"""
Offline analysis of a fleet bag: tracking, triggering and effort metrics, without ROS.

Reads the bag through :mod:`uuv_bringup.record`, decodes it (:mod:`.decode`), computes the
metrics (:mod:`.metrics`, :mod:`.consensus_metrics`); :func:`report` is the JSON result.
Topics read, the result's keys and incomplete bags: docs/analysis.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from uuv_bringup.analysis import consensus_metrics, path_metrics
from uuv_bringup.analysis.decode import (
    cdr_odometry_stamp,
    decode_channel_log,
    decode_odometry,
    decode_parameter_changes,
    decode_wrench,
    PARAMETER_EVENTS,
)
from uuv_bringup.analysis.decode import check_type as _check_type
from uuv_bringup.analysis.decode import decode_message as _decode
from uuv_bringup.analysis.metrics import (
    after_settling,
    control_effort,
    formation_error,
    held_wrench,
    inter_event_stats,
    rms,
    settling_index,
    split_and_settling,
)
from uuv_bringup.analysis.navigation_metrics import NAVIGATION_KEYS, navigation_metrics
from uuv_bringup.record import BagError, RawBag, read_bag, repair_bag
from uuv_bringup.record.errors import one_line as _one_line
from uuv_ft_controller.fixed_time import fixed_time_bound, fixed_time_statement
from uuv_ft_controller.scenario import Scenario
from uuv_msgs_py.cdr import formation_from_cdr, path_from_cdr, string_from_cdr
from uuv_msgs_py.names import (
    CONFIG_TOPIC,
    FORMATION_TOPIC,
    LATCHED_TOPICS,
    NAV,
    ODOM,
    parse_vehicle_topic,
    PATH_TOPIC,
    POSE_GT,
    TRIGGER,
    vehicle_name,
    WRENCH,
)
from uuv_msgs_py.reference import PathReference, reference_for, SampledReference, wrap_angle
from uuv_msgs_py.vehicle import VehicleParams

__all__ = [
    'BagError',
    'DEFAULT_TOLERANCE_M',
    'VehicleSeries',
    'BagAnalysis',
    'analyze_bag',
    'analyze_bags',
    'report',
    'decode_odometry',
    'decode_wrench',
    'decode_parameter_changes',
    'repair_bag',
    'settling_index',
    'inter_event_stats',
    'held_wrench',
    'control_effort',
    'formation_error',
    'VEHICLE_KEYS',
    'FLEET_KEYS',
]

DEFAULT_TOLERANCE_M = 0.1
"""Settling tolerance on the planar position error (m)."""

VEHICLE_KEYS = (
    'samples',
    't_start_s',
    't_end_s',
    'wrench_messages',
    'events',
    'trigger_messages',
    'update_ratio',
    'min_inter_event_s',
    'mean_inter_event_s',
    'max_inter_event_s',
    'settling_time_s',
    'rms_position_error_m',
    'max_position_error_m',
    'final_position_error_m',
    'rms_yaw_error_rad',
    'rms_transient_position_error_m',
    'rms_steady_position_error_m',
    'heading_settling_time_s',
    'velocity_settling_time_s',
    'control_effort',
    'max_force_n',
    'max_torque_nm',
    *NAVIGATION_KEYS,
)
FLEET_KEYS = (
    'bag',
    'label',
    'scenario',
    'trigger',
    'L',
    'terms',
    'disturbance_delta',
    'mass_scale',
    'sample_period_s',
    'vehicles',
    'samples',
    'wrench_messages',
    'update_ratio',
    'fixed_time_bound_s',
    'fixed_time',
    'settling_time_s',
    'formation_error_m',
    'partial',
    'partial_reasons',
    'notes',
    'parameter_changes',
)

_VEHICLE_LEAVES = (ODOM, WRENCH, TRIGGER, POSE_GT, NAV)
"""The per-vehicle topics the analysis reads (/uuv_<i>/accel is recorded, not used); with
/uuv_<i>/pose_gt, tracking is measured on it (navigation_metrics.py)."""
_NS = 1_000_000_000
_TYPES = {
    PATH_TOPIC: 'nav_msgs/msg/Path',
    FORMATION_TOPIC: 'geometry_msgs/msg/PoseArray',
    CONFIG_TOPIC: 'std_msgs/msg/String',
    ODOM: 'nav_msgs/msg/Odometry',
    POSE_GT: 'nav_msgs/msg/Odometry',
    NAV: 'nav_msgs/msg/Odometry',
    WRENCH: 'geometry_msgs/msg/WrenchStamped',
}
"""The type each decoded topic must have (vehicle topics by their leaf name)."""

_NETWORK_LEAVES = ('broadcast',)
"""The consensus streams read for the analysis: each vehicle's broadcasts (their stamps)."""
_CHANNEL_LOG = '/channel/log'


def _wanted(topic: str) -> bool:
    if topic in LATCHED_TOPICS or topic in (_CHANNEL_LOG, PARAMETER_EVENTS):
        return True
    parsed = parse_vehicle_topic(topic)
    return parsed is not None and parsed[1] in _VEHICLE_LEAVES + _NETWORK_LEAVES


# --------------------------------------------------------------------------- analysis


@dataclass
class VehicleSeries:
    """Time series of one vehicle (arrays share the sample axis K, events the axis E)."""

    name: str
    t_ns: np.ndarray  # (K,) sample stamps (ns)
    eta: np.ndarray  # (K, 3) x, y (m), psi (rad)
    nu: np.ndarray  # (K, 3) u, v (m/s), r (rad/s)
    event_t_ns: np.ndarray  # (E,) wrench stamps (ns)
    tau: np.ndarray  # (E, 3) X, Y (N), N (N m) at the events
    trigger_messages: int = 0
    offset: np.ndarray | None = None  # (3,) formation offset
    eta_d: np.ndarray | None = None  # (K, 3) desired pose
    position_error: np.ndarray | None = None  # (K,) |(x, y) - (x_d, y_d)| (m)
    yaw_error: np.ndarray | None = None  # (K,) wrap(psi - psi_d) (rad)
    nu_d: np.ndarray | None = None  # (K, 3) desired world-frame velocity eta_d_dot
    tau_held: np.ndarray | None = None  # (K, 3) applied (held) command at the samples
    state_topic: str = ODOM  # the topic eta, nu come from: pose_gt (the truth) or odom
    nav: tuple[np.ndarray, np.ndarray] | None = None  # (stamps, eta) of /uuv_i/nav

    @property
    def t(self) -> np.ndarray:
        return self.t_ns * 1e-9

    @property
    def event_t(self) -> np.ndarray:
        return self.event_t_ns * 1e-9

    @property
    def index(self) -> int:
        return int(self.name.split('_')[1])


@dataclass
class BagAnalysis:
    path: Path
    label: str
    vehicles: dict[str, VehicleSeries]
    reference: SampledReference | None
    scenario: Scenario | None
    config: dict | None
    metrics: dict[str, Any]  # {"fleet": ..., "vehicles": ...}
    partial_reasons: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    consensus: 'ConsensusData | None' = None
    parameter_changes: list[dict] = field(default_factory=list)
    """Parameters changed while running (:func:`decode_parameter_changes`), by bag time."""

    @property
    def partial(self) -> bool:
        return bool(self.partial_reasons)


@dataclass
class ConsensusData:
    """What a consensus bag adds (arrays over the common samples; vehicles 1..N)."""

    t: np.ndarray  # (K,) s
    eta: np.ndarray  # (K, N, 3)
    eta_d: np.ndarray  # (K, 3) the reference (not offset)
    offsets: np.ndarray  # (N, 3)
    broadcasts: dict[int, np.ndarray]  # vehicle -> broadcast times (s)
    outcomes: list[dict[str, Any]]  # /channel/log entries (cdr.CHANNEL_KEYS)
    summary: dict[str, Any]  # consensus_metrics.consensus_summary


def _load_parameter_changes(raw: RawBag, notes: list[str]) -> list[dict]:
    msgs = raw.data.get(PARAMETER_EVENTS, [])
    if not msgs:
        return []
    _check_type(raw, PARAMETER_EVENTS, 'rcl_interfaces/msg/ParameterEvent')
    changes = decode_parameter_changes(msgs, raw.times[PARAMETER_EVENTS])
    changes.sort(key=lambda c: c['t_s'])
    for c in changes:
        notes.append(f'parameter change at t = {c["t_s"]:.3f} s (bag time): {c["node"]} '
                     f'{c["name"]} = {c["value"]}')
    return changes


def _load_consensus(raw: RawBag, sc: Scenario, vehicles: dict[str, VehicleSeries],
                    ref: SampledReference | None, tolerance: float,
                    notes: list[str]) -> ConsensusData | None:
    n = sc.n_vehicles
    names_ = [vehicle_name(i) for i in range(1, n + 1)]
    if ref is None or any(v not in vehicles for v in names_):
        notes.append('consensus: the bag lacks the reference or some vehicle; not analysed')
        return None
    k = min(vehicles[v].t_ns.size for v in names_)
    t = vehicles[names_[0]].t[:k]
    eta = np.stack([vehicles[v].eta[:k] for v in names_], axis=1)
    eta_d = ref.evaluate(t)[0]
    broadcasts = {}
    for i, v in enumerate(names_, start=1):
        msgs = raw.data.get(f'/{v}/broadcast', [])
        broadcasts[i] = np.array([cdr_odometry_stamp(m) for m in msgs]) * 1e-9
    outcomes = decode_channel_log(raw.data.get(_CHANNEL_LOG, []))
    if not outcomes:
        notes.append('consensus: no /channel/log messages in the bag')
    comm = sc.communication
    summary = consensus_metrics.consensus_summary(
        t, eta, sc.offsets(), comm, eta_d, broadcasts, outcomes, comm.channel, tolerance,
        min(consensus_metrics.DEFAULT_T_FROM_S, float(t[-1]) / 2), reference=ref)
    return ConsensusData(t, eta, eta_d, sc.offsets(), broadcasts, outcomes, summary)


def _bag_label(path: Path) -> str:
    """
    Short name for legends: the folder name (its parent's if it is the generic ``bag``).

    For an .mcap file: its stem.
    """
    if path.suffix == '.mcap':
        return path.stem
    p = path.resolve()
    return p.parent.name if p.name == 'bag' and p.parent.name else (p.name or str(path))


def _last(raw: RawBag, topic: str) -> bytes | None:
    msgs = raw.data.get(topic)
    return msgs[-1] if msgs else None


def _load_config(raw: RawBag, notes: list[str]) -> tuple[dict | None, Scenario | None]:
    data = _last(raw, CONFIG_TOPIC)
    if data is None:
        notes.append(f'{CONFIG_TOPIC} missing: no scenario, gains or fixed-time bound')
        return None, None
    _check_type(raw, CONFIG_TOPIC, _TYPES[CONFIG_TOPIC])
    text = _decode(string_from_cdr, data, CONFIG_TOPIC, _TYPES[CONFIG_TOPIC])
    try:
        cfg = json.loads(text)
    except ValueError as err:
        notes.append(f'{CONFIG_TOPIC} is not valid JSON ({_one_line(err)})')
        return None, None
    try:
        return cfg, Scenario.from_mapping(cfg)
    except (ValueError, TypeError) as err:
        notes.append(f'{CONFIG_TOPIC} is not a valid scenario ({_one_line(err)})')
        return cfg if isinstance(cfg, dict) else None, None


def _load_reference(
    raw: RawBag, scenario: Scenario | None, notes: list[str]
) -> SampledReference | PathReference | None:
    """
    Return the reference: from the mission's path geometry when the bag has its config.

    That is what the controllers track (reference.PathReference), at any time of a mission
    of any length; /reference/path (bounded, for viewers) is the fallback.
    """
    data = _last(raw, PATH_TOPIC)
    if scenario is not None:
        if data is None:
            notes.append(f'{PATH_TOPIC} missing; reference rebuilt from the path in '
                         '/mission/config')
        return reference_for(scenario)
    if data is not None:
        _check_type(raw, PATH_TOPIC, _TYPES[PATH_TOPIC])
        t, poses = _decode(path_from_cdr, data, PATH_TOPIC, _TYPES[PATH_TOPIC])
        try:
            return SampledReference(t, poses)
        except ValueError as err:
            notes.append(f'{PATH_TOPIC} unusable ({_one_line(err)})')
    else:
        notes.append(f'{PATH_TOPIC} missing')
    notes.append('no reference: position and yaw errors not computed')
    return None


def _load_offsets(
    raw: RawBag, names: list[str], scenario: Scenario | None, notes: list[str]
) -> dict[str, np.ndarray] | None:
    data = _last(raw, FORMATION_TOPIC)
    idx = [int(n.split('_')[1]) for n in names]
    if data is not None:
        _check_type(raw, FORMATION_TOPIC, _TYPES[FORMATION_TOPIC])
        offsets = _decode(formation_from_cdr, data, FORMATION_TOPIC, _TYPES[FORMATION_TOPIC])
        if len(offsets) >= max(idx):
            return {n: offsets[i - 1].copy() for n, i in zip(names, idx)}
        notes.append(
            f'{FORMATION_TOPIC} has {len(offsets)} offsets for vehicles up to uuv_{max(idx)}'
        )
    else:
        notes.append(f'{FORMATION_TOPIC} missing')
    if scenario is not None and scenario.n_vehicles >= max(idx):
        notes.append('formation offsets taken from /mission/config')
        off = scenario.offsets()
        return {n: off[i - 1].copy() for n, i in zip(names, idx)}
    notes.append('no formation offsets: position errors not computed')
    return None


def _load_vehicles(raw: RawBag, notes: list[str]) -> dict[str, VehicleSeries]:
    per: dict[str, dict[str, str]] = {}
    for topic in raw.topics:
        parsed = parse_vehicle_topic(topic)
        if parsed is not None and parsed[1] in _VEHICLE_LEAVES:
            per.setdefault(vehicle_name(parsed[0]), {})[parsed[1]] = topic
    out: dict[str, VehicleSeries] = {}
    for name in sorted(per, key=lambda n: int(n.split('_')[1])):
        topics = per[name]
        # The true state where the plant published it beside noisy measurements.
        leaf = POSE_GT if raw.data.get(topics.get(POSE_GT, '')) else ODOM
        odom = raw.data.get(topics.get(leaf, ''), [])
        if not odom:
            notes.append(f'{name}: no odometry messages, vehicle skipped')
            continue
        _check_type(raw, topics[leaf], _TYPES[leaf])
        t_ns, eta, nu = decode_odometry(odom, topics[leaf])
        finite = np.all(np.isfinite(eta), axis=1) & np.all(np.isfinite(nu), axis=1)
        if not finite.all():
            notes.append(f'{name}: {int((~finite).sum())} non-finite odometry messages ignored')
            t_ns, eta, nu = t_ns[finite], eta[finite], nu[finite]
        keep = np.concatenate([[True], np.diff(t_ns) != 0])
        if not keep.all():
            notes.append(
                f'{name}: {int((~keep).sum())} odometry messages with a repeated stamp dropped'
            )
            t_ns, eta, nu = t_ns[keep], eta[keep], nu[keep]
        wr = raw.data.get(topics.get(WRENCH, ''), [])
        if wr:
            _check_type(raw, topics[WRENCH], _TYPES[WRENCH])
            ev_ns, tau = decode_wrench(wr, topics[WRENCH])
            # The plant rejects a non-finite wrench or one beyond 100x the actuator limit (it never
            # acts), so the analysis does not count it either.
            limit = 100.0 * np.asarray(VehicleParams().tau_max)
            sane = np.abs(np.nan_to_num(tau, nan=np.inf)) <= limit
            finite = np.all(np.isfinite(tau), axis=1) & np.all(sane, axis=1)
            if not finite.all():
                notes.append(
                    f'{name}: {int((~finite).sum())} non-finite or absurd wrench '
                    f'messages ignored (rejected by the plant)'
                )
                ev_ns, tau = ev_ns[finite], tau[finite]
        else:
            ev_ns, tau = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        trig = len(raw.data.get(topics.get(TRIGGER, ''), []))
        if trig != len(ev_ns):
            notes.append(f'{name}: {trig} trigger diagnostics but {len(ev_ns)} wrench messages')
        out[name] = VehicleSeries(name, t_ns, eta, nu, ev_ns, tau, trig, state_topic=leaf)
        nav = raw.data.get(topics.get(NAV, ''), [])
        if nav:
            _check_type(raw, topics[NAV], _TYPES[NAV])
            nav_t, nav_eta, _ = decode_odometry(nav, topics[NAV])
            out[name].nav = (nav_t, nav_eta)
    return out


def _vehicle_metrics(v: VehicleSeries, tolerance: float) -> dict[str, Any]:
    t = v.t
    ev = v.event_t
    mn, mean, mx = inter_event_stats(v.event_t_ns)
    m: dict[str, Any] = {
        'samples': int(t.size),
        't_start_s': float(t[0]),
        't_end_s': float(t[-1]),
        'wrench_messages': int(ev.size),
        'events': int(ev.size),
        'trigger_messages': int(v.trigger_messages),
        'update_ratio': ev.size / t.size,
        'min_inter_event_s': mn,
        'mean_inter_event_s': mean,
        'max_inter_event_s': mx,
        'settling_time_s': None,
        'rms_position_error_m': None,
        'max_position_error_m': None,
        'final_position_error_m': None,
        'rms_yaw_error_rad': None,
        **dict.fromkeys(('rms_transient_position_error_m', 'rms_steady_position_error_m',
                         'heading_settling_time_s', 'velocity_settling_time_s')),
        'control_effort': control_effort(v.t_ns, v.tau_held),
        'max_force_n': float(np.max(np.abs(v.tau[:, :2]))) if ev.size else None,
        'max_torque_nm': float(np.max(np.abs(v.tau[:, 2]))) if ev.size else None,
    }
    if v.position_error is not None:
        err = v.position_error
        k, m['rms_position_error_m'], m['max_position_error_m'] = after_settling(err, tolerance)
        m['final_position_error_m'] = float(err[-1])
        m['rms_yaw_error_rad'] = rms(v.yaw_error)
        if k is not None:
            m['settling_time_s'] = float(t[k])
        m.update(split_and_settling(t, err, v.yaw_error, v.eta, v.nu, v.nu_d, tolerance))
    m.update(navigation_metrics(v.t_ns, v.eta, v.position_error, m['settling_time_s'],
                                int(ev.size), v.state_topic, v.nav))
    return m


def _fixed_time(g) -> bool:
    """Return True if gains ``g`` are given and keep the fixed-time terms (Theorem 2 applies)."""
    return g is not None and g.terms == 'fixed_time'


def _fleet_metrics(a: BagAnalysis, vm: dict[str, dict[str, Any]]) -> dict[str, Any]:
    sc = a.scenario
    samples = sum(m['samples'] for m in vm.values())
    wrenches = sum(m['wrench_messages'] for m in vm.values())
    settle = [m['settling_time_s'] for m in vm.values()]
    t_settle = max(settle) if settle and all(s is not None for s in settle) else None
    form = None
    if t_settle is not None and all(v.offset is not None for v in a.vehicles.values()):
        vs = list(a.vehicles.values())
        form = formation_error(
            [v.t_ns for v in vs],
            [v.eta[:, :2] for v in vs],
            np.stack([v.offset for v in vs]),
            int(round(t_settle * _NS)),
        )
    g = sc.gains if sc is not None else None
    return {
        'bag': str(a.path),
        'label': a.label,
        'scenario': sc.name if sc is not None else None,
        'trigger': g.trigger if g is not None else None,
        'L': g.L if g is not None else None,
        'terms': g.terms if g is not None else None,
        'disturbance_delta': sc.disturbance_delta if sc is not None else None,
        'mass_scale': sc.mass_scale if sc is not None else None,
        'sample_period_s': sc.sample_period_s if sc is not None else None,
        'vehicles': len(vm),
        'samples': samples,
        'wrench_messages': wrenches,
        'update_ratio': wrenches / samples if samples else None,
        'fixed_time_bound_s': (
            fixed_time_bound(g.alpha, g.beta, g.m, g.n) if _fixed_time(g) else None
        ),
        'fixed_time': (
            fixed_time_statement(g.alpha, g.beta, g.m, g.n, g.L) if _fixed_time(g) else None
        ),
        'settling_time_s': t_settle,
        'formation_error_m': form,
        'partial': a.partial,
        'partial_reasons': list(a.partial_reasons),
        'notes': list(a.notes),
        'parameter_changes': [dict(c) for c in a.parameter_changes],
    }


def analyze_bag(
    path: str | Path, tolerance: float = DEFAULT_TOLERANCE_M, label: str | None = None
) -> BagAnalysis:
    """Read one bag (folder or .mcap) and compute its metrics; BagError (one line) if unusable."""
    if isinstance(tolerance, bool) or not (
        isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0
    ):
        raise BagError(f'tolerance = {tolerance!r}: allowed a finite number > 0 (m)')
    path = Path(path)
    raw = read_bag(path, _wanted)
    notes = list(raw.notes)
    partial = list(raw.partial_reasons)
    vehicles = _load_vehicles(raw, notes)
    if not vehicles:
        raise BagError(
            f'{path}: no /uuv_<i>/odom messages; allowed a bag recorded by the fleet recorder'
        )
    cfg, sc = _load_config(raw, notes)
    changes = _load_parameter_changes(raw, notes)
    ref = _load_reference(raw, sc, notes)
    offsets = _load_offsets(raw, list(vehicles), sc, notes)
    for v in vehicles.values():
        v.tau_held = held_wrench(v.t_ns, v.event_t_ns, v.tau)
        if offsets is not None:
            v.offset = offsets[v.name]
        if ref is not None and v.offset is not None:
            v.eta_d, v.nu_d = ref.evaluate(v.t)
            v.eta_d = v.eta_d + v.offset
            v.position_error = np.linalg.norm(v.eta[:, :2] - v.eta_d[:, :2], axis=1)
            v.yaw_error = wrap_angle(v.eta[:, 2] - v.eta_d[:, 2])
    if sc is not None:
        expected = sc.n_samples
        for v in vehicles.values():
            if v.t_ns.size < expected:
                partial.append(
                    f'{v.name} has {v.t_ns.size} of the {expected} samples the '
                    f"scenario's {sc.mission_duration_s:g} s imply "
                    f'(last at {v.t[-1]:.3f} s)'
                )
        if sc.n_vehicles != len(vehicles):
            notes.append(
                f'scenario lists {sc.n_vehicles} vehicles, the bag has odometry of {len(vehicles)}'
            )
    a = BagAnalysis(path, label or _bag_label(path), vehicles, ref, sc, cfg, {}, partial, notes,
                    parameter_changes=changes)
    vm = {name: _vehicle_metrics(v, tolerance) for name, v in vehicles.items()}
    a.metrics = {'fleet': _fleet_metrics(a, vm), 'vehicles': vm}
    if sc is not None and sc.communication is not None:
        a.consensus = _load_consensus(raw, sc, vehicles, ref, tolerance, notes)
        if a.consensus is not None:
            a.metrics['consensus'] = a.consensus.summary
            if sc.communication.broadcast.content == 'path':  # issue 24
                a.metrics['coordination'] = path_metrics.coordination_summary(
                    a.consensus.t, a.consensus.eta, sc, path_metrics.reports_folder(path))
    return a


def analyze_bags(
    paths: Iterable[str | Path], tolerance: float = DEFAULT_TOLERANCE_M
) -> list[BagAnalysis]:
    """:func:`analyze_bag` for each path; labels made unique (folder name, then ``#k``)."""
    out: list[BagAnalysis] = []
    seen: dict[str, int] = {}
    for p in paths:
        a = analyze_bag(p, tolerance)
        if a.label in seen:
            seen[a.label] += 1
            a.label = f'{a.label}#{seen[a.label]}'
            a.metrics['fleet']['label'] = a.label
        else:
            seen[a.label] = 1
        out.append(a)
    return out


def report(
    analyses: Sequence[BagAnalysis], tolerance: float = DEFAULT_TOLERANCE_M
) -> dict[str, Any]:
    """
    Return the JSON-ready result.

    ``{"tolerance_m": ..., "bags": [{"fleet": ..., "vehicles": ...}, ...]}``.
    """
    return {'tolerance_m': float(tolerance), 'bags': [_jsonable(a.metrics) for a in analyses]}


def _jsonable(x: Any) -> Any:
    """Plain JSON types; non-finite floats become None."""
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x
