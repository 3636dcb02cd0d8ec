"""Section 6, ``real_time``: the graph in real time; the plant's lag and the response time."""

from __future__ import annotations

import json
from pathlib import Path
import re
import shutil
import subprocess

from uuv_bringup.bench.common import fleet_cmd, progress, Section
from uuv_bringup.bench.graph import mode_args
from uuv_bringup.bench.wakeups import totals, WakeSampler
from uuv_bringup.launch.plan import composed
from uuv_bringup.paths import REPO


_PROGRESS = re.compile(r'progress t=([0-9.]+) of ([0-9.]+) s')


def run_real_time(n: int, duration_s: float, workdir: Path, mode: str = 'default') -> dict:
    """
    One real-time mission (x1, recording on, ``mode`` default or compose, --measure-response).

    The plant's lag figures (worst, per 10 s window and its trend) and the controller
    response (sample published -> acknowledged; the acknowledgements this needs are one more
    message per vehicle and sample, so the run carries that load too).
    """
    out = workdir / f'real_time_{n}_{mode}'
    extra = ['--real-time', '--measure-response']
    cmd = fleet_cmd(n, duration_s, out, extra + mode_args(mode))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=REPO)
    wakes = WakeSampler(proc.pid)
    wakes.start()
    lines: list[str] = []
    for line in proc.stdout:  # the progress lines; the first sample starts the readings
        if 'progress' not in line:
            lines.append(line.rstrip())
        if 'mission started' in line:
            wakes.begin()
        done = _PROGRESS.search(line)
        if done and float(done.group(1)) >= float(done.group(2)):
            wakes.stop()
    proc.wait()
    wakes.stop()
    row = {
        'vehicles': n,
        'mode': mode,
        'composed': mode == 'compose' or (mode == 'default' and composed(n, None)),
        'simulated_s': duration_s,
        'exit_status': proc.returncode,
        'rate_factor': 1.0,
    }
    try:
        rep = json.loads((out / 'reports' / 'plant.json').read_text())
    except (OSError, ValueError):
        rep = {}
    row.update(
        {
            'worst_lag_s': rep.get('worst_lag_s'),
            'late_samples': rep.get('late_samples'),
            'samples': rep.get('samples'),
            'mission_wall_s': rep.get('mission_wall_s'),
            'lag_trend_ms_per_min': rep.get('lag_trend_ms_per_min'),
            'worst_lag_per_window_s': rep.get('worst_lag_per_window_s'),
            'response_ms': rep.get('controller_response_ms'),
            'acknowledged_share': None if not rep.get('samples') else round(
                rep.get('acknowledged_vehicle_samples', 0) / (rep['samples'] * n), 4),
            'gc_pauses': rep.get('gc_pauses'),
            'plant_niceness': rep.get('niceness'),
            'late_share': None if not rep.get('samples') or rep.get('late_samples') is None
            else round(rep['late_samples'] / rep['samples'], 6),
        }
    )
    # CPU, wake-ups and run-queue wait per sample: the samples per wall s of the mission.
    rate = (row['samples'] / row['mission_wall_s']) / 100.0 if row.get('mission_wall_s') else None
    row['wakeups_per_sample'] = wakes.per_sample(rate)
    if proc.returncode != 0 or row['worst_lag_s'] is None:
        row['error'] = ' | '.join([ln for ln in lines if ln.strip()][-3:])
    shutil.rmtree(out, ignore_errors=True)
    return row


