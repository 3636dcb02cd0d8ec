"""
Figures of a consensus bag's network (PNG): topology, broadcasts, formation error, lag, separation.

Pure plotting of plain arrays (:mod:`.consensus_metrics` computes them). Which reads first:
:func:`plot_formation_errors` (pair errors against the slot distances, what the consensus
is for); the slot errors against the nominal timing are the team's along-path lag plus the
formation error, drawn apart in :func:`plot_along_path_lag`. Beyond
:data:`figures_style.LEGEND_MAX_VEHICLES` vehicles (or pairs), curves become a band: the
range over vehicles (pairs), the median and the worst, so 30 vehicles or 435 pairs read.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence
import warnings

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from uuv_bringup.analysis import consensus_metrics as cm  # noqa: E402
from uuv_bringup.analysis.consensus_metrics import check_outcomes, OUTCOMES  # noqa: E402
from uuv_bringup.analysis.figures_style import (  # noqa: E402
    LEGEND_MAX_VEHICLES,
    legend_outside,
    save as _save,
    VehicleColours,
)
from uuv_msgs_py.comms import CommSpec  # noqa: E402
from uuv_msgs_py.coordination import pace_at  # noqa: E402
from uuv_msgs_py.names import vehicle_name  # noqa: E402

__all__ = ['plot_topology', 'plot_broadcast_timeline', 'plot_formation_errors',
           'plot_along_path_lag', 'plot_separation', 'band']

_LABEL_BOX = {'fc': 'white', 'ec': 'none', 'alpha': 0.8, 'pad': 1}

_OUTCOME_STYLE = {
    'delivered': ('tab:green', 'o'),
    'lost': ('0.45', 'x'),
    'collision': ('tab:red', 'x'),
    'half_duplex': ('tab:orange', 'x'),
    'out_of_range': ('tab:purple', 'x'),
}


def plot_topology(comm: CommSpec, offsets: np.ndarray, path: str | Path) -> Path:
    """
    Draw the communication graph with the vehicles at their slots (PNG).

    Vehicles at (x, y) of ``offsets`` (m, slot frame); edges as lines (arrows j -> i where i
    hears j if directed), weights a_ij shown unless all 1; pinned vehicles ringed, with a
    ``reference`` node (at the origin, the reference position; ahead of the team if a slot
    is there) linked to each by an arrow labelled with its pinning gain b_i.
    """
    pos = np.asarray(offsets, dtype=float)[:, :2]
    n = pos.shape[0]
    span = max(float(np.ptp(pos[:, 0])) if n else 0.0,
               float(np.ptp(pos[:, 1])) if n else 0.0, 1.0)
    # The reference node beside the team, level with the pinned vehicles (a slot may sit at
    # the reference position itself, and slots between others would hide its arrows).
    pinned_y = [pos[i - 1, 1] for i in comm.pinned] or [0.0]
    ref = np.array([float(np.max(pos[:, 0])) + 0.3 * span if n else 0.0,
                    float(np.mean(pinned_y))])

    def hides(a: int, b: int) -> bool:
        """Return True if the straight edge a-b runs through another vehicle's slot."""
        p, q = pos[a - 1], pos[b - 1]
        d = q - p
        length = float(np.hypot(*d)) or 1.0
        for k in range(n):
            if k in (a - 1, b - 1):
                continue
            f = float(np.dot(pos[k] - p, d)) / length**2
            if 0.0 < f < 1.0 and np.hypot(*(p + f * d - pos[k])) < 0.08 * span:
                return True
        return False
    colours = VehicleColours(n)
    big = 1.0 if n <= 10 else max(0.35, math.sqrt(10.0 / n))  # marker scale: 30 slots fit
    fig, ax = plt.subplots(figsize=(7, 6))
    weighted = any(w != 1.0 for _, _, w in comm.edges)
    pairs = {(a, b) for a, b, _ in comm.edges}
    for a, b, w in comm.edges:
        bend = 0.15 if comm.directed and (b, a) in pairs else 0.0
        if hides(a, b):
            bend = 0.45
        ax.annotate(
            '', xy=pos[b - 1], xytext=pos[a - 1],
            arrowprops={'arrowstyle': '-|>' if comm.directed else '-', 'color': '0.3',
                        'lw': 1.4 * big, 'shrinkA': 14 * big, 'shrinkB': 14 * big,
                        'mutation_scale': 16 * big,
                        'connectionstyle': f'arc3,rad={bend}'},
        )
        if weighted:  # on the (arc's) midpoint, mid + rad / 2 (dy, -dx) for matplotlib's arc3
            d = pos[b - 1] - pos[a - 1]
            mid = (pos[a - 1] + pos[b - 1]) / 2.0 + bend / 2.0 * np.array([d[1], -d[0]])
            ax.text(mid[0], mid[1], f'a={w:g}', fontsize=8, color='0.2', ha='center',
                    va='center', bbox=_LABEL_BOX)
    for i, b in sorted(comm.pinned.items()):
        ax.annotate(
            '', xy=pos[i - 1], xytext=ref,
            arrowprops={'arrowstyle': '-|>', 'color': 'tab:red', 'lw': 1.2, 'ls': '--',
                        'shrinkA': 16, 'shrinkB': 14 * big, 'mutation_scale': 14},
        )
        mid = (ref + pos[i - 1]) / 2.0
        ax.text(mid[0], mid[1], f'b={b:g}', fontsize=8, color='tab:red', ha='center',
                va='center', bbox=_LABEL_BOX)
    for i in range(1, n + 1):
        pinned = i in comm.pinned
        ax.scatter(*pos[i - 1], s=520 * big ** 2, color=colours(i), zorder=3,
                   edgecolors='tab:red' if pinned else 'k', linewidths=3.0 if pinned else 1.0)
        ax.text(*pos[i - 1], str(i), ha='center', va='center', color='white',
                fontweight='bold', fontsize=10 * big if n <= 10 else 6.5, zorder=4)
    ax.scatter(*ref, s=700, marker='s', color='white', edgecolors='tab:red', linewidths=1.5,
               zorder=3)
    ax.text(*ref, 'ref', ha='center', va='center', fontsize=8, color='tab:red', zorder=4)
    ax.scatter([], [], s=80, color='0.7', edgecolors='tab:red', linewidths=2.5,
               label='pinned (hears the reference)')
    ax.scatter([], [], s=80, marker='s', color='white', edgecolors='tab:red',
               label='reference')
    ax.set_aspect('equal', adjustable='datalim')
    ax.margins(0.2)
    ax.set_xlabel('slot x (m)')
    ax.set_ylabel('slot y (m)')
    kind = 'directed: an arrow j -> i, i hears j' if comm.directed else 'undirected'
    ax.set_title(f'Communication graph ({kind}), formation frame {comm.formation_frame}, '
                 f'channel {comm.channel.name}', fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc='best')
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_broadcast_timeline(
    broadcasts: Mapping[int, np.ndarray],
    outcomes: Sequence[Mapping[str, Any]],
    n: int,
    path: str | Path,
    t_range: tuple[float, float] | None = None,
) -> Path:
    """
    Draw one row per vehicle: a tick per broadcast, a marker per frame it received (PNG).

    Delivered frames are marked (o) at ``t_delivered_s`` on the receiver's row, frames
    lost, collided, missed half-duplex or out of range (x) at ``t_end_s``, coloured by
    outcome; ``t_range`` (s) limits the time axis.
    """
    check_outcomes(outcomes)
    lo, hi = (-math.inf, math.inf) if t_range is None else t_range
    colours = VehicleColours(n)
    row_in = 0.8 if n <= 10 else 0.25  # inches a row: 30 rows fit a page
    fig, ax = plt.subplots(figsize=(11, 1.2 + row_in * n), layout='constrained')
    for i in range(1, n + 1):
        b = np.asarray(broadcasts.get(i, ()), dtype=float)
        b = b[(b >= lo) & (b <= hi)]
        ax.eventplot([b], lineoffsets=i + 0.12, linelengths=0.4, colors=[colours(i)],
                     linewidths=0.9)
    ax.plot([], [], '|', color='0.3', ms=12, label='broadcast (sender row)')
    for kind in OUTCOMES:
        key = 't_delivered_s' if kind == 'delivered' else 't_end_s'
        pts = np.array([(float(o[key]), int(o['receiver'])) for o in outcomes
                        if o['outcome'] == kind], dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts[:, 0]) & (pts[:, 0] >= lo) & (pts[:, 0] <= hi)]
        c, m = _OUTCOME_STYLE[kind]
        ax.scatter(pts[:, 0], pts[:, 1] - 0.22, s=18 if m == 'o' else 26, marker=m, color=c,
                   linewidths=1.0, label=f'{kind.replace("_", " ")} ({len(pts)}, receiver row)')
    ax.set_yticks(range(1, n + 1), [vehicle_name(i) for i in range(1, n + 1)],
                  fontsize=None if n <= 10 else 7)
    ax.set_ylim(n + 0.6, 0.4)
    if t_range is not None:
        ax.set_xlim(*t_range)
    ax.set_xlabel('t (s)')
    ax.grid(True, axis='x', alpha=0.3)
    legend_outside(ax, fontsize=7)
    ax.set_title('Broadcasts and what each receiver got', fontsize=10)
    return _save(fig, Path(path))


