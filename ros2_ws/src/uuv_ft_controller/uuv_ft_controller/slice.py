"""
What one controller may know: its slice of the mission, and nothing more.

A controller holds its own vehicle index, its slot (formation offset), its neighbours'
indices, weights and slots, its pinning gain, its gains and sample period, the broadcast
trigger and the medium-access facts it needs to speak (access mode, slot, airtime, team
size for the TDMA cycle), and, only if it is pinned, the reference: the path's geometry
and timing law (:class:`~uuv_msgs_py.mission.SPath`), which it evaluates itself at any
time (reference.PathReference), so no mission length makes it sample anything ahead. It
does not hold the other vehicles' starts, the disturbance or the plant's mass error; an
unpinned vehicle hears of the others only through its inbox. The launcher writes one slice file
per controller (:meth:`ControllerSlice.to_dict`); :func:`slice_for` cuts it from a
:class:`~uuv_ft_controller.scenario.Scenario`, as the batch core does too.

Without a ``communication`` section (the paper's scheme) a slice is "pinned, no neighbours":
the vehicle tracks its offset copy of the reference, exactly as before. With
``broadcast.content: path`` (coordinated path following, path_consensus.py) every vehicle
holds the path (the shared plan), the announced pace segments (the unannounced ones only if
pinned), the ``coordination`` and ``safety`` sections and who hears it (``listeners``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Any

from uuv_msgs_py.comms import BroadcastSpec, ChannelSpec, parse_channel
from uuv_msgs_py.coordination import CoordinationSpec, SafetySpec, SpeedSegment
from uuv_msgs_py.reference import SPath
from uuv_msgs_py.schema import MissionError
from uuv_msgs_py.sensing import navigation_from_dict, NavigationSpec
from uuv_msgs_py.vehicle import VehicleParams

from .gains import ControllerGains, GainsError
from .scenario import Scenario

__all__ = ['ControllerSlice', 'slice_for', 'load_slice', 'SLICE_KEYS']

SLICE_KEYS = ('vehicle', 'team_size', 'sample_period_s', 'saturate', 'gains', 'offset',
              'pinning_gain', 'reference', 'neighbours', 'consensus', 'formation_frame',
              'broadcast', 'channel', 'model', 'navigation', 'sensors', 'speed_profile',
              'coordination', 'safety', 'listeners')
"""Every key a slice file holds (a test checks that nothing else leaks into it)."""


@dataclass(frozen=True)
class ControllerSlice:
    """One controller's knowledge (module docstring)."""

    vehicle: int
    team_size: int
    sample_period_s: float
    saturate: bool
    gains: ControllerGains
    offset: tuple[float, float, float]
    pinning_gain: float = 1.0
    reference: SPath | None = None
    """The path a pinned vehicle tracks (None for the others; content path: every one's)."""
    neighbours: tuple[tuple[int, float, tuple[float, float, float]], ...] = ()
    consensus: bool = False
    formation_frame: str = 'world'
    broadcast: BroadcastSpec = field(default_factory=BroadcastSpec)
    channel: ChannelSpec = field(default_factory=ChannelSpec)
    model: VehicleParams = field(default_factory=VehicleParams)
    """The nominal vehicle model of the law (the mission's ``vehicle``)."""
    navigation: NavigationSpec = field(default_factory=NavigationSpec)
    """The vehicle's navigation filter and its own tuning (not the world's noise)."""
    sensors: bool = False
    """True: the vehicle reads /uuv_i/imu, dvl and usbl (not their noise), not odom and accel."""
    speed_profile: tuple[SpeedSegment, ...] = ()
    """content path: the pace segments it holds (announced; the others too if pinned)."""
    coordination: CoordinationSpec | None = None
    """content path: the gamma consensus (None: not this scheme)."""
    safety: SafetySpec | None = None
    """content path: the safety filter (None: none)."""
    listeners: tuple[int, ...] = ()
    """content path: the vehicles that hear it (its broadcast trigger needs them)."""

    @property
    def pinned(self) -> bool:
        return self.pinning_gain > 0

    @property
    def path_scheme(self) -> bool:
        """Return True for coordinated path following (``broadcast.content: path``)."""
        return self.consensus and self.broadcast.content == 'path'

    def to_dict(self) -> dict[str, Any]:
        return {
            'vehicle': self.vehicle,
            'team_size': self.team_size,
            'sample_period_s': self.sample_period_s,
            'saturate': self.saturate,
            'gains': self.gains.to_dict(),
            'offset': list(self.offset),
            'pinning_gain': self.pinning_gain,
            'reference': None if self.reference is None else {
                'line_m': self.reference.line_m, 'radius_m': self.reference.radius_m,
                'speed_mps': self.reference.speed_mps, 'start': list(self.reference.start)},
            'neighbours': [{'vehicle': j, 'weight': a, 'offset': list(d)}
                           for j, a, d in self.neighbours],
            'consensus': self.consensus,
            'formation_frame': self.formation_frame,
            'broadcast': self.broadcast.to_dict(),
            'channel': self.channel.to_dict(),
            'model': {k: list(getattr(self.model, k))
                      for k in ('m', 'd_lin', 'd_quad', 'tau_max')},
            'navigation': self.navigation.to_dict(),
            'sensors': self.sensors,
            'speed_profile': [g.to_dict() for g in self.speed_profile],
            'coordination': None if self.coordination is None else self.coordination.to_dict(),
            'safety': None if self.safety is None else self.safety.to_dict(),
            'listeners': list(self.listeners),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> 'ControllerSlice':
        try:
            unknown = set(data) - set(SLICE_KEYS)
            if unknown:
                raise MissionError(f'slice: unknown key(s) {", ".join(sorted(unknown))}')
            return cls(
                vehicle=int(data['vehicle']),
                team_size=int(data['team_size']),
                sample_period_s=float(data['sample_period_s']),
                saturate=bool(data['saturate']),
                gains=ControllerGains.from_mapping(data['gains']),
                offset=tuple(float(x) for x in data['offset']),
                pinning_gain=float(data['pinning_gain']),
                reference=None if data['reference'] is None else SPath(
                    **{**data['reference'], 'start': tuple(data['reference']['start'])}),
                neighbours=tuple((int(n['vehicle']), float(n['weight']),
                                  tuple(float(x) for x in n['offset']))
                                 for n in data['neighbours']),
                consensus=bool(data['consensus']),
                formation_frame=str(data['formation_frame']),
                broadcast=BroadcastSpec(**data['broadcast']),
                channel=parse_channel(data['channel'], 'slice.channel'),
                model=VehicleParams(**data.get('model', {})),
                navigation=navigation_from_dict(data.get('navigation')),
                sensors=bool(data.get('sensors', False)),
                speed_profile=tuple(SpeedSegment(**g) for g in data.get('speed_profile', ())),
                coordination=_spec(CoordinationSpec, data.get('coordination')),
                safety=_spec(SafetySpec, data.get('safety')),
                listeners=tuple(int(j) for j in data.get('listeners', ())),
            )
        except GainsError as err:
            raise MissionError(str(err)) from None
        except (KeyError, TypeError, ValueError) as err:
            if isinstance(err, MissionError):
                raise
            raise MissionError(f'slice: malformed ({type(err).__name__}: {err})') from None


def slice_for(scenario: Scenario, i: int) -> ControllerSlice:
    """Return vehicle i's slice (1-based) of ``scenario``."""
    if not 1 <= i <= scenario.n_vehicles:
        raise MissionError(f'vehicle_index = {i}: allowed 1..{scenario.n_vehicles}')
    offsets = scenario.offsets()
    own = tuple(float(x) for x in offsets[i - 1])
    base = {'vehicle': i, 'team_size': scenario.n_vehicles,
            'sample_period_s': scenario.sample_period_s, 'saturate': scenario.saturate,
            'gains': scenario.gains, 'offset': own, 'model': scenario.vehicle,
            'navigation': scenario.navigation, 'sensors': scenario.sensors is not None}
    comm = scenario.communication
    if comm is None:
        return ControllerSlice(**base, reference=scenario.path)
    pinned = comm.pinning_gain(i) > 0
    path = {}
    if comm.broadcast.content == 'path':  # the shared plan (sim.path_network.path_knowledge)
        path = {'reference': scenario.path, 'coordination': scenario.coordination or
                CoordinationSpec(), 'safety': scenario.safety,
                'speed_profile': tuple(g for g in scenario.speed_profile
                                       if g.announced or pinned),
                'listeners': tuple(comm.listeners(i))}
    neighbours = tuple((j, a, tuple(float(x) for x in offsets[j - 1]))
                       for j, a in comm.neighbours(i))
    return ControllerSlice(**{'reference': scenario.path if pinned else None, **base, **path},
                           pinning_gain=comm.pinning_gain(i), neighbours=neighbours,
                           consensus=True, formation_frame=comm.formation_frame,
                           broadcast=comm.broadcast, channel=comm.channel)


def _spec(cls, data):
    """Return ``cls(**data)``, or None for None (a slice's coordination or safety)."""
    return None if data is None else cls(**data)


def load_slice(path: str | Path) -> ControllerSlice:
    """Read a slice file (JSON) written by the launcher (MissionError: a one-line reason)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as err:
        raise MissionError(f'slice file {str(p)!r}: {err.strerror}') from None
    except ValueError:
        raise MissionError(f'slice file {str(p)!r}: not valid JSON') from None
    return ControllerSlice.from_dict(data)