def show(rows: list[dict]) -> None:
    """Print section 6."""
    print(
        '\n6. ROS graph in real time (run_fleet.py --real-time --measure-response, x1, '
        'recording on)'
    )
    print(
        f'{"N":>3} {"mode":>8} {"sim s":>6} {"wall s":>7} {"worst lag ms":>12} '
        f'{"trend ms/min":>12} {"late":>6} {"resp p50":>8} {"p99 ms":>7} {"max ms":>7} '
        f'{"acked":>6} {"late %":>7}'
    )
    fmt = lambda v, f: '-' if v is None else format(v, f)  # noqa: E731
    for r in rows:
        if 'error' in r:
            print(
                f'{r["vehicles"]:>3} {r.get("mode", "default"):>8} {r["simulated_s"]:>6g}  '
                f'error (status {r["exit_status"]}): {r["error"]}'
            )
            continue
        resp = r.get('response_ms') or {}
        print(
            f'{r["vehicles"]:>3} {r.get("mode", "default"):>8} {r["simulated_s"]:>6g} '
            f'{r["mission_wall_s"]:>7.1f} {1e3 * r["worst_lag_s"]:>12.1f} '
            f'{fmt(r.get("lag_trend_ms_per_min"), "12.2f")} {r["late_samples"]:>6d} '
            f'{fmt(resp.get("p50"), "8.2f")} {fmt(resp.get("p99"), "7.2f")} '
            f'{fmt(resp.get("max"), "7.2f")} {fmt(r.get("acknowledged_share"), "6.3f")} '
            f'{fmt(None if r.get("late_share") is None else 100 * r["late_share"], "7.3f")}'
        )
    for r in rows:
        line = _cost_line(r)
        if line:
            print(f'   {r["vehicles"]:>3} {r.get("mode", "default"):<8} {line}')
    nice = sorted({r['plant_niceness'] for r in rows if r.get('plant_niceness') is not None})
    print(f'   the plant at niceness {", ".join(map(str, nice)) or "-"} (launch.plan.'
          'REAL_TIME_NICE: -10, the controllers and the recorder -5; 0: not permitted or '
          'UUV_REAL_TIME_NICE=off)')
    print(
        '   lag = wall time a sample was published minus its due time (mission start + k dt);'
        ' late = more than one period (10 ms) late;\n'
        '   trend = least-squares slope of the worst lag per 10 s window; resp = sample k '
        'published -> its acknowledgement received (--measure-response);\n'
        '   acked = share of vehicle-samples acknowledged (a controller behind the wall clock '
        'skips to the newest sample); late % = late / samples;\n'
        '   per sample: every thread of the graph from the first sample to the last (/proc: CPU, '
        'time runnable but waiting for a core, wake-ups)'
    )


def _cost_line(r: dict) -> str:
    """CPU and run-queue wait per sample per node kind, and the plant's collector pauses."""
    w = r.get('wakeups_per_sample') or {}
    if not w:
        return ''
    t = totals(w)
    kinds = ', '.join(f'{k} {v["cpu_us"]:.0f}/{v["wait_us"]:.0f}'
                      for k, v in sorted(w.items(), key=lambda kv: -kv[1]['cpu_us'])
                      if v['cpu_us'] >= 1.0)
    gc = r.get('gc_pauses') or {}
    gc_txt = '' if not gc else (f'; plant gc {sum(gc["collections"])} collections, longest '
                                f'{max(gc["longest_ms"]):g} ms, sum {gc["total_ms"]:g} ms')
    return (f'per sample {t["cpu_us"]:.0f} us CPU ({t["cpu_us"] * 1e-4:.2f} cores), '
            f'{t["wait_us"]:.0f} us runnable waiting for a core, {t["wakeups"]:.0f} wake-ups; '
            f'CPU/wait us: {kinds}{gc_txt}')


def run(cfg: dict, work: Path) -> list[dict]:
    """Run every (vehicles, simulated s, mode) of ``cfg['runs']``."""
    rows = []
    for n, dur, mode in cfg['runs']:
        dur = cfg.get('seconds') or dur
        progress(f'real time N={n} {mode} {dur:g} s ...')
        rows.append(run_real_time(n, dur, work, mode))
    return rows


SECTION = Section(
    'real_time', 'the graph in real time: lag, late samples, response', run, show,
    # (vehicles, simulated s, mode): issue 25's Done-when, 5 minutes each (issue 13's 30
    # composed over 5 min among them); --rt-seconds S shortens them, --vehicles picks.
    full={'runs': [(3, 300.0, 'default'), (10, 300.0, 'default'), (30, 300.0, 'compose')]},
    quick={'runs': [(3, 2.0, 'default')]})
