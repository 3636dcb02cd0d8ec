"""The bench's report: the targets against what was measured, and the table."""

from __future__ import annotations

from uuv_bringup.bench.common import Section
from uuv_bringup.bench.pyspy import print_profile

START_UP_TARGET_S = 5.0
"""Launcher start to "mission started", whatever the mission's length (issue 13)."""
SOAK_GROWTH_TARGET = 0.05
"""Summed PSS over a 1 h lockstep mission: at most this growth (issue 13)."""
PSS_GROWTH_TARGET = 0.10
"""Summed PSS before the first sample, relative to the paper mission's (issue 13)."""
RT_LAG_TARGET_MS = 20.0
"""Real time, 30 vehicles: worst lag of the plant's sample clock behind the wall clock."""
RT_TREND_TARGET_MS_PER_MIN = 1.0
"""'No upward trend': the least-squares slope of the worst lag per 10 s window, at most this
(1 ms per minute would be 5 ms over the 5-minute run, a quarter of the lag allowed)."""
RT_RESPONSE_P99_TARGET_MS = 10.0
"""Real time, 30 vehicles: p99 of sample k published -> its acknowledgement received."""
TARGETS = {
    'rtf_3_vehicles': ('>=', 10.0),
    'rtf_30_vehicles': ('>=', 1.0),
    'rt30_worst_lag_ms': ('<=', RT_LAG_TARGET_MS),
    'rt30_lag_trend_ms_per_min': ('<=', RT_TREND_TARGET_MS_PER_MIN),
    'rt30_response_p99_ms': ('<=', RT_RESPONSE_P99_TARGET_MS),
    'rt30_acknowledged_share': ('>=', 0.99),
    'rt3_response_p99_ms': ('<=', 5.0),
    'rt10_response_p99_ms': ('<=', RT_RESPONSE_P99_TARGET_MS),
    'rt10_acknowledged_share': ('>=', 0.99),
    'rt10_late_share': ('<=', 0.001),
    'rt30_late_share': ('<=', 0.001),
    'batch_missions_per_min_one_core': ('>=', 1000.0),
    'peak_rss_3_vehicles_mb': ('<', 1024.0),
}


def targets(res: dict) -> dict:
    """Each target with the measured value and whether it is met (None if not measured)."""
    graph = {(r['vehicles'], r['compose']): r for r in res.get('graph', [])}
    vals: dict[str, dict] = {}

    def add(key: str, value, where: str) -> None:
        op, limit = TARGETS[key]
        met = None if value is None else {'>=': value >= limit, '<=': value <= limit,
                                          '<': value < limit}[op]
        vals[key] = {'target': f'{op} {limit:g}', 'value': value, 'met': met, 'where': where}

    for n, key in ((3, 'rtf_3_vehicles'), (30, 'rtf_30_vehicles')):
        for compose in (False, True):
            r = graph.get((n, compose))
            if r is not None:
                op, limit = TARGETS[key]
                v = r['real_time_factor']
                vals[f'{key}_{"composed" if compose else "default"}'] = {
                    'target': f'{op} {limit:g}',
                    'value': v,
                    'met': None if v is None else v >= limit,
                    'where': r['mode'],
                }
    rt30 = [r for r in res.get('real_time', []) if r['vehicles'] == 30 and 'error' not in r]
    if rt30:
        r = rt30[-1]
        where = f'--real-time x1, 30 vehicles, {r["mode"]}, {r["simulated_s"]:g} s'
        resp = r.get('response_ms') or {}
        add('rt30_worst_lag_ms', round(1e3 * r['worst_lag_s'], 2), where)
        trend = r.get('lag_trend_ms_per_min')
        add('rt30_lag_trend_ms_per_min', None if trend is None else round(trend, 3),
            where + ', slope of the worst lag per 10 s')
        add('rt30_response_p99_ms', resp.get('p99'), where + ', odometry published -> ack')
        add('rt30_acknowledged_share', r.get('acknowledged_share'),
            where + ', vehicle-samples a controller acknowledged (a late one skips)')
    _issue25_real_time(res.get('real_time', []), add, vals)
    b = res.get('batch', {})
    if 'batch' in res:
        add(
            'batch_missions_per_min_one_core',
            b.get('vehicle_missions_per_wall_min'),
            f'{b.get("vehicles")} vehicles x {b.get("mission_s")} s, per wall minute on one CPU',
        )
    lengths = [r for r in res.get('mission_length', []) if 'error' not in r]
    if lengths:
        base = lengths[0]['pss_mb']
        for r in lengths:
            key = f'start_up_{r["simulated_s"]:g}_s_mission'
            vals[key] = {'target': f'<= {START_UP_TARGET_S:g}', 'value': r['start_up_s'],
                         'met': r['start_up_s'] <= START_UP_TARGET_S,
                         'where': 'launcher start to "mission started", 3 vehicles'}
            growth = r['pss_mb'] / base - 1.0
            vals[f'pss_growth_{r["simulated_s"]:g}_s_mission'] = {
                'target': f'<= {PSS_GROWTH_TARGET:g}', 'value': round(growth, 4),
                'met': growth <= PSS_GROWTH_TARGET,
                'where': "summed PSS before the first sample / the paper mission's - 1"}
    soak = res.get('soak')
    if soak and 'growth' in soak:
        vals['soak_pss_growth'] = {
            'target': f'<= {SOAK_GROWTH_TARGET:g}', 'value': round(soak['growth'], 4),
            'met': soak['growth'] <= SOAK_GROWTH_TARGET,
            'where': f'{soak["simulated_s"]:g} s lockstep, 3 vehicles, first to last minute'}
    r3 = [r for r in res.get('graph', []) if r['vehicles'] == 3]
    if r3:
        add(
            'peak_rss_3_vehicles_mb',
            max(r['peak_rss_mb'] for r in r3),
            'max over the 3-vehicle graph runs',
        )
    return vals