def band(ax, t: np.ndarray, values: np.ndarray, colour: str = 'tab:blue', what: str = '',
         floor: float | None = None, median: bool = True) -> None:
    """
    Draw the range over the columns of ``values`` (K, M) as a band, the median as a line.

    ``what`` names the columns in the labels ('vehicles', 'pairs'); ``floor`` clips from
    below (a log axis). NaN columns are skipped at that sample.
    """
    v = np.asarray(values, dtype=float)
    if floor is not None:
        v = np.maximum(v, floor)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)  # an all-NaN sample
        lo, med, hi = np.nanmin(v, axis=1), np.nanmedian(v, axis=1), np.nanmax(v, axis=1)
    ax.fill_between(t, lo, hi, color=colour, alpha=0.25, lw=0,
                    label=f'range over the {v.shape[1]} {what}')
    if median:
        ax.plot(t, med, color=colour, lw=1.0, label=f'median over the {what}')


def _pair_text(p) -> str:
    return p if isinstance(p, str) else f'{p[0]}-{p[1]}'


def plot_formation_errors(
    t: np.ndarray,
    pair_err: np.ndarray,
    pair_labels: Sequence[str | tuple[int, int]],
    path: str | Path,
    tolerance: float | None = None,
    t_from: float | None = None,
    rule: str = '',
) -> Path:
    """
    Draw the formation error: each pair's error against its slot distance (PNG, log scale).

    ``pair_err`` (K, P) = |(p_i - p_j) - R(psi_d) (d_i - d_j)| (m, :func:`pair_errors`) at
    ``t`` (K,) (s), ``pair_labels`` strings or (i, j); a line and a legend entry a pair up to
    :data:`LEGEND_MAX_VEHICLES` pairs, beyond: the band over pairs, their median and the
    worst at each sample, with the pair of the largest error after ``t_from`` (s) drawn
    alone. ``tolerance`` (m) a dashed line; ``rule`` says which pairs (the title).
    """
    t = np.asarray(t, dtype=float)
    pe = np.asarray(pair_err, dtype=float).reshape(t.size, -1)
    labels = [_pair_text(p) for p in pair_labels]
    floor = 1e-6
    fig, ax = plt.subplots(figsize=(12, 5.2), layout='constrained')
    late = t >= (t_from if t_from is not None else -math.inf)
    if pe.shape[1] <= LEGEND_MAX_VEHICLES:
        for k, lab in enumerate(labels):
            ax.plot(t, np.maximum(pe[:, k], floor), color=plt.get_cmap('tab10')(k % 10), lw=1.2,
                    label=f'pair {lab}')
    elif pe.shape[1]:
        band(ax, t, pe, what='pairs', floor=floor)
        ax.plot(t, np.maximum(pe.max(axis=1), floor), color='k', lw=0.9,
                label='worst pair at each sample')
        if late.any():
            q = int(np.argmax(pe[late].max(axis=0)))
            ax.plot(t, np.maximum(pe[:, q], floor), color='tab:red', lw=1.0,
                    label=f'pair {labels[q]}: the largest after t = {t[late][0]:g} s '
                          f'({pe[late, q].max():.3g} m)')
    if tolerance is not None:
        ax.axhline(tolerance, color='k', ls='--', lw=0.8, label=f'tolerance {tolerance:g} m')
    if t_from is not None and t.size and t[0] < t_from <= t[-1]:
        ax.axvline(t_from, color='0.4', ls=':', lw=0.9, label=f'summary window from {t_from:g} s')
    ax.set_yscale('log')
    ax.set_xlim(t[0] if t.size else 0.0, t[-1] if t.size else 1.0)
    ax.set_ylabel('pair error |(p_i - p_j) - desired(i, j)| (m)')
    ax.set_xlabel('t (s)')
    ax.grid(True, which='both', alpha=0.3)
    legend_outside(ax, fontsize=8)
    ax.set_title('Formation error: each pair against its slot distance'
                 + (f' ({len(labels)} pairs: {rule})' if rule else f' ({len(labels)} pairs)'),
                 fontsize=10)
    return _save(fig, Path(path))


