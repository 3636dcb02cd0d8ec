"""
Figures of analysed bags (PNG, matplotlib Agg backend, no display and no ROS needed).

Per bag: trajectories, states, velocities, triggers, wrench and, for a consensus bag, the
network's topology, broadcast timeline and formation errors; across bags: position errors
and trajectories overlaid. What each shows: docs/analysis.md.
"""

from __future__ import annotations

import math
from pathlib import Path
import re
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from uuv_bringup.analysis import consensus_metrics as cm  # noqa: E402
from uuv_bringup.analysis.bag_analysis import BagAnalysis, DEFAULT_TOLERANCE_M  # noqa: E402
from uuv_bringup.analysis.consensus_metrics import check_outcomes, OUTCOMES  # noqa: E402
from uuv_msgs_py.comms import CommSpec  # noqa: E402
from uuv_msgs_py.names import vehicle_name  # noqa: E402
from uuv_msgs_py.vehicle import VehicleParams  # noqa: E402

__all__ = [
    'make_figures',
    'plot_trajectories',
    'plot_states',
    'plot_velocities',
    'plot_triggers',
    'plot_wrench',
    'plot_position_errors',
    'plot_trajectories_overlay',
    'plot_topology',
    'plot_broadcast_timeline',
    'plot_formation_errors',
    'plot_separation',
    'bag_title',
    'bag_legend',
]

_DPI = 110
_LINESTYLES = ('-', '--', '-.', ':')


def _color(i: int):
    return plt.get_cmap('tab10')(i % 10)


def bag_title(a: BagAnalysis) -> str:
    """One-line description of a bag: label, scenario, delta, mass scale, trigger mode."""
    f = a.metrics['fleet']
    parts = [a.label]
    if f['scenario'] is not None:
        parts.append(
            f'{f["scenario"]}: delta={f["disturbance_delta"]:g}, mass x{f["mass_scale"]:g}, '
            f'{f["trigger"]}-triggered, L={f["L"]:g}'
        )
    if f['partial']:
        parts.append('PARTIAL')
    return ' | '.join(parts)


def bag_legend(a: BagAnalysis) -> str:
    """Short legend name of a bag: label and what distinguishes runs (delta, mass scale)."""
    f = a.metrics['fleet']
    extra = []
    if f['disturbance_delta'] is not None:
        extra.append(f'delta={f["disturbance_delta"]:g}, mass x{f["mass_scale"]:g}')
    if f['partial']:
        extra.append('partial')
    return f'{a.label} ({", ".join(extra)})' if extra else a.label


def _overlay_title(title: str, analyses: Sequence[BagAnalysis]) -> str:
    if len(analyses) == 1:
        return f'{title}\n{bag_title(analyses[0])}'
    scen = sorted({a.metrics['fleet']['scenario'] or '?' for a in analyses})
    return f'{title}, {len(analyses)} bags overlaid (scenario {", ".join(scen)})'


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def _reference_xy(a: BagAnalysis | Sequence[BagAnalysis]) -> np.ndarray | None:
    """
    Return reference path positions (m) over the span of the samples.

    The span is the longest bag's, given several.
    """
    if not isinstance(a, BagAnalysis):
        with_ref = [b for b in a if b.reference is not None]
        if not with_ref:
            return None
        a = max(with_ref, key=lambda b: max(float(v.t[-1]) for v in b.vehicles.values()))
    if a.reference is None:
        return None
    t_end = max(float(v.t[-1]) for v in a.vehicles.values())
    t = np.linspace(0.0, t_end, max(2, int(t_end / 0.05) + 1))
    return a.reference.evaluate(t)[0][:, :2]


