"""Plain-text tables of the analysis: the bag report's and a consensus summary's."""

from __future__ import annotations

from typing import Any, Mapping

__all__ = ['fmt', 'report_table', 'consensus_table', 'coordination_lines']


def fmt(x, spec: str = '.3g') -> str:
    """Format a table cell: '-' for None, yes/no for bools, integers as they are."""
    if x is None:
        return '-'
    if isinstance(x, bool):
        return 'yes' if x else 'no'
    if isinstance(x, int):
        return str(x)
    return format(x, spec)


_COLUMNS = (
    ('vehicle', None, ''),
    ('samples', 'samples', 'd'),
    ('events', 'events', 'd'),
    ('ratio', 'update_ratio', '.4f'),
    ('dt_min', 'min_inter_event_s', '.3f'),
    ('dt_mean', 'mean_inter_event_s', '.3f'),
    ('dt_max', 'max_inter_event_s', '.3f'),
    ('settle_s', 'settling_time_s', '.2f'),
    ('rms_e_m', 'rms_position_error_m', '.4f'),
    ('rms_tr_m', 'rms_transient_position_error_m', '.4f'),
    ('rms_ss_m', 'rms_steady_position_error_m', '.6f'),
    ('psi_settle_s', 'heading_settling_time_s', '.2f'),
    ('v_settle_s', 'velocity_settling_time_s', '.2f'),
    ('max_e_m', 'max_position_error_m', '.4f'),
    ('final_e_m', 'final_position_error_m', '.4f'),
    ('rms_psi', 'rms_yaw_error_rad', '.4f'),
    ('effort', 'control_effort', '.4g'),
    ('maxF_N', 'max_force_n', '.1f'),
    ('maxN_Nm', 'max_torque_nm', '.1f'),
)


def report_table(result: dict) -> str:
    """Readable per-bag, per-vehicle table of a :func:`analysis.report` result."""
    lines = [
        f'settling tolerance {result["tolerance_m"]:g} m; dt = inter-event time (s), '
        f'e = planar position error after settling (m; tr: its first 2 s, ss: from settling '
        f'+ 10 s), psi = yaw error (rad), psi_settle / v_settle: heading below 0.05 rad / '
        f'velocity error below 0.05 m/s for good (s), effort = int |tau|^2 dt'
    ]
    for bag in result['bags']:
        f = bag['fleet']
        lines.append('')
        head = f'bag {f["bag"]}'
        if f['scenario'] is not None:
            head += (
                f'  scenario {f["scenario"]}, law {f.get("terms") or "fixed_time"}, '
                f'trigger {f["trigger"]} (L = {f["L"]:g}), '
                f'delta = {f["disturbance_delta"]:g}, mass x{f["mass_scale"]:g}'
            )
        lines.append(head)
        if f['partial']:
            for r in f['partial_reasons']:
                lines.append(f'  PARTIAL: {r}')
        for n in f['notes']:
            lines.append(f'  note: {n}')
        rows = [
            [name] + [fmt(m[key], spec) for _, key, spec in _COLUMNS[1:]]
            for name, m in bag['vehicles'].items()
        ]
        header = [c[0] for c in _COLUMNS]
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
        lines.append('  ' + '  '.join(h.rjust(w) for h, w in zip(header, widths)))
        for r in rows:
            lines.append('  ' + '  '.join(c.rjust(w) for c, w in zip(r, widths)))
        lines.append(
            f'  fleet: samples {f["samples"]}, events {f["wrench_messages"]}, update ratio '
            f'{fmt(f["update_ratio"], ".4f")}, settling {fmt(f["settling_time_s"], ".2f")} s, '
            f'formation error {fmt(f["formation_error_m"], ".4f")} m, fixed-time bound T_max '
            f'{fmt(f["fixed_time_bound_s"], ".2f")} s (L = 0; none for the linear baseline)'
        )
        if bag.get('consensus') is not None:
            lines.append('  consensus over the acoustic network:')
            lines += ['    ' + ln for ln in consensus_table(bag['consensus']).splitlines()]
        if bag.get('coordination') is not None:
            lines.append('  coordinated path following (content: path):')
            lines += ['    ' + ln for ln in coordination_lines(bag['coordination'])]
        for dim, st in (f.get('fixed_time') or {}).items():
            lines.append(
                f'  Theorem 2, {dim}: T_max {st["T_max_s"]:.2f} s (theta 0.5: '
                f'{st["T_max_theta_0.5_s"]:.2f} s), least upper bound '
                f'{st["least_upper_bound_s"]:.2f} s; practical: a ball of radius '
                f'{st["ball_radius_m"]:.2f} m ({st["ball_radius_theta_0.5_m"]:.2f} m within '
                f'T_max at theta 0.5) in (eta_e, e2), not convergence to 0'
            )
    return '\n'.join(lines)


