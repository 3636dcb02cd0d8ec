"""
Figures of analysed bags (PNG, matplotlib Agg backend, no display and no ROS needed).

Per bag: trajectories, states, velocities, triggers, wrench and, for a consensus bag, the
network's figures (:mod:`.figures_network`: topology, broadcast timeline, formation error,
along-path lag, separation); across bags: position errors and trajectories overlaid. A few
vehicles are named in a legend, many by a colour bar (:mod:`.figures_style`). What each
shows: docs/analysis.md.
"""

from __future__ import annotations

from pathlib import Path
import re
from typing import Sequence

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from uuv_bringup.analysis import consensus_metrics as cm  # noqa: E402
from uuv_bringup.analysis.bag_analysis import BagAnalysis, DEFAULT_TOLERANCE_M  # noqa: E402
from uuv_bringup.analysis.figures_network import (  # noqa: E402
    plot_along_path_lag,
    plot_broadcast_timeline,
    plot_formation_errors,
    plot_separation,
    plot_topology,
)
from uuv_bringup.analysis.figures_style import (  # noqa: E402
    data_limits,
    legend_outside,
    save as _save,
    VehicleColours,
    with_vehicle_legend,
)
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
    'plot_along_path_lag',
    'plot_separation',
    'bag_title',
    'bag_legend',
]

_LINESTYLES = ('-', '--', '-.', ':')


def _colours(a: BagAnalysis) -> VehicleColours:
    """Return the bag's vehicle colours, over its highest vehicle index."""
    return VehicleColours(max((v.index for v in a.vehicles.values()), default=1))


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


_LEGEND_W_IN = 2.3
"""Width (in) of the column beside a planar plot for its legend and colour bar."""


def _planar_axes(xy: Sequence[np.ndarray], width: float = 8.0):
    """
    Return (fig, ax, cax): axes of the data's shape, limits fitted to ``xy``, a side column.

    The axes box is sized in inches to the limits' aspect ratio (equal scales on x and y),
    the longer side 9 in (wide data: ``width``), so the data fill it; ``cax`` is an axes for
    a colour bar in the lower part of the column on the right, the legend goes above it.
    """
    x0, x1, y0, y1 = data_limits(xy)
    ratio = (y1 - y0) / (x1 - x0)  # height / width
    if ratio > 1.0:  # tall: fix the height, the width follows
        w_in, h_in = 9.0 / ratio, 9.0
    else:
        w_in, h_in = width, width * ratio
    left, bottom, top = 0.9, 0.6, 0.75
    w_in, h_in = max(w_in, 0.5), max(h_in, 0.5)
    fw, fh = left + w_in + 0.2 + _LEGEND_W_IN + 0.9, bottom + max(h_in, 2.5) + top
    fig = plt.figure(figsize=(fw, fh))
    ax = fig.add_axes([left / fw, bottom / fh, w_in / fw, h_in / fh])
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect('equal', adjustable='box')
    cb_h = min(0.55 * max(h_in, 2.5), 5.0)
    cax = fig.add_axes([(left + w_in + 0.45) / fw, bottom / fh, 0.22 / fw, cb_h / fh],
                       label='<colorbar>')  # matplotlib's own label for a colour bar's axes
    return fig, ax, cax


def _planar_legend(fig, ax, cax, colours: VehicleColours) -> None:
    """Put the legend beside ``ax``, the vehicles' colour bar in ``cax`` (removed for a few)."""
    if colours.many:
        colours.colour_bar(fig, ax, cax=cax)
    else:
        cax.remove()
    legend_outside(ax)