def _leader_lag_m(t: np.ndarray, segments, speed_mps: float) -> np.ndarray:
    """Return the nominal path length the leader's pace ``segments`` leave behind by t (m)."""
    w = np.array([pace_at(segments, float(x)) for x in t])
    travelled = np.concatenate([[0.0], np.cumsum(w[:-1] * np.diff(t))]) + (t[0] if t.size else 0)
    return (t - travelled) * speed_mps


def plot_along_path_lag(
    t: np.ndarray,
    lag: cm.AlongPathLag,
    slot_err: np.ndarray,
    path: str | Path,
    speed_profile: Sequence[Any] = (),
    speed_mps: float | None = None,
) -> Path:
    """
    Draw the team's along-path lag behind the nominal timing, then the slot errors (PNG).

    Top: the team's ``lag.lag_m`` (m, > 0 behind, :func:`consensus_metrics.along_path_lag`),
    each vehicle's (lines for a few, a band for many) and, given
    the leader's pace ``speed_profile`` (SpeedSegment's) and the path speed (m/s), the lag
    the pace itself builds up (dashed), the segments shaded. Bottom: each vehicle's slot
    error against the nominal timing, ``slot_err`` (K, N) (m, log scale): the lag plus the
    formation error (a line a vehicle for a few, a band for many).
    """
    t = np.asarray(t, dtype=float)
    se = np.asarray(slot_err, dtype=float)
    n = se.shape[1]
    colours = VehicleColours(n)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(12, 7.5), sharex=True, layout='constrained')
    vl = np.asarray(lag.vehicle_lag_m, dtype=float)
    if n <= LEGEND_MAX_VEHICLES:
        for i in range(vl.shape[1]):
            ax0.plot(t, vl[:, i], color=colours(i + 1), lw=0.9, label=vehicle_name(i + 1))
    else:
        band(ax0, t, vl, colour='tab:green', what='vehicles', median=False)
    ax0.plot(t, lag.lag_m, color='k', lw=1.3, label='the team (median over the vehicles)')
    if speed_profile and speed_mps is not None and t.size:
        ax0.plot(t, _leader_lag_m(t, speed_profile, speed_mps), '--', color='tab:red', lw=1.1,
                 label="the leader's pace alone (nominal minus paced path)")
        for seg in speed_profile:
            ax0.axvspan(seg.from_s, seg.to_s, color='tab:orange', alpha=0.15, lw=0)
            ax0.text((seg.from_s + seg.to_s) / 2, 0.97, f'pace x{seg.scale:g}\n'
                     + ('announced' if seg.announced else 'unannounced'),
                     transform=ax0.get_xaxis_transform(), ha='center', va='top',
                     fontsize=8, clip_on=True)
    ax0.axhline(0.0, color='0.5', lw=0.6)
    ax0.set_ylabel('along-path lag (m, > 0 behind)')
    ax0.grid(True, alpha=0.3)
    legend_outside(ax0)
    if n <= LEGEND_MAX_VEHICLES:
        for i in range(n):
            ax1.plot(t, np.maximum(se[:, i], 1e-6), color=colours(i + 1), lw=1.1,
                     label=vehicle_name(i + 1))
    else:
        band(ax1, t, se, what='vehicles', floor=1e-6)
        ax1.plot(t, np.maximum(se.max(axis=1), 1e-6), color='k', lw=0.9,
                 label='worst vehicle at each sample')
    ax1.set_yscale('log')
    ax1.set_ylabel('slot error vs nominal timing (m)')
    ax1.set_xlabel('t (s)')
    ax1.set_xlim(t[0] if t.size else 0.0, t[-1] if t.size else 1.0)
    ax1.grid(True, which='both', alpha=0.3)
    legend_outside(ax1)
    fig.suptitle("The team's along-path lag behind the nominal timing (not the formation: "
                 'see formation_errors.png)\nbottom: |p_i - slot_i(t)| with the slots at the '
                 'nominal time = lag + formation error', fontsize=10)
    return _save(fig, Path(path))


