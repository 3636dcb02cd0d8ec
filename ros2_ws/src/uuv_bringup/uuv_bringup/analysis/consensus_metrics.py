"""
Metrics of a leader-follower consensus run: formation, closest approach, channel (pure numpy).

Plain arrays in, from a bag or the batch core: ``t`` (K,) s, ``eta`` (K, N, 3), ``offsets``
(N, 3), ``eta_d`` (K, 3), broadcasts and channel outcomes; plain JSON-able types out
(:func:`consensus_summary`). The inputs, the formation geometry and the conventions:
docs/analysis.md. The table is :func:`uuv_bringup.analysis.text.consensus_table`, the
figures are in :mod:`uuv_bringup.analysis.figures`.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple, Sequence
import warnings

import numpy as np
from uuv_bringup.analysis.metrics import rms, settling_time
from uuv_msgs_py.comms import ChannelSpec, CommSpec
from uuv_msgs_py.names import vehicle_name

__all__ = [
    'OUTCOMES',
    'FAILED_OUTCOMES',
    'DEFAULT_TOLERANCE_M',
    'DEFAULT_T_FROM_S',
    'desired_offsets',
    'slot_error',
    'pair_errors',
    'consecutive_pairs',
    'edge_pairs',
    'all_pairs',
    'formation_pairs',
    'formation_pairs_rule',
    'AlongPathLag',
    'along_path_lag',
    'formation_errors',
    'MinDistance',
    'time_average_age',
    'min_distance',
    'Separation',
    'separation',
    'check_outcomes',
    'channel_metrics',
    'consensus_summary',
]

OUTCOMES = ('delivered', 'lost', 'out_of_range', 'collision', 'half_duplex')
"""What became of a frame at one receiver."""

FAILED_OUTCOMES = OUTCOMES[1:]
"""The outcomes that deliver nothing (marked at the frame's end ``t_end_s``)."""

DEFAULT_TOLERANCE_M = 0.5
"""Settling tolerance on the slot error (m)."""

DEFAULT_T_FROM_S = 60.0
"""Start of the window [t_from, end] of the steady-state RMS and maxima (s)."""

_FRAMES = ('world', 'heading')


# ------------------------------------------------------------------ formation geometry


def _rotate(psi: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """R(psi) xy for psi (K,) and xy (..., 2) broadcast to (K, ..., 2)."""
    c = np.cos(psi).reshape(psi.shape + (1,) * (xy.ndim - 1))
    s = np.sin(psi).reshape(psi.shape + (1,) * (xy.ndim - 1))
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _check_frame(frame: str) -> None:
    if frame not in _FRAMES:
        raise ValueError(f'formation frame {frame!r}: allowed world or heading')


def desired_offsets(
    offsets: np.ndarray, eta_d: np.ndarray | None, frame: str = 'world'
) -> np.ndarray:
    """
    Return each slot's planar offset from the reference position, world frame (K, N, 2) (m).

    ``world``: d_i[:2] at every sample (K = 1 when ``eta_d`` is None); ``heading``:
    R(psi_d(t)) d_i[:2] with psi_d = ``eta_d[:, 2]`` (rad), which is then required.
    """
    _check_frame(frame)
    d = np.asarray(offsets, dtype=float)[:, :2]
    if frame == 'world':
        k = 1 if eta_d is None else np.asarray(eta_d).shape[0]
        return np.broadcast_to(d, (k,) + d.shape)
    if eta_d is None:
        raise ValueError('formation frame heading needs the reference pose eta_d')
    return _rotate(np.asarray(eta_d, dtype=float)[:, 2], d)


def slot_error(
    t: np.ndarray,
    eta: np.ndarray,
    offsets: np.ndarray,
    eta_d: np.ndarray,
    frame: str = 'world',
) -> np.ndarray:
    """
    Return the planar distance of each vehicle from its slot (K, N) (m).

    |p_i(t) - p_d(t) - R(psi_d(t)) d_i[:2]| with R = I for the ``world`` frame; ``t`` (K,)
    (s) only fixes K (checked against ``eta`` (K, N, 3) and ``eta_d`` (K, 3)).
    """
    eta = np.asarray(eta, dtype=float)
    eta_d = np.asarray(eta_d, dtype=float)
    k = np.asarray(t).shape[0]
    if eta.shape[0] != k or eta_d.shape[0] != k:
        raise ValueError(f't, eta, eta_d have {k}, {eta.shape[0]}, {eta_d.shape[0]} samples')
    slot = eta_d[:, None, :2] + desired_offsets(offsets, eta_d, frame)
    return np.linalg.norm(eta[:, :, :2] - slot, axis=-1)


def pair_errors(
    eta: np.ndarray,
    offsets: np.ndarray,
    pairs: Sequence[tuple[int, int]],
    eta_d: np.ndarray | None = None,
    frame: str = 'world',
) -> np.ndarray:
    """
    Return |(p_i - p_j) - R(psi_d) (d_i - d_j)[:2]| for each pair (i, j) (K, P) (m).

    Pairs of 1-based vehicle indices; ``eta_d`` (K, 3) is needed only for ``heading``.
    """
    eta = np.asarray(eta, dtype=float)
    n = eta.shape[1]
    for i, j in pairs:
        if not (1 <= i <= n and 1 <= j <= n):
            raise ValueError(f'pair ({i}, {j}): allowed vehicle indices 1..{n}')
    if not pairs:
        return np.zeros((eta.shape[0], 0))
    d = desired_offsets(offsets, eta_d, frame)  # (K or 1, N, 2)
    ii = np.array([p[0] - 1 for p in pairs])
    jj = np.array([p[1] - 1 for p in pairs])
    rel = eta[:, ii, :2] - eta[:, jj, :2]
    return np.linalg.norm(rel - (d[:, ii] - d[:, jj]), axis=-1)


def consecutive_pairs(n: int) -> list[tuple[int, int]]:
    """Return [(1, 2), (2, 3), ..., (n - 1, n)]."""
    return [(i, i + 1) for i in range(1, n)]


def all_pairs(n: int) -> list[tuple[int, int]]:
    """Return every pair (i, j), 1 <= i < j <= n."""
    return [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]


def edge_pairs(comm: CommSpec) -> list[tuple[int, int]]:
    """Return the communication graph's distinct undirected edges (i, j), i < j, sorted."""
    return sorted({(min(a, b), max(a, b)) for a, b, _ in comm.edges if a != b})


def formation_pairs(comm: CommSpec) -> list[tuple[int, int]]:
    """
    Return the pairs the formation error is scored on (issue 24's acceptance).

    A directed graph (a chain, a star): the consecutive slots (i, i + 1); an undirected one:
    its edges (:func:`edge_pairs`). The formation error of a pair is :func:`pair_errors`.
    """
    n = comm.n_vehicles
    return consecutive_pairs(n) if comm.directed else edge_pairs(comm)


def formation_pairs_rule(comm: CommSpec) -> str:
    """Say in words which pairs :func:`formation_pairs` takes for ``comm``."""
    return ('consecutive pairs (i, i+1)' if comm.directed
            else "the communication graph's edges")


class AlongPathLag(NamedTuple):
    """Where along the path the vehicles are, against the nominal timing."""

    lag_s: np.ndarray
    """(K,) the team's lag: the median over the vehicles of ``vehicle_lag_s`` (s, > 0 behind)."""
    lag_m: np.ndarray
    """(K,) the same along the path: ``lag_s`` times the path speed there (m)."""
    vehicle_lag_s: np.ndarray
    """(K, N) t - s_i: how far behind the nominal time t the slot of vehicle i fits best (s)."""
    vehicle_lag_m: np.ndarray
    """(K, N) the same along the path (m)."""


def along_path_lag(t: np.ndarray, eta: np.ndarray, offsets: np.ndarray, reference,
                   frame: str = 'world', iterations: int = 5, h: float = 0.05) -> AlongPathLag:
    """
    Return the :class:`AlongPathLag` of the vehicles ``eta`` (K, N, 3) behind ``reference``.

    ``reference.evaluate(s) -> (eta_d, eta_d_dot)`` is the nominal-time path. For vehicle i
    and sample k, the path time s where its slot p_d(s) + R(psi_d(s)) d_i comes closest to
    it: Gauss-Newton steps on s from s = t_k (the slope by a central difference of ``h``
    s). The team's lag is the median over the vehicles, so one vehicle left behind does not
    move it. A leader that slows down makes the lag grow with no pair error at all: the lag
    is where the team is along the path, not its formation.
    """
    _check_frame(frame)
    t = np.asarray(t, dtype=float)
    p = np.asarray(eta, dtype=float)[:, :, :2]
    k, n = p.shape[:2]
    d = np.asarray(offsets, dtype=float)

    def slots(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return each vehicle's slot at path times s (K, N) and the path speed there."""
        eta_d, eta_d_dot = reference.evaluate(s.ravel())  # row k n + i
        off = np.tile(d[:, :2], (k, 1))
        if frame == 'heading':  # R(psi_d(s_ki)) d_i
            c, si = np.cos(eta_d[:, 2]), np.sin(eta_d[:, 2])
            off = np.stack([c * off[:, 0] - si * off[:, 1], si * off[:, 0] + c * off[:, 1]], 1)
        pos = (eta_d[:, :2] + off).reshape(k, n, 2)
        return pos, np.linalg.norm(eta_d_dot[:, :2], axis=1).reshape(k, n)

    s = np.repeat(t[:, None], n, axis=1)
    for _ in range(iterations):
        c = slots(s)[0]
        dc = (slots(s + h)[0] - slots(s - h)[0]) / (2.0 * h)
        norm2 = np.sum(dc * dc, axis=-1)
        step = np.sum((p - c) * dc, axis=-1) / np.maximum(norm2, 1e-12)
        s = s + np.clip(np.where(norm2 > 1e-12, step, 0.0), -60.0, 60.0)
    speed = slots(s)[1]
    lag_s = t[:, None] - s
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)  # a sample with every vehicle NaN
        team = np.nanmedian(lag_s, axis=1)
        team_m = np.nanmedian(lag_s * speed, axis=1)
    return AlongPathLag(team, team_m, lag_s, lag_s * speed)


def formation_errors(t: np.ndarray, eta: np.ndarray, offsets: np.ndarray, comm: CommSpec,
                     eta_d: np.ndarray, lag: AlongPathLag | None = None,
                     reference=None) -> tuple[list[tuple[int, int]], np.ndarray]:
    """
    Return the :func:`formation_pairs` of ``comm`` and their :func:`pair_errors` (K, P) (m).

    In the ``heading`` frame the desired relative positions turn with the path heading where
    the team is: psi_d at the team's fitted path time t - ``lag.lag_s`` (``reference`` needed
    for it), so a team behind the nominal timing on a turn shows no formation error for it;
    otherwise (and always in the ``world`` frame) at ``eta_d``, the nominal timing.
    """
    pairs = formation_pairs(comm)
    if not pairs:
        return pairs, np.zeros((np.asarray(eta).shape[0], 0))
    at = eta_d
    if comm.formation_frame == 'heading' and lag is not None and reference is not None:
        fitted = np.asarray(t, dtype=float) - np.nan_to_num(lag.lag_s)
        at = reference.evaluate(fitted)[0]
    return pairs, pair_errors(eta, offsets, pairs, at, comm.formation_frame)


class MinDistance(NamedTuple):
    """Per vehicle, the closest approach to any other vehicle (arrays (N,))."""

    distance_m: np.ndarray
    """Minimum over time of the planar distance to the nearest other vehicle (m); NaN if none."""
    index: np.ndarray
    """Sample index k of that minimum; -1 if none."""
    t_s: np.ndarray
    """Its time t[k] (s); NaN if none or no ``t`` was given."""
    other: np.ndarray
    """The other vehicle (1-based); 0 if none."""


def min_distance(eta: np.ndarray, t: np.ndarray | None = None) -> MinDistance:
    """
    Return each vehicle's closest approach to any other vehicle over the run.

    ``eta`` (K, N, 3) world poses; samples with a NaN position are skipped. ``t`` (K,) (s)
    gives the times of the minima.
    """
    p = np.asarray(eta, dtype=float)[:, :, :2]
    k, n = p.shape[:2]
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)  # (K, N, N)
    d[:, np.arange(n), np.arange(n)] = np.inf
    d = np.where(np.isfinite(d), d, np.inf).transpose(1, 0, 2).reshape(n, k * n)  # [i, k n + j]
    dist = np.full(n, np.nan)
    index = np.full(n, -1, dtype=int)
    t_s = np.full(n, np.nan)
    other = np.zeros(n, dtype=int)
    if d.size == 0:
        return MinDistance(dist, index, t_s, other)
    flat = np.argmin(d, axis=1)
    for i in range(n):
        if np.isfinite(d[i, flat[i]]):
            dist[i] = d[i, flat[i]]
            index[i], other[i] = divmod(int(flat[i]), n)
            other[i] += 1
            if t is not None:
                t_s[i] = float(np.asarray(t)[index[i]])
    return MinDistance(dist, index, t_s, other)


class Separation(NamedTuple):
    """Distances between vehicles over a run against the floor min(floor_m, initial)."""

    closest_m: np.ndarray
    """(K, N) each vehicle's distance to its nearest other vehicle at each sample (m)."""
    margin_m: float
    """Smallest d_ij(t) - min(floor_m, d_ij(0)) over every pair and sample (m; >= 0: held)."""
    pair: tuple[int, int]
    """The pair (1-based) of that smallest margin."""
    index: int
    """The sample index of that smallest margin."""
    min_distance_m: float
    """Smallest distance between any two vehicles over the run (m)."""


def separation(eta: np.ndarray, floor_m: float = 1.0, chunk: int = 2000) -> Separation:
    """
    Return the :class:`Separation` of world poses ``eta`` (K, N, 3), N >= 2 (planar).

    A pair's floor is min(``floor_m``, its distance at the first sample) (issue 24: every
    pair at least min(1 m, initial distance) apart at every sample); ``chunk`` samples at
    a time keep the (K, N, N) distances out of memory.
    """
    p = np.asarray(eta, dtype=float)[:, :, :2]
    k, n = p.shape[:2]
    if n < 2 or k == 0:
        raise ValueError(f'eta has {k} samples of {n} vehicles: allowed N >= 2, K >= 1')
    iu = np.triu_indices(n, 1)
    d0 = np.linalg.norm(p[0, :, None] - p[0, None], axis=-1)
    floor = np.minimum(float(floor_m), d0)
    closest = np.empty((k, n))
    best = (math.inf, 0, 0)
    dmin = math.inf
    for a in range(0, k, chunk):
        d = np.linalg.norm(p[a:a + chunk, :, None] - p[a:a + chunk, None], axis=-1)
        m = (d - floor)[:, iu[0], iu[1]]
        flat = int(np.argmin(m))
        if m.flat[flat] < best[0]:
            best = (float(m.flat[flat]), a + flat // m.shape[1], flat % m.shape[1])
        dmin = min(dmin, float(d[:, iu[0], iu[1]].min()))
        d[:, np.arange(n), np.arange(n)] = np.inf
        closest[a:a + chunk] = d.min(axis=2)
    q = best[2]
    return Separation(closest, best[0], (int(iu[0][q]) + 1, int(iu[1][q]) + 1), int(best[1]),
                      dmin)


# ------------------------------------------------------------------ channel


def _float(x: Any) -> float | None:
    """Return a finite float, or None (for nan, inf and None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def check_outcomes(outcomes: Sequence[Mapping[str, Any]]) -> None:
    """Raise ValueError naming the first outcome not in :data:`OUTCOMES`."""
    for k, o in enumerate(outcomes):
        if o['outcome'] not in OUTCOMES:
            raise ValueError(f'outcomes[{k}].outcome = {o["outcome"]!r}: allowed '
                             + ', '.join(OUTCOMES))


def _delivered(o: Mapping[str, Any]) -> bool:
    return o['outcome'] == 'delivered' and math.isfinite(float(o['t_delivered_s']))


def time_average_age(t_send: np.ndarray, t_delivered: np.ndarray, t_end: float) -> float | None:
    """
    Return the time-average of the age of the newest delivered state, over [first delivery, end].

    At time t the receiver holds the delivered frame with the largest send time among those
    delivered by t; its age is t - t_send (s), growing with slope 1 between deliveries, so
    the integral is exact. Deliveries after ``t_end`` are ignored; None if there is none;
    the age at the first delivery if it is at ``t_end``.
    """
    ts = np.asarray(t_send, dtype=float)
    td = np.asarray(t_delivered, dtype=float)
    ok = np.isfinite(td) & (td <= t_end)
    if not ok.any():
        return None
    order = np.argsort(td[ok], kind='stable')
    td, ts = td[ok][order], ts[ok][order]
    newest = np.maximum.accumulate(ts)
    bounds = np.append(td, t_end)
    span = t_end - td[0]
    if span <= 0:
        return float(td[0] - newest[0])
    area = np.sum(((bounds[1:] - newest) ** 2 - (bounds[:-1] - newest) ** 2) / 2.0)
    return float(area / span)


def channel_metrics(
    outcomes: Sequence[Mapping[str, Any]],
    broadcasts: Mapping[int, np.ndarray],
    duration_s: float,
    n: int,
    channel: ChannelSpec,
    comm: CommSpec | None = None,
) -> dict[str, dict[str, Any]]:
    """
    Return per vehicle (``uuv_<i>``) its use of the channel and what it heard.

    ``duration_s``: the run [0, duration_s] (s). As sender: ``broadcasts``, ``broadcasts_per_s``,
    ``bytes_per_s`` (``frame_bytes`` per broadcast, B/s); ``fair_share_bytes_per_s`` =
    capacity_bps(n) / 8 / n (a TDMA slot's worth; None if the channel is unlimited);
    ``share_of_fair`` and ``share_of_team`` (of capacity_bps(n) / 8, the whole team's),
    0.0 for an unlimited channel; ``sent_delivered_share``: delivered / outcomes of its
    frames over all receivers. As receiver: ``frames`` (outcomes at it), the count of each
    of :data:`OUTCOMES`, ``delivered_share``; age of information at delivery
    t_delivered - t_send (``age_at_delivery_mean_s``, ``..._max_s``); the age at the
    receiver, per neighbour j the time-average of t - t_send of the newest state of j
    delivered (:func:`time_average_age`) in ``age_at_receiver_by_neighbour_s``, and its mean
    and max over the neighbours heard (``age_at_receiver_mean_s``, ``..._max_s``).
    Neighbours are ``comm.neighbours(i)`` if ``comm`` is given (None for one never heard),
    else the senders of the outcomes at i. None where a figure is not defined.
    """
    check_outcomes(outcomes)
    cap = channel.capacity_bps(n)
    team_bytes = cap / 8.0 if math.isfinite(cap) else math.inf
    fair = team_bytes / n if n else math.inf
    rate_ok = duration_s > 0
    out: dict[str, dict[str, Any]] = {}
    for i in range(1, n + 1):
        b = np.asarray(broadcasts.get(i, ()), dtype=float)
        nb = int(b.size)
        bps = nb * channel.frame_bytes / duration_s if rate_ok else None
        mine = [o for o in outcomes if int(o['receiver']) == i]
        sent = [o for o in outcomes if int(o['sender']) == i]
        counts = {k: sum(1 for o in mine if o['outcome'] == k) for k in OUTCOMES}
        ages = np.array([float(o['t_delivered_s']) - float(o['t_send_s'])
                         for o in mine if _delivered(o)])
        if comm is not None:
            heard = [j for j, _ in comm.neighbours(i)]
        else:
            heard = sorted({int(o['sender']) for o in mine})
        by_nb: dict[str, float | None] = {}
        for j in heard:
            dj = [o for o in mine if int(o['sender']) == j and _delivered(o)]
            by_nb[vehicle_name(j)] = time_average_age(
                np.array([float(o['t_send_s']) for o in dj]),
                np.array([float(o['t_delivered_s']) for o in dj]),
                duration_s,
            )
        known = [a for a in by_nb.values() if a is not None]
        out[vehicle_name(i)] = {
            'broadcasts': nb,
            'broadcasts_per_s': nb / duration_s if rate_ok else None,
            'bytes_per_s': bps,
            'fair_share_bytes_per_s': _float(fair),
            'share_of_fair': None if bps is None else float(bps / fair),
            'share_of_team': None if bps is None else float(bps / team_bytes),
            'sent_delivered_share': (
                sum(1 for o in sent if _delivered(o)) / len(sent) if sent else None
            ),
            'frames': len(mine),
            **counts,
            'delivered_share': counts['delivered'] / len(mine) if mine else None,
            'age_at_delivery_mean_s': float(ages.mean()) if ages.size else None,
            'age_at_delivery_max_s': float(ages.max()) if ages.size else None,
            'age_at_receiver_mean_s': float(np.mean(known)) if known else None,
            'age_at_receiver_max_s': float(np.max(known)) if known else None,
            'age_at_receiver_by_neighbour_s': by_nb,
        }
    return out


# ------------------------------------------------------------------ summary


def _window(t: np.ndarray, x: np.ndarray, t_from: float) -> tuple[float | None, float | None]:
    """(RMS, max) of ``x`` (K,) over the samples with t >= t_from; Nones if none."""
    x = np.asarray(x, dtype=float)[np.asarray(t) >= t_from]
    if x.size == 0:
        return None, None
    return _float(rms(x)), _float(np.max(x))


def _worst_pair_window(t, pair_err, pairs, i: int, t_from: float):
    """(RMS, max) over t >= t_from of the worst, at each sample, of vehicle i's pairs."""
    cols = [k for k, p in enumerate(pairs) if i in p]
    if not cols:
        return None, None
    with np.errstate(invalid='ignore'):
        return _window(t, np.max(pair_err[:, cols], axis=1), t_from)


def _pair_key(p: tuple[int, int]) -> str:
    return f'{p[0]}-{p[1]}'


def _formation_fleet(t, pe, pairs, comm, tolerance, t_from) -> dict[str, Any]:
    """Return the fleet's formation-error keys of :func:`consensus_summary`."""
    out: dict[str, Any] = {'formation_pairs': formation_pairs_rule(comm),
                           'rms_formation_error_m': None, 'max_formation_error_m': None,
                           'formation_worst_pair': None, 'formation_worst_t_s': None,
                           'formation_settling_time_s': None}
    if not pairs or not t.size:
        return out
    worst = np.max(pe, axis=1)
    out['formation_settling_time_s'] = settling_time(t, worst, tolerance)
    late = t >= t_from
    if not late.any():
        return out
    out['rms_formation_error_m'], out['max_formation_error_m'] = _window(t, worst, t_from)
    k, q = np.unravel_index(int(np.argmax(pe[late])), pe[late].shape)
    out['formation_worst_pair'] = _pair_key(pairs[q])
    out['formation_worst_t_s'] = float(t[late][k])
    return out


def _lag_fleet(t, lag: AlongPathLag | None, t_from) -> dict[str, Any]:
    """Return the fleet's along-path lag keys of :func:`consensus_summary` (None: no path)."""
    keys = ('along_path_lag_final_m', 'along_path_lag_final_s', 'along_path_lag_max_m')
    if lag is None or not t.size:
        return dict.fromkeys(keys)
    late = np.abs(lag.lag_m[t >= t_from])
    return dict(zip(keys, (_float(lag.lag_m[-1]), _float(lag.lag_s[-1]),
                           _float(np.nanmax(late)) if late.size else None)))


def _channel_fleet(rows: list[dict], outcomes, duration: float) -> dict[str, Any]:
    """Return the fleet's channel totals of :func:`consensus_summary` (``rows``: per vehicle)."""
    frames = sum(r['frames'] for r in rows)
    ages = [float(o['t_delivered_s']) - float(o['t_send_s']) for o in outcomes if _delivered(o)]
    bps = [r['bytes_per_s'] for r in rows]
    team = [r['share_of_team'] for r in rows]
    return {
        'broadcasts': sum(r['broadcasts'] for r in rows),
        'broadcasts_per_s': (sum(r['broadcasts'] for r in rows) / duration
                             if duration > 0 else None),
        'bytes_per_s': None if None in bps else float(sum(bps)),
        'share_of_team': None if None in team else float(sum(team)),
        'frames': frames,
        **{k: sum(r[k] for r in rows) for k in OUTCOMES},
        'delivered_share': sum(r['delivered'] for r in rows) / frames if frames else None,
        'age_at_delivery_mean_s': float(np.mean(ages)) if ages else None,
        'age_at_delivery_max_s': float(np.max(ages)) if ages else None,
    }


def consensus_summary(
    t: np.ndarray,
    eta: np.ndarray,
    offsets: np.ndarray,
    comm: CommSpec,
    eta_d: np.ndarray,
    broadcasts: Mapping[int, np.ndarray],
    outcomes: Sequence[Mapping[str, Any]],
    channel: ChannelSpec | None = None,
    tolerance: float = DEFAULT_TOLERANCE_M,
    t_from: float = DEFAULT_T_FROM_S,
    reference=None,
) -> dict[str, Any]:
    """
    Return the run's metrics: ``{tolerance_m, t_from_s, formation_frame, vehicles, fleet}``.

    The formation error first: ``fleet.formation_pairs`` (:func:`formation_pairs_rule`),
    over [t_from, end] the worst of those pairs' :func:`pair_errors` at each sample
    (``rms_formation_error_m``), their largest (``max_formation_error_m``, the pair
    ``formation_worst_pair`` 'i-j' at ``formation_worst_t_s``), the settling of the worst
    (``formation_settling_time_s``); per vehicle ``rms_formation_error_m``,
    ``max_formation_error_m`` over its formation pairs (:func:`formation_errors`). The slot
    errors below are against
    the nominal timing ``eta_d``: a leader's pace change shows there as the team's lag. With
    ``reference`` (``evaluate(s)``, the nominal-time path) the fleet also has that lag
    (:func:`along_path_lag`): ``along_path_lag_final_m``, ``..._final_s``, and the largest
    ``|lag|`` over [t_from, end], ``along_path_lag_max_m`` (None without a reference).

    ``vehicles.uuv_<i>``: ``settling_time_s`` of the slot error (:func:`slot_error`, m) at
    ``tolerance`` (m) (:func:`uuv_bringup.analysis.metrics.settling_time`; None if never),
    ``rms_slot_error_m``, ``max_slot_error_m`` over [t_from, end], ``final_slot_error_m``;
    ``rms_pair_error_m``, ``max_pair_error_m`` of the worst, at each sample, of its
    consecutive pairs (i - 1, i), (i, i + 1) (:func:`pair_errors`) over [t_from, end];
    ``rms_neighbour_error_m``, ``max_neighbour_error_m``: the same over the pairs it forms
    with its neighbours in the communication graph; ``min_distance_m`` to any other
    vehicle, ``min_distance_t_s``, ``min_distance_to``; and the :func:`channel_metrics`
    of the run [0, t[-1]] (``channel`` defaults to ``comm.channel``).

    ``fleet``: ``settling_time_s`` (the last vehicle's; None if one never settles), over
    [t_from, end] the worst consecutive-pair error at each sample (``rms_worst_pair_error_m``)
    and the maximum over consecutive pairs of their maxima (``max_pair_error_m``, per pair
    in ``max_pair_error_by_pair_m``, keys ``'i-j'``), the maximum over all pairs i < j
    (``max_any_pair_error_m``), ``min_distance_m``; channel totals: ``broadcasts``,
    ``broadcasts_per_s``, ``bytes_per_s``, ``share_of_team``, ``frames``, the outcome counts,
    ``delivered_share`` and ``age_at_delivery_mean_s`` / ``..._max_s``.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    n = eta.shape[1]
    frame = comm.formation_frame
    channel = comm.channel if channel is None else channel
    se = slot_error(t, eta, offsets, eta_d, frame)
    cons = consecutive_pairs(n)
    pe = pair_errors(eta, offsets, cons, eta_d, frame)
    pe_all = pair_errors(eta, offsets, all_pairs(n), eta_d, frame)
    edges = edge_pairs(comm)
    pe_nbr = pair_errors(eta, offsets, edges, eta_d, frame) if edges else None
    lag = along_path_lag(t, eta, offsets, reference, frame) if reference is not None else None
    fpairs, pe_form = formation_errors(t, eta, offsets, comm, eta_d, lag, reference)
    md = min_distance(eta, t)
    duration = float(t[-1]) if t.size else 0.0
    ch = channel_metrics(outcomes, broadcasts, duration, n, channel, comm)
    vehicles: dict[str, dict[str, Any]] = {}
    for i in range(1, n + 1):
        rms_e, max_e = _window(t, se[:, i - 1], t_from)
        rms_p, max_p = _worst_pair_window(t, pe, cons, i, t_from)
        rms_n, max_n = _worst_pair_window(t, pe_nbr, edges, i, t_from)
        rms_f, max_f = _worst_pair_window(t, pe_form, fpairs, i, t_from)
        vehicles[vehicle_name(i)] = {
            'rms_formation_error_m': rms_f,
            'max_formation_error_m': max_f,
            'settling_time_s': settling_time(t, se[:, i - 1], tolerance),
            'rms_neighbour_error_m': rms_n,
            'max_neighbour_error_m': max_n,
            'rms_slot_error_m': rms_e,
            'max_slot_error_m': max_e,
            'final_slot_error_m': _float(se[-1, i - 1]) if t.size else None,
            'rms_pair_error_m': rms_p,
            'max_pair_error_m': max_p,
            'min_distance_m': _float(md.distance_m[i - 1]),
            'min_distance_t_s': _float(md.t_s[i - 1]),
            'min_distance_to': vehicle_name(int(md.other[i - 1])) if md.other[i - 1] else None,
            **ch[vehicle_name(i)],
        }
    settle = [v['settling_time_s'] for v in vehicles.values()]
    if cons:
        rms_w, _ = _window(t, np.max(pe, axis=1), t_from)
        by_pair = {_pair_key(p): _window(t, pe[:, k], t_from)[1] for k, p in enumerate(cons)}
        maxima = [m for m in by_pair.values() if m is not None]
        max_pair = max(maxima) if maxima else None
        max_any = _window(t, np.max(pe_all, axis=1), t_from)[1]
    else:
        rms_w, by_pair, max_pair, max_any = None, {}, None, None
    fleet = {
        'vehicles': n,
        **_formation_fleet(t, pe_form, fpairs, comm, tolerance, t_from),
        **_lag_fleet(t, lag, t_from),
        'settling_time_s': None if any(s is None for s in settle) or not settle else max(settle),
        'rms_worst_pair_error_m': rms_w,
        'max_pair_error_m': max_pair,
        'max_pair_error_by_pair_m': by_pair,
        'max_any_pair_error_m': max_any,
        'min_distance_m': (_float(np.nanmin(md.distance_m))
                           if np.isfinite(md.distance_m).any() else None),
        **_channel_fleet(list(ch.values()), outcomes, duration),
    }
    return {
        'tolerance_m': float(tolerance),
        't_from_s': float(t_from),
        'formation_frame': frame,
        'channel': channel.name,
        'vehicles': vehicles,
        'fleet': fleet,
    }