def plot_trajectories(a: BagAnalysis, path: Path) -> Path:
    """Planar trajectories with start/end markers, reference path and desired paths (dashed)."""
    ref = _reference_xy(a)
    vs = list(a.vehicles.values())
    colours = _colours(a)
    xy = [v.eta[:, :2] for v in vs] + [v.eta_d[:, :2] for v in vs if v.eta_d is not None]
    if ref is not None:
        xy.append(ref)
    fig, ax, cax = _planar_axes(xy)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], color='0.6', lw=2.5, alpha=0.6, label='reference path eta_d')
    thin = 0.8 if colours.many else 1.0
    for v in vs:
        c = colours(v.index)
        if v.eta_d is not None:
            ax.plot(v.eta_d[:, 0], v.eta_d[:, 1], '--', color=c, lw=thin, alpha=0.8)
        ax.plot(v.eta[:, 0], v.eta[:, 1], '-', color=c, lw=1.0 if colours.many else 1.5,
                label=colours.label(v.name))
        ax.plot(v.eta[0, 0], v.eta[0, 1], 'o', color=c, ms=4 if colours.many else 7)
        ax.plot(v.eta[-1, 0], v.eta[-1, 1], '*', color=c, ms=7 if colours.many else 12)
    if any(v.eta_d is not None for v in vs):
        ax.plot([], [], 'k--', lw=1, label='desired (its slot)')
    ax.plot([], [], 'ko', ls='none', label='start')
    ax.plot([], [], 'k*', ls='none', ms=10, label='end')
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_title(f'Planar trajectories\n{bag_title(a)}', fontsize=10)
    ax.grid(True, alpha=0.3)
    _planar_legend(fig, ax, cax, colours)
    return _save(fig, path)


def _time_panels(
    a: BagAnalysis, path: Path, title: str, rows: Sequence[tuple[str, callable, callable | None]]
) -> Path:
    colours = _colours(a)
    fig, axes = plt.subplots(len(rows), 1, figsize=(12, 2.6 * len(rows) + 0.8), sharex=True,
                             layout='constrained')
    desired_drawn = False
    t_end = max(float(v.t[-1]) for v in a.vehicles.values())
    for ax, (ylabel, actual, desired) in zip(axes, rows):
        for v in a.vehicles.values():
            c = colours(v.index)
            ax.plot(v.t, actual(v), color=c, lw=1.0 if colours.many else 1.3,
                    label=colours.label(v.name) if ax is axes[0] else None)
            if desired is not None and v.eta_d is not None:
                ax.plot(v.t, desired(v), '--', color=c, lw=0.9, alpha=0.8)
                desired_drawn = True
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].set_xlim(0.0, t_end)
    if desired_drawn:
        axes[0].plot([], [], 'k-', lw=1.3, label='measured')
        axes[0].plot([], [], 'k--', lw=0.9, label='desired')
    axes[-1].set_xlabel('t (s)')
    fig.suptitle(f'{title}\n{bag_title(a)}', fontsize=10)
    with_vehicle_legend(fig, axes, colours)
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


def _event_counts(a: BagAnalysis) -> str:
    """Return one line: the fewest, median and most events over the vehicles, and who."""
    m = {name: a.metrics['vehicles'][name]['events'] for name in a.vehicles}
    lo, hi = min(m, key=m.get), max(m, key=m.get)
    med = int(np.median(list(m.values())))
    return f'events per vehicle: fewest {m[lo]} ({lo}), median {med}, most {m[hi]} ({hi})'