def plot_separation(t: np.ndarray, sep: cm.Separation, path: str | Path,
                    safety_distance_m: float | None = None, floor_m: float = 1.0,
                    title: str = '') -> Path:
    """
    Draw the distances between vehicles against ``t`` (K,) (s) (PNG).

    ``sep`` from :func:`consensus_metrics.separation`. A few vehicles: each one's distance to
    its nearest other vehicle, a legend. Many: the band of those nearest-neighbour distances
    over the vehicles (min to max, median) and the smallest distance over all pairs, which is
    the band's lower edge. Both mark the floor ``floor_m``, the safety distance and the pair
    of the smallest margin against min(floor_m, initial distance).
    """
    t = np.asarray(t, dtype=float)
    d = sep.closest_m
    n = d.shape[1]
    colours = VehicleColours(n)
    fig, ax = plt.subplots(figsize=(12, 4.8), layout='constrained')
    if n <= LEGEND_MAX_VEHICLES:
        for i in range(n):
            ax.plot(t, d[:, i], color=colours(i + 1), lw=0.9,
                    label=f'{vehicle_name(i + 1)} to its nearest')
    else:
        band(ax, t, d, what='vehicles (nearest neighbour)')
        ax.plot(t, np.min(d, axis=1), color='k', lw=1.0,
                label='the closest pair of the team (min over all pairs)')
    ax.axhline(floor_m, color='r', ls='--', lw=0.9, label=f'floor min({floor_m:g} m, initial)')
    if safety_distance_m is not None:
        ax.axhline(safety_distance_m, color='k', ls=':', lw=0.9,
                   label=f'safety distance {safety_distance_m:g} m')
    i, j = sep.pair
    ax.plot(t[sep.index], d[sep.index, i - 1], 'kx', ms=8,
            label=f'smallest margin {sep.margin_m:+.3f} m (pair {i}-{j}, '
                  f't = {t[sep.index]:.2f} s)')
    if n <= LEGEND_MAX_VEHICLES:
        top = float(np.nanpercentile(d, 99)) if d.size else 1.0
    else:  # a vehicle left far behind would squash the closest pairs: the median decides
        top = 1.3 * float(np.nanpercentile(np.nanmedian(d, axis=1), 99)) if d.size else 1.0
    ax.set_ylim(0.0, max(top, floor_m, safety_distance_m or 0.0) * 1.15)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel('t (s)')
    ax.set_ylabel('distance to the nearest vehicle (m)')
    ax.grid(True, alpha=0.3)
    legend_outside(ax, fontsize=8)
    ax.set_title((title or 'Separation on the true positions')
                 + f'; closest over the run {sep.min_distance_m:.3f} m', fontsize=10)
    return _save(fig, Path(path))