_CONSENSUS_COLUMNS = (
    ('vehicle', None, ''),
    ('rms_form', 'rms_formation_error_m', '.3f'),
    ('max_form', 'max_formation_error_m', '.3f'),
    ('d_min_m', 'min_distance_m', '.2f'),
    ('settle_nom', 'settling_time_s', '.2f'),
    ('rms_e_nom', 'rms_slot_error_m', '.3f'),
    ('max_e_nom', 'max_slot_error_m', '.3f'),
    ('bc/s', 'broadcasts_per_s', '.3f'),
    ('B/s', 'bytes_per_s', '.1f'),
    ('fair', 'share_of_fair', '.3f'),
    ('frames', 'frames', 'd'),
    ('deliv', 'delivered', 'd'),
    ('lost', 'lost', 'd'),
    ('coll', 'collision', 'd'),
    ('hdx', 'half_duplex', 'd'),
    ('oor', 'out_of_range', 'd'),
    ('share', 'delivered_share', '.3f'),
    ('age_mean', 'age_at_delivery_mean_s', '.3f'),
    ('age_max', 'age_at_delivery_max_s', '.3f'),
    ('aoi_s', 'age_at_receiver_mean_s', '.3f'),
)


def _formation_line(f: Mapping[str, Any], t_from: float) -> str:
    """Return the fleet's formation error: what the consensus is for, read first."""
    worst = f.get('formation_worst_pair')
    at = '' if worst is None else f' (pair {worst} at {f["formation_worst_t_s"]:.2f} s)'
    return (f'formation error over {f.get("formation_pairs", "the pairs")} from '
            f'{t_from:g} s: worst pair RMS {fmt(f.get("rms_formation_error_m"), ".3f")} m, '
            f'max {fmt(f.get("max_formation_error_m"), ".3f")} m{at}; settled '
            f'{fmt(f.get("formation_settling_time_s"), ".2f")} s; min distance '
            f'{fmt(f["min_distance_m"], ".2f")} m')


def _lag_line(f: Mapping[str, Any], t_from: float) -> str:
    """Return the team's along-path lag behind the nominal timing (not the formation)."""
    return (f'along-path lag of the team behind the nominal timing (not the formation): '
            f'{fmt(f.get("along_path_lag_final_m"), ".3f")} m '
            f'({fmt(f.get("along_path_lag_final_s"), ".3f")} s) at the end, largest |lag| '
            f'from {t_from:g} s {fmt(f.get("along_path_lag_max_m"), ".3f")} m')


def consensus_table(summary: Mapping[str, Any]) -> str:
    """
    Return a fixed-width text table of a :func:`consensus_summary`, the fleet below.

    Read first: the formation error (pair errors against the slot distances); the slot
    errors against the nominal timing (``_nom``) come after and the team's along-path lag
    has its own line.
    """
    f = summary['fleet']
    t_from = summary['t_from_s']
    lines = [
        f'formation frame {summary["formation_frame"]}, channel {summary["channel"]}; '
        f'settling tolerance {summary["tolerance_m"]:g} m; form = worst error of the '
        f"vehicle's formation pairs, |(p_i - p_j) - desired(i, j)|, e_nom = slot error against "
        f'the nominal timing, both after t = {t_from:g} s (m); fair = share of capacity / N; '
        f'age = t_delivered - t_send, aoi = time-average age at the receiver (s)'
    ]
    rows = [
        [name] + [fmt(m.get(key), spec) for _, key, spec in _CONSENSUS_COLUMNS[1:]]
        for name, m in summary['vehicles'].items()
    ]
    header = [c[0] for c in _CONSENSUS_COLUMNS]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines.append('  '.join(h.rjust(w) for h, w in zip(header, widths)))
    for r in rows:
        lines.append('  '.join(c.rjust(w) for c, w in zip(r, widths)))
    lines.append('fleet: ' + _formation_line(f, t_from))
    lines.append('       ' + _lag_line(f, t_from))
    lines.append(
        f'       slots at the nominal timing (lag + formation): settling '
        f'{fmt(f["settling_time_s"], ".2f")} s; any pair max '
        f'{fmt(f["max_any_pair_error_m"], ".3f")} m'
    )
    lines.append(
        f'       channel: {fmt(f["broadcasts_per_s"], ".3f")} broadcasts/s '
        f'({fmt(f["share_of_team"], ".3f")} of the channel), delivered '
        f'{f["delivered"]}/{f["frames"]} ({fmt(f["delivered_share"], ".3f")})'
    )
    return '\n'.join(lines)


def coordination_lines(c: dict) -> list[str]:
    """Return the text lines of a path_metrics.coordination_summary."""
    ds = c['safety_distance_m']
    lines = [f'safety filter: {"off" if ds is None else f"on, distance {ds:g} m"}']
    s = c.get('separation')
    if s is not None:
        lines.append(f'separation (recorded poses): min distance {fmt(s["min_distance_m"], ".3f")}'
                     f' m; margin against min(1 m, initial) {fmt(s["margin_m"], ".3f")} m '
                     f'(pair {s["pair"]} at {s["t_s"]:.2f} s; >= 0: held)')
    if not c['vehicles']:
        lines.append('per vehicle: no controller reports beside the bag')
        return lines
    for name, v in c['vehicles'].items():
        causes = ', '.join(f'{k} {m}' for k, m in sorted(v['broadcast_causes'].items()))
        lines.append(f'{name}: safety acted {fmt(v["safety_acted_share"], ".3f")} of the '
                     f'samples; broadcasts: {causes or "none"}; '
                     f'gamma at the end {fmt(v["gamma_final"], ".3f")} s')
    f = c['fleet']
    causes = ', '.join(f'{k} {m}' for k, m in sorted(f['broadcast_causes'].items()))
    lines.append(f'fleet: safety acted {fmt(f["safety_acted_share"], ".3f")} of the samples '
                 f'(mean over vehicles); broadcasts: {causes or "none"}')
    return lines