def plot_triggers(a: BagAnalysis, path: Path) -> Path:
    """Event raster per vehicle and inter-event times against time."""
    vs = list(a.vehicles.values())
    colours = _colours(a)
    raster_h = max(1.6, 0.16 * len(vs))
    fig, (ax0, ax1) = plt.subplots(
        2, 1, figsize=(12, raster_h + 4.6), sharex=True, layout='constrained',
        gridspec_kw={'height_ratios': [raster_h, 3.6]}
    )
    t_end = max(float(v.t[-1]) for v in vs)
    for row, v in enumerate(vs):
        c = colours(v.index)
        m = a.metrics['vehicles'][v.name]
        ax0.eventplot([v.event_t], lineoffsets=row, linelengths=0.8, colors=[c],
                      linewidths=0.6 if colours.many else 0.8)
        label = colours.label(f'{v.name}: {m["events"]} events, ratio {m["update_ratio"]:.3f}')
        if v.event_t.size >= 2:
            style = {'ms': 2, 'ls': 'none'} if colours.many else {'ms': 3, 'lw': 0.6, 'ls': '-'}
            ax1.plot(v.event_t[1:], np.diff(v.event_t_ns) * 1e-9, marker='o', color=c,
                     label=label, **style)
        elif label is not None:
            ax1.plot([], [], 'o', color=c, label=f'{v.name}: {m["events"]} event(s)')
    for j, c in enumerate(a.parameter_changes):
        label = f't = {c["t_s"]:.2f} s: {c["node"]} {c["name"]} = {c["value"]}'
        for ax in (ax0, ax1):
            ax.axvline(c['t_s'], color='k', ls='--', lw=1.0, alpha=0.7,
                       label=label if ax is ax1 and j < 6 else None)
    step = max(1, int(np.ceil(len(vs) / 15)))
    rows = list(range(0, len(vs), step))
    ax0.set_yticks(rows, [vs[r].name for r in rows], fontsize=8 if len(vs) <= 15 else 7)
    ax0.set_ylim(-0.7, len(vs) - 0.3)
    ax0.set_ylabel('vehicle')
    ax0.set_title('trigger instants (wrench updates)'
                  + (f'; {_event_counts(a)}' if colours.many else ''), fontsize=9)
    ax0.grid(True, axis='x', alpha=0.3)
    ax1.set_yscale('log')
    ax1.set_ylabel('inter-event time (s)')
    ax1.set_xlabel('t (s)')
    ax1.set_xlim(-0.01 * t_end, 1.01 * t_end)
    ax1.grid(True, which='both', alpha=0.3)
    fig.suptitle(f'Event-triggered updates\n{bag_title(a)}', fontsize=10)
    with_vehicle_legend(fig, [ax0, ax1], colours, legend_ax=ax1)
    return _save(fig, path)


def plot_wrench(a: BagAnalysis, path: Path) -> Path:
    """
    Commanded X, Y, N as zero-order-hold steps (zero before the first event).

    With actuator limits.
    """
    limits = VehicleParams().tau_max
    saturate = a.scenario.saturate if a.scenario is not None else True
    colours = _colours(a)
    fig, axes = plt.subplots(3, 1, figsize=(12, 8.3), sharex=True, layout='constrained')
    labels = ('X surge force (N)', 'Y sway force (N)', 'N yaw moment (N m)')
    t_end = max(float(v.t[-1]) for v in a.vehicles.values())
    for k, ax in enumerate(axes):
        for v in a.vehicles.values():
            t = np.concatenate([[v.t[0]], v.event_t, [v.t[-1]]])
            held = np.concatenate([[0.0], v.tau[:, k], v.tau[-1:, k] if v.tau.size else [0.0]])
            ax.step(t, held, where='post', color=colours(v.index),
                    lw=0.9 if colours.many else 1.1,
                    label=colours.label(v.name) if k == 0 else None)
        if saturate:
            for s in (-1, 1):
                ax.axhline(s * limits[k], color='k', ls=':', lw=0.8,
                           label='actuator limit' if s == 1 and k == 0 else None)
        ax.set_ylabel(labels[k])
        ax.grid(True, alpha=0.3)
    axes[0].set_xlim(0.0, t_end)
    axes[-1].set_xlabel('t (s)')
    fig.suptitle(
        f'Commanded wrench tau = [X, Y, N] (zero-order hold)\n{bag_title(a)}', fontsize=10
    )
    with_vehicle_legend(fig, axes, colours)
    return _save(fig, path)


