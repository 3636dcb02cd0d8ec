"""
The communication contract: who hears whom, when a vehicle may speak, what the water does.

A mission's optional ``communication`` section (:class:`CommSpec`) turns the
fleet from "every vehicle tracks its own offset copy of the reference" (the
paper's equations) into leader-follower consensus with pinning: vehicle i
hears its neighbours j (weights a_ij > 0) only through the acoustic channel,
and only the pinned vehicles (gains b_i > 0) hear the reference.

* ``edges``: ``[i, j]`` or ``[i, j, weight]`` (vehicle indices from 1). Undirected
  by default; with ``directed: true`` an edge [i, j] means j hears i.
* ``pinned``: ``{i: b_i}`` or a list of indices (b_i = 1).
* ``formation_frame``: ``world`` (offsets fixed in the world) or ``heading`` (offsets
  in a frame that turns with the heading of the vehicle heard, i.e. the leader's as
  the followers estimate it).
* ``broadcast``: :class:`BroadcastSpec`, the broadcast trigger.
* ``channel``: a preset name (:data:`CHANNEL_PRESETS`) or a mapping
  ``{preset: name, <field>: value, ...}`` (:class:`ChannelSpec`).

The medium-access rule (:meth:`ChannelSpec.may_start`) lives here because both
sides use it: a controller asks it before its broadcast trigger may fire, the
channel checks it on every frame. Nothing here imports ROS. Units: SI.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, field, fields, replace
import math
import re
from typing import Any, Mapping

from .schema import check_keys as _keys
from .schema import key_path, MAX_SEED, MissionError, shown
from .schema import number as _num

__all__ = [
    'SOUND_SPEED_MPS',
    'ACCESS_MODES',
    'PREDICTORS',
    'BROADCAST_RULES',
    'ChannelSpec',
    'BroadcastSpec',
    'CommSpec',
    'CHANNEL_PRESETS',
    'CommError',
    'parse_communication',
]

SOUND_SPEED_MPS = 1500.0
"""Nominal speed of sound in sea water (m/s); it lies in about 1450-1550 m/s with
temperature, salinity and depth (Urick, Principles of Underwater Sound, 3rd ed., ch. 5)."""

SOUND_SPEED_RANGE_MPS = (1400.0, 1600.0)
"""Physical range accepted for ``sound_speed_mps`` (sea and fresh water)."""

ACCESS_MODES = ('none', 'tdma', 'aloha')
"""Medium access: ``none`` (ideal: any sample), ``tdma`` (one slot per vehicle in index
order, a frame only at the start of one's own slot), ``aloha`` (random access: a frame at
any sample when the modem is not already transmitting)."""

PREDICTORS = ('hold', 'velocity', 'turn')
"""How a receiver predicts a neighbour between broadcasts (consensus.predict)."""

CONTENTS = ('state', 'target', 'path')
"""What a broadcast carries: ``state``, the vehicle's measured pose and velocity (the issue's
reading of the consensus error); ``target``, the pose and velocity of the slot it tracks,
eta_i - eta_e and nu_d, i.e. its estimate of the reference shifted by its slot (a distributed
observer of the leader, Su and Huang, IEEE TAC 57(4), 2012). The law is the same; what
differs is whether a vehicle's tracking transients travel down the graph. ``path``: the
path parameter gamma, the pace and its latest change (coordinated path following,
uuv_ft_controller.path_consensus; through the graph node_path.py)."""

BROADCAST_RULES = ('event', 'periodic')
"""``event``: when the neighbours' belief drifts (Seyboth et al. 2013); ``periodic``: every
``period_slots``-th opportunity."""


CommError = MissionError
"""A malformed communication section: one line naming the field and what is allowed (the
mission's error: the section is part of the mission)."""


@dataclass(frozen=True)
class ChannelSpec:
    """
    An acoustic channel shared by the fleet (uuv_plant.channel models it).

    * ``access``: :data:`ACCESS_MODES`; ``slot_s``: the TDMA slot (s), one per vehicle,
      cycle = N slot_s.
    * ``bit_rate_bps``: payload bit rate (0: unlimited, no airtime); ``frame_bytes``: the
      packed payload a modem sends (pose, velocity and stamp: 32 bytes), not the ROS
      message's size; ``preamble_s``: fixed per-frame overhead (s).
      airtime = 8 frame_bytes / bit_rate_bps + preamble_s.
    * ``propagation_delay``: deliver range / ``sound_speed_mps`` late.
    * ``half_duplex``: a modem hears nothing while it transmits.
    * ``collisions``: two receptions overlapping at a receiver are both lost.
    * loss: probability ``base_loss`` up to ``loss_range_m``, rising linearly to
      ``max_range_loss`` at ``max_range_m``; beyond ``max_range_m`` nothing arrives
      (``max_range_m`` 0: unlimited range). Draws keyed by (seed, sender, receiver, seq).
    """

    name: str = 'ideal'
    access: str = 'none'
    bit_rate_bps: float = 0.0
    frame_bytes: int = 32
    preamble_s: float = 0.0
    slot_s: float = 0.0
    propagation_delay: bool = False
    sound_speed_mps: float = SOUND_SPEED_MPS
    half_duplex: bool = False
    collisions: bool = False
    base_loss: float = 0.0
    loss_range_m: float = 0.0
    max_range_m: float = 0.0
    max_range_loss: float = 0.0
    seed: int = 0

    @property
    def airtime_s(self) -> float:
        """Seconds a frame occupies the water at the sender (and at each receiver)."""
        if self.bit_rate_bps <= 0:
            return 0.0
        return 8.0 * self.frame_bytes / self.bit_rate_bps + self.preamble_s

    def cycle_s(self, n_vehicles: int) -> float:
        """TDMA cycle (s): every vehicle's slot once."""
        return n_vehicles * self.slot_s

    def capacity_bps(self, n_vehicles: int) -> float:
        """Payload bits per second the channel can carry for the whole team (inf: unlimited)."""
        if self.bit_rate_bps <= 0:
            return math.inf
        if self.access == 'tdma':
            return 8.0 * self.frame_bytes / self.slot_s
        return 8.0 * self.frame_bytes / self.airtime_s

    def loss_probability(self, range_m: float) -> float:
        """Probability that a frame over ``range_m`` is lost (before collisions)."""
        if self.max_range_m > 0 and range_m > self.max_range_m:
            return 1.0
        if range_m <= self.loss_range_m or self.max_range_m <= self.loss_range_m:
            return self.base_loss
        f = (range_m - self.loss_range_m) / (self.max_range_m - self.loss_range_m)
        return self.base_loss + f * (self.max_range_loss - self.base_loss)

    def delay_s(self, range_m: float) -> float:
        """Propagation delay (s) over ``range_m``."""
        return range_m / self.sound_speed_mps if self.propagation_delay else 0.0

    def may_start(self, vehicle: int, n_vehicles: int, k: int, dt_ns: int,
                  busy_until_ns: int) -> bool:
        """
        Return True if ``vehicle`` (1-based) may start a frame at sample k (t = k dt_ns).

        ``none``: always. ``tdma``: k is the first sample at or after the start of its own
        slot, (vehicle - 1) slot_s + c N slot_s for some cycle c >= 0 (integer ns, so the
        controller and the channel agree exactly). ``aloha``: the modem is idle,
        t >= ``busy_until_ns`` (the end of its last frame).
        """
        t_ns = k * dt_ns
        if self.access == 'none':
            return True
        if self.access == 'aloha':
            return t_ns >= busy_until_ns
        slot_ns = int(round(self.slot_s * 1e9))
        cycle_ns = slot_ns * n_vehicles
        first = (vehicle - 1) * slot_ns
        if t_ns < first:
            return False
        start = first + ((t_ns - first) // cycle_ns) * cycle_ns
        return t_ns - dt_ns < start <= t_ns

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


_MODEM = {
    'access': 'tdma',
    # WHOI Micro-Modem 2 PSK rate 5400 bit/s (Gallimore et al., IEEE AUV 2010), rounded
    # down to 5000 bit/s; 32-byte frames; 0.25 s for preamble, training and the acoustic
    # "dead time" around a packet (ros_acomms' micromodem driver and its TDMA MAC use
    # slots of this order; ns-3 UAN's default preamble is of the same size).
    'bit_rate_bps': 5000.0,
    'frame_bytes': 32,
    'preamble_s': 0.25,
    # 0.4 s slot = 0.3012 s airtime + a 0.0988 s guard, i.e. 148 m of propagation: the
    # teams of the shipped scenarios span less (the channel counts slot overruns).
    'slot_s': 0.4,
    'propagation_delay': True,
    'half_duplex': True,  # every acoustic modem (ns-3 UAN: UanPhyGen is half duplex)
    'collisions': True,  # ns-3 UAN's UanPhyGen: overlapping receptions interfere
    # Range-limited delivery with a loss curve, as MOOS-IvP's uFldNodeComms limits range:
    # 2 % packet loss to 500 m, rising to 50 % at the 1500 m maximum range.
    'base_loss': 0.02,
    'loss_range_m': 500.0,
    'max_range_m': 1500.0,
    'max_range_loss': 0.5,
}

CHANNEL_PRESETS: Mapping[str, ChannelSpec] = {
    'ideal': ChannelSpec(name='ideal'),
    'modem': ChannelSpec(name='modem', **_MODEM),
    'modem_aloha': ChannelSpec(name='modem_aloha', **{**_MODEM, 'access': 'aloha'}),
    # The Micro-Modem's robust FSK rate, 80 bit/s: 32 bytes take 3.2 s plus the 0.25 s
    # preamble = 3.45 s airtime; slot 3.6 s (a 0.15 s guard, 225 m); 20 % base loss.
    'harsh': ChannelSpec(name='harsh',
                         **{**_MODEM, 'bit_rate_bps': 80.0, 'slot_s': 3.6, 'base_loss': 0.2}),
}
"""The channel presets; sources beside each value."""


@dataclass(frozen=True)
class BroadcastSpec:
    """
    The broadcast trigger: when a vehicle tells its neighbours its state.

    ``event``: at an opportunity (:meth:`ChannelSpec.may_start`), broadcast when what the
    neighbours predict of this vehicle (the same ``predictor`` run on its last broadcast)
    has drifted from its measured state by at least c0 + c1 exp(-decay t) (Seyboth, Dimarogonas,
    Johansson, Automatica 49(1), 2013), drift = |p_hat - p| + ``yaw_weight_m`` |psi_hat - psi|
    (m); also after ``max_silence_s`` without a broadcast (0: never), since a sender cannot
    know that a frame was lost; and at each of its first ``first_repeats`` opportunities
    (default 1). Repeating the first frame keeps one lost first frame from leaving a
    neighbour uninformed for a cycle or more (a 12 s cycle in the 30-vehicle star), but
    measured on chain10 it costs messages and, with random access, collisions, for no gain in
    accuracy (docs/consensus.md). ``periodic``: every ``period_slots``-th opportunity.
    """

    rule: str = 'event'
    c0_m: float = 0.1
    c1_m: float = 1.0
    decay_per_s: float = 0.1
    yaw_weight_m: float = 5.0
    max_silence_s: float = 20.0
    period_slots: int = 1
    predictor: str = 'turn'
    content: str = 'state'
    first_repeats: int = 1

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class CommSpec:
    """The ``communication`` section (module docstring), validated."""

    n_vehicles: int
    edges: tuple[tuple[int, int, float], ...]
    pinned: Mapping[int, float]
    directed: bool = False
    formation_frame: str = 'world'
    broadcast: BroadcastSpec = field(default_factory=BroadcastSpec)
    channel: ChannelSpec = field(default_factory=ChannelSpec)

    def neighbours(self, i: int) -> list[tuple[int, float]]:
        """Return the (j, a_ij) vehicle i hears, sorted by j."""
        out: dict[int, float] = {}
        for a, b, w in self.edges:
            if b == i:
                out[a] = out.get(a, 0.0) + w
            if not self.directed and a == i:
                out[b] = out.get(b, 0.0) + w
        return sorted(out.items())

    def listeners(self, j: int) -> list[int]:
        """Return the vehicles that hear vehicle j, sorted."""
        return [i for i in range(1, self.n_vehicles + 1)
                if any(k == j for k, _ in self.neighbours(i))]

    def pinning_gain(self, i: int) -> float:
        return float(self.pinned.get(i, 0.0))

    def to_dict(self) -> dict[str, Any]:
        return {
            'edges': [[a, b, w] for a, b, w in self.edges],
            'directed': self.directed,
            'pinned': {str(i): b for i, b in sorted(self.pinned.items())},
            'formation_frame': self.formation_frame,
            'broadcast': self.broadcast.to_dict(),
            'channel': self.channel.to_dict(),
        }


_CHANNEL_RULES = {
    'access': ('one of ' + ', '.join(ACCESS_MODES), lambda v: v in ACCESS_MODES),
    'bit_rate_bps': ('in [0, 1e6] bit/s (0: unlimited)', lambda v: 0 <= v <= 1e6),
    'frame_bytes': ('an integer in 1..4096', lambda v: float(v).is_integer() and 1 <= v <= 4096),
    'preamble_s': ('in [0, 60] s', lambda v: 0 <= v <= 60),
    'slot_s': ('in [0, 600] s', lambda v: 0 <= v <= 600),
    'propagation_delay': ('true or false', None),
    'sound_speed_mps': (f'in [{SOUND_SPEED_RANGE_MPS[0]:g}, {SOUND_SPEED_RANGE_MPS[1]:g}] m/s',
                        lambda v: SOUND_SPEED_RANGE_MPS[0] <= v <= SOUND_SPEED_RANGE_MPS[1]),
    'half_duplex': ('true or false', None),
    'collisions': ('true or false', None),
    'base_loss': ('a probability in [0, 1)', lambda v: 0 <= v < 1),
    'loss_range_m': ('>= 0 m', lambda v: v >= 0),
    'max_range_m': ('>= 0 m (0: unlimited)', lambda v: v >= 0),
    'max_range_loss': ('a probability in [0, 1]', lambda v: 0 <= v <= 1),
    'seed': ('an integer in 0..2**53', lambda v: float(v).is_integer() and 0 <= v <= MAX_SEED),
}

_BROADCAST_RULES = {
    'rule': ('one of ' + ', '.join(BROADCAST_RULES), lambda v: v in BROADCAST_RULES),
    'predictor': ('one of ' + ', '.join(PREDICTORS), lambda v: v in PREDICTORS),
    'c0_m': ('>= 0 m', lambda v: v >= 0),
    'c1_m': ('>= 0 m', lambda v: v >= 0),
    'decay_per_s': ('>= 0 1/s', lambda v: v >= 0),
    'yaw_weight_m': ('>= 0 m per rad', lambda v: v >= 0),
    'max_silence_s': ('>= 0 s (0: never)', lambda v: v >= 0),
    'period_slots': ('an integer >= 1', lambda v: float(v).is_integer() and v >= 1),
    'first_repeats': ('an integer >= 1', lambda v: float(v).is_integer() and v >= 1),
    'content': ('one of ' + ', '.join(CONTENTS), lambda v: v in CONTENTS),
}


_NAME = re.compile(r'[A-Za-z0-9_.+-]{1,64}')
"""A channel's name (reports and tables show it)."""


def _typed(spec_cls, data: Mapping[str, Any], rules, where: str, base):
    values: dict[str, Any] = {}
    types = {f.name: f.type for f in fields(spec_cls)}
    for k, v in data.items():
        allowed, ok = rules[k]
        if ok is None:  # a flag
            if not isinstance(v, bool):
                raise CommError(f'{key_path(where, k)} = {shown(v)}: allowed {allowed}')
            values[k] = v
        elif types[k] == 'str':
            if not isinstance(v, str) or not ok(v):
                raise CommError(f'{key_path(where, k)} = {shown(v)}: allowed {allowed}')
            values[k] = v
        else:
            x = _num(v, key_path(where, k), ok, allowed)
            values[k] = int(x) if types[k] == 'int' else x
    return replace(base, **values)


def parse_channel(data: Any, where: str = 'communication.channel') -> ChannelSpec:
    """Return the channel of a preset name or a ``{preset, <field>...}`` mapping."""
    if isinstance(data, str):
        if data not in CHANNEL_PRESETS:
            raise CommError(f'{where} = {shown(data)}: allowed a preset '
                            f'({", ".join(CHANNEL_PRESETS)}) or a mapping')
        return CHANNEL_PRESETS[data]
    _keys(data, {'preset', 'name', *_CHANNEL_RULES}, where)
    preset = data.get('preset', 'ideal')
    if not isinstance(preset, str) or preset not in CHANNEL_PRESETS:
        raise CommError(f'{where}.preset = {shown(preset)}: allowed '
                        f'{", ".join(CHANNEL_PRESETS)}')
    base = CHANNEL_PRESETS[preset]
    body = {k: v for k, v in data.items() if k not in ('preset', 'name')}
    spec = _typed(ChannelSpec, body, _CHANNEL_RULES, where, base)
    name = data.get('name', preset if not body else f'{preset}+custom')
    if not (isinstance(name, str) and _NAME.fullmatch(name)):
        raise CommError(f'{where}.name = {shown(name)}: allowed 1-64 letters, digits and '
                        '_ . + -')
    spec = replace(spec, name=name)
    if spec.access == 'tdma' and spec.slot_s <= spec.airtime_s:
        raise CommError(f'{where}.slot_s = {spec.slot_s:g}: allowed more than the airtime '
                        f'{spec.airtime_s:g} s (8 frame_bytes / bit_rate_bps + preamble_s)')
    if spec.access != 'none' and spec.bit_rate_bps <= 0:
        raise CommError(f'{where}.bit_rate_bps = 0: allowed > 0 with access {spec.access}')
    if spec.access == 'none' and spec.airtime_s > 0:
        raise CommError(f'{where}.access = none: allowed only with bit_rate_bps = 0 (an ideal '
                        'channel); a modem with airtime needs tdma or aloha')
    if spec.max_range_m > 0 and spec.loss_range_m > spec.max_range_m:
        raise CommError(f'{where}.loss_range_m = {spec.loss_range_m:g}: allowed at most '
                        f'max_range_m = {spec.max_range_m:g}')
    return spec


def _vehicle(v: Any, n: int, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= n:
        raise CommError(f'{where} = {shown(v)}: allowed a vehicle index 1..{n}')
    return v


def parse_communication(data: Any, n_vehicles: int) -> CommSpec:
    """Validate a ``communication`` section for a fleet of ``n_vehicles`` (CommError)."""
    where = 'communication'
    _keys(data, {'edges', 'directed', 'pinned', 'formation_frame', 'broadcast', 'channel'},
          where)
    n = n_vehicles
    directed = data.get('directed', False)
    if not isinstance(directed, bool):
        raise CommError(f'{where}.directed = {shown(directed)}: allowed true or false')
    raw_edges = data.get('edges', [])
    if not isinstance(raw_edges, list):
        raise CommError(f'{where}.edges = {shown(raw_edges)}: allowed a list of [i, j] or '
                        '[i, j, weight]')
    edges = []
    seen: dict[tuple[int, int], int] = {}
    for k, e in enumerate(raw_edges):
        w = f'{where}.edges[{k}]'
        if not isinstance(e, list) or len(e) not in (2, 3):
            raise CommError(f'{w} = {shown(e)}: allowed [i, j] or [i, j, weight]')
        a, b = _vehicle(e[0], n, w + '[0]'), _vehicle(e[1], n, w + '[1]')
        if a == b:
            raise CommError(f'{w} = {shown(e)}: a vehicle cannot be its own neighbour')
        weight = _num(e[2], w + '[2]', lambda x: x > 0, 'a weight > 0') if len(e) == 3 else 1.0
        pair = (a, b) if directed else (min(a, b), max(a, b))
        if pair in seen:  # at most one edge a pair: n (n - 1) of them, however long the list
            raise CommError(f'{w} = {shown(e)}: the same pair as {where}.edges[{seen[pair]}]; '
                            'allowed one edge per pair (its weight sums the links)')
        seen[pair] = k
        edges.append((a, b, weight))
    raw_pinned = data.get('pinned')
    if raw_pinned is None or raw_pinned == [] or raw_pinned == {}:
        raise CommError(f'{where}.pinned: no pinned vehicle; allowed {{i: b_i}} or a list of '
                        'vehicle indices that hear the reference')
    pinned: dict[int, float] = {}
    if isinstance(raw_pinned, list):
        for k, v in enumerate(raw_pinned):
            pinned[_vehicle(v, n, f'{where}.pinned[{k}]')] = 1.0
    elif isinstance(raw_pinned, Mapping):
        for k, v in raw_pinned.items():
            at = key_path(f'{where}.pinned', k)
            digits = isinstance(k, str) and re.fullmatch(r'[0-9]{1,9}', k)
            i = _vehicle(int(k) if digits else k, n, f'{at} (the key)')
            if i in pinned:
                raise CommError(f'{at}: uuv_{i} is pinned twice; allowed one gain per vehicle')
            pinned[i] = _num(v, at, lambda x: x > 0, 'a gain b_i > 0')
    else:
        raise CommError(f'{where}.pinned = {shown(raw_pinned)}: allowed {{i: b_i}} or a list')
    frame = data.get('formation_frame', 'world')
    if frame not in ('world', 'heading'):
        raise CommError(f'{where}.formation_frame = {shown(frame)}: allowed world or heading')
    b = data.get('broadcast', {})
    _keys(b, set(_BROADCAST_RULES), f'{where}.broadcast')
    broadcast = _typed(BroadcastSpec, b, _BROADCAST_RULES, f'{where}.broadcast',
                       BroadcastSpec())
    channel = parse_channel(data.get('channel', 'ideal'))
    spec = CommSpec(n, tuple(edges), pinned, directed, frame, broadcast, channel)
    unreachable = _unreachable(spec)
    if unreachable:
        listed = ', '.join(f'uuv_{i}' for i in unreachable)
        raise CommError(f'{where}: no path from a pinned vehicle to {listed}; every vehicle '
                        'needs one along which information flows')
    return spec


def _unreachable(spec: CommSpec) -> list[int]:
    """Return the vehicles no information from a pinned vehicle can reach."""
    hears: dict[int, set[int]] = {j: set() for j in range(1, spec.n_vehicles + 1)}
    for a, b, _ in spec.edges:  # one pass (listeners() is O(n E) a call: n^2 E for the BFS)
        hears[a].add(b)
        if not spec.directed:
            hears[b].add(a)
    informed = set(spec.pinned)
    queue = deque(informed)
    while queue:
        j = queue.popleft()
        for i in hears[j]:
            if i not in informed:
                informed.add(i)
                queue.append(i)
    return [i for i in range(1, spec.n_vehicles + 1) if i not in informed]