def plot_trajectories(a: BagAnalysis, path: Path) -> Path:
    """Planar trajectories with start/end markers, reference path and desired paths (dashed)."""
    fig, ax = plt.subplots(figsize=(8, 7))
    ref = _reference_xy(a)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], color='0.6', lw=2.5, alpha=0.6, label='reference path eta_d')
    for i, v in enumerate(a.vehicles.values()):
        c = _color(i)
        if v.eta_d is not None:
            ax.plot(v.eta_d[:, 0], v.eta_d[:, 1], '--', color=c, lw=1, label=f'{v.name} desired')
        ax.plot(v.eta[:, 0], v.eta[:, 1], '-', color=c, lw=1.5, label=f'{v.name}')
        ax.plot(v.eta[0, 0], v.eta[0, 1], 'o', color=c, ms=7)
        ax.plot(v.eta[-1, 0], v.eta[-1, 1], '*', color=c, ms=12)
    ax.plot([], [], 'ko', ls='none', label='start')
    ax.plot([], [], 'k*', ls='none', ms=10, label='end')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_title(f'Planar trajectories\n{bag_title(a)}', fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc='best')
    fig.tight_layout()
    return _save(fig, path)


def _time_panels(
    a: BagAnalysis, path: Path, title: str, rows: Sequence[tuple[str, callable, callable | None]]
) -> Path:
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 2.6 * len(rows)), sharex=True)
    for ax, (ylabel, actual, desired) in zip(axes, rows):
        for i, v in enumerate(a.vehicles.values()):
            c = _color(i)
            ax.plot(v.t, actual(v), color=c, lw=1.3, label=v.name)
            if desired is not None and v.eta_d is not None:
                ax.plot(v.t, desired(v), '--', color=c, lw=1, label=f'{v.name} desired')
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2, loc='best')
    axes[-1].set_xlabel('t (s)')
    fig.suptitle(f'{title}\n{bag_title(a)}', fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _yaw_on_desired_branch(v) -> np.ndarray:
    if v.eta_d is None:
        return np.unwrap(v.eta[:, 2])
    return v.eta_d[:, 2] + v.yaw_error


def plot_states(a: BagAnalysis, path: Path) -> Path:
    """x, y, psi against time; desired dashed."""
    return _time_panels(
        a,
        path,
        'Pose eta = [x, y, psi]',
        [
            ('x (m)', lambda v: v.eta[:, 0], lambda v: v.eta_d[:, 0]),
            ('y (m)', lambda v: v.eta[:, 1], lambda v: v.eta_d[:, 1]),
            ('psi (rad)', _yaw_on_desired_branch, lambda v: v.eta_d[:, 2]),
        ],
    )


def plot_velocities(a: BagAnalysis, path: Path) -> Path:
    """Body velocities u, v, r against time."""
    return _time_panels(
        a,
        path,
        'Body velocities nu = [u, v, r]',
        [
            ('u surge (m/s)', lambda v: v.nu[:, 0], None),
            ('v sway (m/s)', lambda v: v.nu[:, 1], None),
            ('r yaw rate (rad/s)', lambda v: v.nu[:, 2], None),
        ],
    )


def plot_triggers(a: BagAnalysis, path: Path) -> Path:
    """Event raster per vehicle and inter-event times against time."""
    vs = list(a.vehicles.values())
    fig, (ax0, ax1) = plt.subplots(
        2, 1, figsize=(10, 6.5), sharex=True, gridspec_kw={'height_ratios': [1, 1.6]}
    )
    t_end = max(float(v.t[-1]) for v in vs)
    for i, v in enumerate(vs):
        c = _color(i)
        m = a.metrics['vehicles'][v.name]
        ax0.eventplot([v.event_t], lineoffsets=i, linelengths=0.8, colors=[c], linewidths=0.8)
        if v.event_t.size >= 2:
            ax1.plot(
                v.event_t[1:],
                np.diff(v.event_t_ns) * 1e-9,
                'o-',
                color=c,
                ms=3,
                lw=0.6,
                label=f'{v.name}: {m["events"]} events, ratio {m["update_ratio"]:.3f}',
            )
        else:
            ax1.plot([], [], 'o', color=c, label=f'{v.name}: {m["events"]} event(s)')
    for j, c in enumerate(a.parameter_changes):
        label = f't = {c["t_s"]:.2f} s: {c["node"]} {c["name"]} = {c["value"]}'
        for ax in (ax0, ax1):
            ax.axvline(c['t_s'], color='k', ls='--', lw=1.0, alpha=0.7,
                       label=label if ax is ax1 and j < 6 else None)
    ax0.set_yticks(range(len(vs)), [v.name for v in vs])
    ax0.set_ylim(-0.7, len(vs) - 0.3)
    ax0.set_ylabel('vehicle')
    ax0.set_title('trigger instants (wrench updates)', fontsize=9)
    ax0.grid(True, axis='x', alpha=0.3)
    ax1.set_yscale('log')
    ax1.set_ylabel('inter-event time (s)')
    ax1.set_xlabel('t (s)')
    ax1.set_xlim(-0.01 * t_end, 1.01 * t_end)
    ax1.grid(True, which='both', alpha=0.3)
    ax1.legend(fontsize=8, loc='best')
    fig.suptitle(f'Event-triggered updates\n{bag_title(a)}', fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_wrench(a: BagAnalysis, path: Path) -> Path:
    """
    Commanded X, Y, N as zero-order-hold steps (zero before the first event).

    With actuator limits.
    """
    limits = VehicleParams().tau_max
    saturate = a.scenario.saturate if a.scenario is not None else True
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    labels = ('X surge force (N)', 'Y sway force (N)', 'N yaw moment (N m)')
    for k, ax in enumerate(axes):
        for i, v in enumerate(a.vehicles.values()):
            t = np.concatenate([[v.t[0]], v.event_t, [v.t[-1]]])
            held = np.concatenate([[0.0], v.tau[:, k], v.tau[-1:, k] if v.tau.size else [0.0]])
            ax.step(t, held, where='post', color=_color(i), lw=1.1, label=v.name)
        if saturate:
            for s in (-1, 1):
                ax.axhline(
                    s * limits[k],
                    color='k',
                    ls=':',
                    lw=0.8,
                    label='actuator limit' if s == 1 else None,
                )
        ax.set_ylabel(labels[k])
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4, loc='best')
    axes[-1].set_xlabel('t (s)')
    fig.suptitle(
        f'Commanded wrench tau = [X, Y, N] (zero-order hold)\n{bag_title(a)}', fontsize=10
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_position_errors(
    analyses: Sequence[BagAnalysis], path: Path, tolerance: float = DEFAULT_TOLERANCE_M
) -> Path:
    """Planar position error |eta_e[0:2]| per vehicle (one panel each), every bag overlaid."""
    names = sorted({n for a in analyses for n in a.vehicles}, key=lambda n: int(n.split('_')[1]))
    fig, axes = plt.subplots(
        len(names), 1, figsize=(10, 2.6 * len(names) + 0.8), sharex=True, squeeze=False
    )
    for ax, name in zip(axes[:, 0], names):
        for b, a in enumerate(analyses):
            v = a.vehicles.get(name)
            if v is None or v.position_error is None:
                continue
            c = _color(b if len(analyses) > 1 else v.index - 1)
            ts = a.metrics['vehicles'][name]['settling_time_s']
            lab = bag_legend(a) if len(analyses) > 1 else name
            lab += f' (settled {ts:.2f} s)' if ts is not None else ' (not settled)'
            ax.plot(v.t, np.maximum(v.position_error, 1e-6), color=c, lw=1.2, label=lab)
            if ts is not None:
                ax.axvline(ts, color=c, ls=':', lw=0.8)
        ax.axhline(tolerance, color='k', ls='--', lw=0.8, label=f'tolerance {tolerance:g} m')
        ax.set_yscale('log')
        ax.set_ylabel(f'{name}\n|(x, y) - desired| (m)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8, loc='best')
    axes[-1, 0].set_xlabel('t (s)')
    fig.suptitle(_overlay_title('Planar position error', analyses), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_trajectories_overlay(analyses: Sequence[BagAnalysis], path: Path) -> Path:
    """
    Planar trajectories of every bag overlaid.

    Colour per bag (per vehicle with one bag), style per vehicle.
    """
    fig, ax = plt.subplots(figsize=(8, 7))
    ref = _reference_xy(analyses)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], color='0.6', lw=2.5, alpha=0.6, label='reference path')
    for b, a in enumerate(analyses):
        for v in a.vehicles.values():
            one = len(analyses) == 1
            c = _color(v.index - 1 if one else b)
            ls = '-' if one else _LINESTYLES[(v.index - 1) % len(_LINESTYLES)]
            ax.plot(
                v.eta[:, 0],
                v.eta[:, 1],
                ls,
                color=c,
                lw=1.3,
                label=v.name if one else f'{bag_legend(a)}: {v.name}',
            )
            ax.plot(v.eta[0, 0], v.eta[0, 1], 'o', color=c, ms=5)
            ax.plot(v.eta[-1, 0], v.eta[-1, 1], '*', color=c, ms=9)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_title(_overlay_title('Trajectories (o start, * end)', analyses), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc='best', ncol=1 if len(analyses) == 1 else 2)
    fig.tight_layout()
    return _save(fig, path)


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
                        'lw': 1.4, 'shrinkA': 14, 'shrinkB': 14, 'mutation_scale': 16,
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
                        'shrinkA': 16, 'shrinkB': 14, 'mutation_scale': 14},
        )
        mid = (ref + pos[i - 1]) / 2.0
        ax.text(mid[0], mid[1], f'b={b:g}', fontsize=8, color='tab:red', ha='center',
                va='center', bbox=_LABEL_BOX)
    for i in range(1, n + 1):
        pinned = i in comm.pinned
        ax.scatter(*pos[i - 1], s=520, color=_color(i - 1), zorder=3,
                   edgecolors='tab:red' if pinned else 'k', linewidths=3.0 if pinned else 1.0)
        ax.text(*pos[i - 1], str(i), ha='center', va='center', color='white',
                fontweight='bold', zorder=4)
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
    fig, ax = plt.subplots(figsize=(11, 1.0 + 0.8 * n))
    for i in range(1, n + 1):
        b = np.asarray(broadcasts.get(i, ()), dtype=float)
        b = b[(b >= lo) & (b <= hi)]
        ax.eventplot([b], lineoffsets=i + 0.12, linelengths=0.4, colors=[_color(i - 1)],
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
    ax.set_yticks(range(1, n + 1), [vehicle_name(i) for i in range(1, n + 1)])
    ax.set_ylim(n + 0.6, 0.4)
    if t_range is not None:
        ax.set_xlim(*t_range)
    ax.set_xlabel('t (s)')
    ax.grid(True, axis='x', alpha=0.3)
    ax.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.0, 1.0))
    ax.set_title('Broadcasts and what each receiver got', fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_formation_errors(
    t: np.ndarray,
    slot_err: np.ndarray,
    pair_err: np.ndarray,
    pair_labels: Sequence[str | tuple[int, int]],
    path: str | Path,
    tolerance: float | None = None,
) -> Path:
    """
    Draw the slot errors (K, N) and pair errors (K, P) (m) against ``t`` (K,) (s) (PNG).

    Log scale (floor 1e-6 m); ``pair_labels`` are strings or (i, j) pairs; ``tolerance`` (m)
    draws the settling tolerance on the slot errors.
    """
    t = np.asarray(t, dtype=float)
    slot_err = np.asarray(slot_err, dtype=float)
    pair_err = np.asarray(pair_err, dtype=float).reshape(t.size, -1)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for i in range(slot_err.shape[1]):
        ax0.plot(t, np.maximum(slot_err[:, i], 1e-6), color=_color(i), lw=1.2,
                 label=vehicle_name(i + 1))
    if tolerance is not None:
        ax0.axhline(tolerance, color='k', ls='--', lw=0.8, label=f'tolerance {tolerance:g} m')
    for k, lab in enumerate(pair_labels):
        text = lab if isinstance(lab, str) else f'{lab[0]}-{lab[1]}'
        ax1.plot(t, np.maximum(pair_err[:, k], 1e-6), color=_color(k), lw=1.2, label=text)
    for ax, ylabel in ((ax0, 'slot error (m)'), (ax1, 'pair error (m)')):
        ax.set_yscale('log')
        ax.set_ylabel(ylabel)
        ax.grid(True, which='both', alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc='best', ncol=2)
    ax1.set_xlabel('t (s)')
    fig.suptitle('Formation errors: |p_i - slot_i| and |(p_i - p_j) - desired(i, j)|',
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_separation(t: np.ndarray, sep: cm.Separation, path: str | Path,
                    safety_distance_m: float | None = None, floor_m: float = 1.0,
                    title: str = '') -> Path:
    """
    Draw each vehicle's distance to its nearest other vehicle against ``t`` (K,) (s) (PNG).

    ``sep`` from :func:`consensus_metrics.separation`; a colour map with a colour bar beyond
    ten vehicles (a legend for fewer); the floor ``floor_m``, the safety distance and the
    pair of the smallest margin are marked.
    """
    t = np.asarray(t, dtype=float)
    n = sep.closest_m.shape[1]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    cmap = plt.get_cmap('viridis')
    for i in range(n):
        c = _color(i) if n <= 10 else cmap(i / max(1, n - 1))
        ax.plot(t, sep.closest_m[:, i], color=c, lw=0.9, label=vehicle_name(i + 1))
    ax.axhline(floor_m, color='r', ls='--', lw=0.9, label=f'floor min({floor_m:g} m, initial)')
    if safety_distance_m is not None:
        ax.axhline(safety_distance_m, color='k', ls=':', lw=0.9,
                   label=f'safety distance {safety_distance_m:g} m')
    i, j = sep.pair
    ax.plot(t[sep.index], sep.closest_m[sep.index, i - 1], 'kx', ms=8,
            label=f'smallest margin {sep.margin_m:+.3f} m ({i}-{j})')
    top = float(np.nanpercentile(sep.closest_m, 99)) if sep.closest_m.size else 1.0
    ax.set_ylim(0.0, max(top, floor_m, safety_distance_m or 0.0) * 1.15)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel('t (s)')
    ax.set_ylabel('distance to the nearest vehicle (m)')
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if n > 10:  # the vehicles by colour bar, the marks by legend
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(1, n))
        fig.colorbar(sm, ax=ax, label='vehicle')
        handles, labels = handles[n:], labels[n:]
    if n <= 10:
        ax.legend(handles, labels, fontsize=7, loc='upper left', bbox_to_anchor=(1.0, 1.0))
    else:  # inside, below the floor, where no curve should be
        ax.legend(handles, labels, fontsize=7, loc='lower right')
    ax.set_title(title or 'Separation on the true positions', fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def _safe(label: str) -> str:
    return re.sub(r'[^A-Za-z0-9._-]+', '_', label).strip('_') or 'bag'


def _consensus_figures(a: BagAnalysis, out: Path, suffix: str) -> list[Path]:
    """Draw the network's figures: topology, broadcast/delivery timeline, formation errors."""
    c = a.consensus
    comm = a.scenario.communication
    n = comm.n_vehicles
    pairs = cm.consecutive_pairs(n)
    slot = cm.slot_error(c.t, c.eta, c.offsets, c.eta_d, comm.formation_frame)
    pair = cm.pair_errors(c.eta, c.offsets, pairs, c.eta_d, comm.formation_frame)
    return [
        plot_topology(comm, c.offsets, out / f'topology{suffix}.png'),
        plot_broadcast_timeline(c.broadcasts, c.outcomes, n,
                                out / f'broadcast_timeline{suffix}.png'),
        plot_formation_errors(c.t, slot, pair, [f'{i}-{j}' for i, j in pairs],
                              out / f'formation_errors{suffix}.png'),
    ]


def make_figures(
    analyses: Sequence[BagAnalysis], out_dir: str | Path, tolerance: float = DEFAULT_TOLERANCE_M
) -> list[Path]:
    """Write every figure into out_dir (created); returns the PNG paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    several = len(analyses) > 1
    per_bag = (
        ('trajectories', plot_trajectories),
        ('states', plot_states),
        ('velocities', plot_velocities),
        ('triggers', plot_triggers),
        ('wrench', plot_wrench),
    )
    for a in analyses:
        suffix = f'_{_safe(a.label)}' if several else ''
        for stem, fn in per_bag:
            files.append(fn(a, out / f'{stem}{suffix}.png'))
        if a.consensus is not None:
            files += _consensus_figures(a, out, suffix)
    files.append(plot_position_errors(analyses, out / 'position_errors.png', tolerance))
    files.append(plot_trajectories_overlay(analyses, out / 'trajectories_overlay.png'))
    return files