def _error_panel(ax, a: BagAnalysis, name: str, colour, label: str) -> None:
    """Draw vehicle ``name``'s planar position error in ``a`` on ``ax`` (settling dotted)."""
    v = a.vehicles.get(name)
    if v is None or v.position_error is None:
        return
    ts = a.metrics['vehicles'][name]['settling_time_s']
    if label:
        label += f' (settled {ts:.2f} s)' if ts is not None else ' (not settled)'
    ax.plot(v.t, np.maximum(v.position_error, 1e-6), color=colour, lw=1.0,
            label=label or None)
    if ts is not None and label:
        ax.axvline(ts, color=colour, ls=':', lw=0.8)


def _position_errors_many(analyses: Sequence[BagAnalysis], tolerance: float):
    """One panel per bag, every vehicle in it by the colour map (many vehicles)."""
    fig, axes = plt.subplots(len(analyses), 1, figsize=(12, 3.4 * len(analyses) + 1.0),
                             sharex=True, squeeze=False, layout='constrained')
    for ax, a in zip(axes[:, 0], analyses):
        colours = _colours(a)
        for name, v in a.vehicles.items():
            _error_panel(ax, a, name, colours(v.index), '')
        late = [n for n, m in a.metrics['vehicles'].items() if m['settling_time_s'] is None]
        ts = a.metrics['fleet']['settling_time_s']
        if ts is not None:
            ax.axvline(ts, color='k', ls=':', lw=1.0, label=f'the last settles at {ts:.2f} s')
        ax.axhline(tolerance, color='k', ls='--', lw=0.8, label=f'tolerance {tolerance:g} m')
        ax.set_yscale('log')
        ax.set_ylabel('|(x, y) - desired| (m)')
        shown = ', '.join(late[:6]) + (f' and {len(late) - 6} more' if len(late) > 6 else '')
        ax.set_title(f'{bag_legend(a)}: {len(a.vehicles)} vehicles'
                     + (f'; not settled: {shown}' if late else '; all settled'), fontsize=9)
        ax.grid(True, which='both', alpha=0.3)
        colours.colour_bar(fig, ax)
        legend_outside(ax, fontsize=7)
    return fig, axes


def plot_position_errors(
    analyses: Sequence[BagAnalysis], path: Path, tolerance: float = DEFAULT_TOLERANCE_M
) -> Path:
    """
    Planar position error |eta_e[0:2]| against time, every bag overlaid.

    One panel per vehicle for a few vehicles; beyond :data:`figures_style.LEGEND_MAX_VEHICLES`
    one panel per bag with its vehicles by a colour map.
    """
    names = sorted({n for a in analyses for n in a.vehicles}, key=lambda n: int(n.split('_')[1]))
    if any(_colours(a).many for a in analyses):
        fig, axes = _position_errors_many(analyses, tolerance)
    else:
        fig, axes = plt.subplots(len(names), 1, figsize=(12, 2.6 * len(names) + 0.8),
                                 sharex=True, squeeze=False, layout='constrained')
        for ax, name in zip(axes[:, 0], names):
            for b, a in enumerate(analyses):
                v = a.vehicles.get(name)
                if v is None:
                    continue
                c = _colours(a)(v.index) if len(analyses) == 1 else plt.get_cmap('tab10')(b % 10)
                _error_panel(ax, a, name, c, bag_legend(a) if len(analyses) > 1 else name)
            ax.axhline(tolerance, color='k', ls='--', lw=0.8, label=f'tolerance {tolerance:g} m')
            ax.set_yscale('log')
            ax.set_ylabel(f'{name}\n|(x, y) - desired| (m)')
            ax.grid(True, which='both', alpha=0.3)
            legend_outside(ax)
    axes[-1, 0].set_xlabel('t (s)')
    fig.suptitle(_overlay_title('Planar position error', analyses), fontsize=10)
    return _save(fig, path)


