"""
Coordinated path following in the mission: the leader's pace, the gamma consensus, safety.

* ``path.speed_profile``: segments ``{from_s, to_s, scale, announced}`` (s, s, times the
  nominal path speed, bool): over [from_s, to_s) the leader's pace is ``scale``. Announced
  segments are in every vehicle's slice (a plan uploaded before the dive); the others only in
  the pinned vehicles' slices, which learn of them causally (when they begin and end).
* ``coordination``: the gamma consensus (:class:`CoordinationSpec`, docs/consensus.md).
* ``safety``: the decentralised safety filter (:class:`SafetySpec`).

Selected by ``communication.broadcast.content: path``. Nothing here imports ROS. Units: SI.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from .schema import check_keys, key_path, MissionError, shown
from .schema import number as _num

__all__ = ['SpeedSegment', 'CoordinationSpec', 'SafetySpec', 'readings_to_world',
           'parse_speed_profile', 'parse_coordination', 'parse_safety', 'pace_at']

MAX_SEGMENTS = 64
"""Most segments a speed profile may hold (each is a breakpoint every sample looks at)."""


@dataclass(frozen=True)
class SpeedSegment:
    """Over [from_s, to_s) the pace is ``scale`` times the nominal path speed."""

    from_s: float
    to_s: float
    scale: float
    announced: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class CoordinationSpec:
    """
    The gamma consensus (docs/consensus.md, "Coordinated path following").

    ``k_gamma_per_s``: consensus gain k (k dt < 1); ``pace_lead_s``: a pinned vehicle applies
    a pace change it learns at t from t + pace_lead_s, the time the news takes to cross the
    graph (0: at once); ``drift_m``: broadcast when the neighbours' prediction of one's gamma
    drifts by this much along the path; ``max_silence_s``: broadcast after this long silent;
    ``reference_gain_per_s``: how fast the safe reference point is pulled to its slot;
    ``news_repeats``: a pace change is told again at this many next opportunities unless
    every listener has shown it (a lost frame cannot be known otherwise).
    """

    k_gamma_per_s: float = 0.5
    pace_lead_s: float = 8.0
    drift_m: float = 0.1
    max_silence_s: float = 30.0
    reference_gain_per_s: float = 0.5
    news_repeats: int = 1

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def readings_to_world(eta_i, readings) -> list[np.ndarray]:
    """
    Return the world positions of range-and-bearing ``readings`` seen from ``eta_i``.

    ``readings``: ``[(j, range_m, bearing_rad from the heading), ...]``; ``eta_i``: the
    vehicle's own (estimate of its) pose (x, y, psi). The plant's sensor model, the batch core
    and the controller node place contacts with this one formula.
    """
    x, y, psi = (float(v) for v in np.asarray(eta_i, dtype=float).reshape(3))
    return [np.array([x + r * np.cos(psi + b), y + r * np.sin(psi + b)])
            for _, r, b in readings]


@dataclass(frozen=True)
class SafetySpec:
    """
    The reciprocal-CBF safety filter on the reference point's velocity (safety.py).

    ``distance_m`` D_s (h = |p_i - p_j|^2 - D_s^2), ``sensing_range_m``, ``max_speed_mps``
    (cap of the filtered velocity), ``cbf_rate_per_s`` (the class-K gain), ``sensor_rate_hz``,
    ``range_noise_m`` and ``bearing_noise_rad`` (1 sigma) of the range-and-bearing sensor
    (uuv_plant.range_sensor), ``starboard_gain`` of the head-on rule, ``seed``,
    ``team_velocity_margin_mps``: the most two vehicles' team velocities v_0 may differ (the
    barrier is split around v_0, safety.py).
    """

    enabled: bool = True
    distance_m: float = 2.0
    sensing_range_m: float = 10.0
    max_speed_mps: float = 2.0
    cbf_rate_per_s: float = 1.0
    sensor_rate_hz: float = 5.0
    range_noise_m: float = 0.05
    bearing_noise_rad: float = 0.0175
    starboard_gain: float = 0.5
    seed: int = 0
    team_velocity_margin_mps: float = 0.1

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


_COORD_RULES = {
    'k_gamma_per_s': (lambda x: 0 < x <= 50, 'in (0, 50] 1/s'),
    'pace_lead_s': (lambda x: 0 <= x <= 600, 'in [0, 600] s'),
    'drift_m': (lambda x: x > 0, '> 0 m'),
    'max_silence_s': (lambda x: x >= 0, '>= 0 s (0: never)'),
    'reference_gain_per_s': (lambda x: 0 < x <= 50, 'in (0, 50] 1/s'),
    'news_repeats': (lambda x: float(x).is_integer() and 0 <= x <= 10, 'an integer in 0..10'),
}

_SAFETY_RULES = {
    'distance_m': (lambda x: 0 < x <= 1e3, 'in (0, 1e3] m'),
    'sensing_range_m': (lambda x: 0 < x <= 1e4, 'in (0, 1e4] m'),
    'max_speed_mps': (lambda x: 0 < x <= 50, 'in (0, 50] m/s'),
    'cbf_rate_per_s': (lambda x: 0 < x <= 100, 'in (0, 100] 1/s'),
    'sensor_rate_hz': (lambda x: 0 < x <= 100, 'in (0, 100] Hz'),
    'range_noise_m': (lambda x: 0 <= x <= 10, 'in [0, 10] m'),
    'bearing_noise_rad': (lambda x: 0 <= x <= 1, 'in [0, 1] rad'),
    'starboard_gain': (lambda x: 0 <= x <= 10, 'in [0, 10]'),
    'seed': (lambda x: float(x).is_integer() and 0 <= x <= 2 ** 53, 'an integer in 0..2**53'),
    'team_velocity_margin_mps': (lambda x: 0 <= x <= 10, 'in [0, 10] m/s'),
}


def _section(cls, data: Any, rules, where: str, flags=()):
    check_keys(data, set(rules) | set(flags), where)
    values: dict[str, Any] = {}
    types = {f.name: f.type for f in fields(cls)}
    for k, v in data.items():
        if k in flags:
            if not isinstance(v, bool):
                raise MissionError(f'{key_path(where, k)} = {shown(v)}: allowed true or false')
            values[k] = v
            continue
        ok, allowed = rules[k]
        x = _num(v, key_path(where, k), ok, allowed)
        values[k] = int(x) if types[k] == 'int' else x
    return replace(cls(), **values)


def parse_coordination(data: Any) -> CoordinationSpec:
    """Validate a ``coordination`` section (MissionError: one line)."""
    return _section(CoordinationSpec, data, _COORD_RULES, 'coordination')


def parse_safety(data: Any) -> SafetySpec:
    """Validate a ``safety`` section (MissionError: one line)."""
    spec = _section(SafetySpec, data, _SAFETY_RULES, 'safety', flags=('enabled',))
    if spec.sensing_range_m <= spec.distance_m:
        raise MissionError(f'safety.sensing_range_m = {spec.sensing_range_m:g}: allowed more '
                           f'than distance_m = {spec.distance_m:g}')
    return spec


def parse_speed_profile(data: Any) -> tuple[SpeedSegment, ...]:
    """Validate ``path.speed_profile``: a list of non-overlapping segments, in time order."""
    where = 'path.speed_profile'
    if data is None:
        return ()
    if not isinstance(data, list) or len(data) > MAX_SEGMENTS:
        raise MissionError(f'{where} = {shown(data)}: allowed a list of at most {MAX_SEGMENTS} '
                           '{from_s, to_s, scale, announced}')
    out: list[SpeedSegment] = []
    for k, seg in enumerate(data):
        w = f'{where}[{k}]'
        check_keys(seg, {'from_s', 'to_s', 'scale', 'announced'}, w)
        for req in ('from_s', 'to_s', 'scale'):
            if req not in seg:
                raise MissionError(f'{w}.{req}: missing; allowed a number')
        a = _num(seg['from_s'], f'{w}.from_s', lambda x: x >= 0, '>= 0 s')
        b = _num(seg['to_s'], f'{w}.to_s', lambda x, a=a: x > a, f'> from_s = {a:g} s')
        s = _num(seg['scale'], f'{w}.scale', lambda x: 0 <= x <= 3, 'in [0, 3]')
        ann = seg.get('announced', False)
        if not isinstance(ann, bool):
            raise MissionError(f'{w}.announced = {shown(ann)}: allowed true or false')
        if out and a < out[-1].to_s:
            raise MissionError(f'{w}.from_s = {a:g}: allowed at least the previous to_s = '
                               f'{out[-1].to_s:g} (segments in time order, not overlapping)')
        out.append(SpeedSegment(a, b, s, ann))
    return tuple(out)


def pace_at(segments, t: float) -> float:
    """Return the pace (times the nominal speed) the ``segments`` give at time t (s)."""
    for seg in segments:
        if seg.from_s <= t < seg.to_s:
            return seg.scale
    return 1.0