def _issue25_real_time(rows: list[dict], add, vals: dict) -> None:
    """
    Issue 25's real-time Done-when, per run (x1, --measure-response, 5 minutes, recording on).

    10 vehicles and 30 composed: at most 0.1 % of samples late, response p99 <= 10 ms, >= 99 %
    of vehicle-samples acknowledged, worst lag reported; 3 vehicles: response p99 <= 5 ms.
    """
    for r in rows:
        n = r['vehicles']
        if 'error' in r or n not in (3, 10, 30):
            continue
        how = r['mode'] + (' (composed)' if r['mode'] == 'default' and r.get('composed') else '')
        where = f'--real-time x1, {n} vehicles, {how}, {r["simulated_s"]:g} s'
        resp = r.get('response_ms') or {}
        if n == 3:
            add('rt3_response_p99_ms', resp.get('p99'), where + ', odometry published -> ack')
            continue
        if n == 10:
            add('rt10_response_p99_ms', resp.get('p99'), where + ', odometry published -> ack')
            add('rt10_acknowledged_share', r.get('acknowledged_share'),
                where + ', vehicle-samples acknowledged')
        late = r.get('late_share')
        add(f'rt{n}_late_share', late, where + ', samples more than one period late / samples')
        lag = r.get('worst_lag_s')
        vals[f'rt{n}_worst_lag_ms'] = vals.get(f'rt{n}_worst_lag_ms') or {
            'target': 'reported', 'value': None if lag is None else round(1e3 * lag, 2),
            'met': None, 'where': where}


def print_table(res: dict, sections: tuple[Section, ...]) -> None:
    """Print the machine, each section measured (in the order of ``sections``), the targets."""
    m = res['machine']
    print(
        f'bench {m["date"]}  {m["cpu"]}, {m["cores"]} cores, Python {m["python"]}, '
        f'rclpy {m["rclpy"]}, '
        f'numpy {m["numpy"]} (SIMD {"/".join(m["numpy_simd"]["dispatched"]) or "-"}), '
        f'{m["libc"]}, {m["rmw"]}'
    )
    print(
        f'load average at start {m["loadavg_start"]}, at end {m.get("loadavg_end")}'
        f'{"  (quick run)" if res["quick"] else ""}'
    )
    for section in sections:
        if section.key in res:
            section.show(res[section.key])
    if res['targets']:
        print('\nTargets (reported, not asserted)')
    for k, v in res['targets'].items():
        met = {True: 'met', False: 'MISSED', None: 'not measured'}[v['met']]
        if v['target'] == 'reported' and v['value'] is not None:
            met = ''

        val = '-' if v['value'] is None else f'{v["value"]:g}'
        print(f'   {k:<38} {v["target"]:>9}  measured {val:>8}  {met:<8} ({v["where"]})')
    if res['quick'] and res['targets']:
        print('   (quick run: smaller graphs and batch than the targets are defined for)')
    if 'profile' in res:
        print_profile(res['profile'])