def plot_trajectories_overlay(analyses: Sequence[BagAnalysis], path: Path) -> Path:
    """
    Planar trajectories of every bag overlaid.

    One bag: a colour per vehicle (a colour map for many). Several: a colour per bag, a line
    style per vehicle while every bag has at most four, one legend entry per bag.
    """
    ref = _reference_xy(analyses)
    one = len(analyses) == 1
    xy = [v.eta[:, :2] for a in analyses for v in a.vehicles.values()]
    if ref is not None:
        xy.append(ref)
    fig, ax, cax = _planar_axes(xy)
    if ref is not None:
        ax.plot(ref[:, 0], ref[:, 1], color='0.6', lw=2.5, alpha=0.6, label='reference path')
    styled = not one and max(len(a.vehicles) for a in analyses) <= len(_LINESTYLES)
    colours = _colours(analyses[0]) if one else VehicleColours(1)
    for b, a in enumerate(analyses):
        for k, v in enumerate(a.vehicles.values()):
            c = colours(v.index) if one else plt.get_cmap('tab10')(b % 10)
            ls = _LINESTYLES[(v.index - 1) % len(_LINESTYLES)] if styled else '-'
            label = colours.label(v.name) if one else (bag_legend(a) if k == 0 else None)
            ax.plot(v.eta[:, 0], v.eta[:, 1], ls, color=c, lw=1.0 if colours.many else 1.3,
                    label=label)
            ax.plot(v.eta[0, 0], v.eta[0, 1], 'o', color=c, ms=4 if colours.many else 5)
            ax.plot(v.eta[-1, 0], v.eta[-1, 1], '*', color=c, ms=7 if colours.many else 9)
    if styled:
        for i in range(1, max(len(a.vehicles) for a in analyses) + 1):
            ax.plot([], [], _LINESTYLES[(i - 1) % len(_LINESTYLES)], color='0.3',
                    label=f'uuv_{i} (line style)')
    ax.set_xlabel('x east (m)')
    ax.set_ylabel('y north (m)')
    ax.set_title(_overlay_title('Trajectories (o start, * end)', analyses), fontsize=10)
    ax.grid(True, alpha=0.3)
    _planar_legend(fig, ax, cax, colours if one else VehicleColours(1))
    return _save(fig, path)


def _safe(label: str) -> str:
    return re.sub(r'[^A-Za-z0-9._-]+', '_', label).strip('_') or 'bag'


def _consensus_figures(a: BagAnalysis, out: Path, suffix: str) -> list[Path]:
    """
    Draw the network's figures.

    Topology, broadcast/delivery timeline, the formation error (pair errors against the slot
    distances, what the consensus is for), the team's along-path lag behind the nominal
    timing and the separation.
    """
    c = a.consensus
    sc = a.scenario
    comm = sc.communication
    n = comm.n_vehicles
    lag = cm.along_path_lag(c.t, c.eta, c.offsets, a.reference, comm.formation_frame)
    pairs, pair = cm.formation_errors(c.t, c.eta, c.offsets, comm, c.eta_d, lag, a.reference)
    slot = cm.slot_error(c.t, c.eta, c.offsets, c.eta_d, comm.formation_frame)
    summary = c.summary
    files = [
        plot_topology(comm, c.offsets, out / f'topology{suffix}.png'),
        plot_broadcast_timeline(c.broadcasts, c.outcomes, n,
                                out / f'broadcast_timeline{suffix}.png',
                                t_range=(float(c.t[0]), float(c.t[-1])) if c.t.size else None),
        plot_formation_errors(c.t, pair, pairs, out / f'formation_errors{suffix}.png',
                              tolerance=summary['tolerance_m'], t_from=summary['t_from_s'],
                              rule=cm.formation_pairs_rule(comm)),
        plot_along_path_lag(c.t, lag, slot, out / f'along_path_lag{suffix}.png',
                            speed_profile=sc.speed_profile,
                            speed_mps=sc.path.speed_mps),
    ]
    if n >= 2:
        sf = sc.safety
        files.append(plot_separation(
            c.t, cm.separation(c.eta), out / f'separation{suffix}.png',
            sf.distance_m if sf is not None and sf.enabled else None,
            title=f'Separation on the recorded poses ({a.label})'))
    return files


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
