"""
Section 1, ``graph``: the full ROS graph in lockstep, recording on, in both modes, side by side.

The base commit's code (a git worktree, :mod:`uuv_bringup.bench.base_code`) and the new code
run interleaved (base, new, base, new, ...), ``reps`` times each; the table gives the median
real-time factor of each and their ratio, and the wake-ups per sample (:mod:`.wakeups`).
"""

from __future__ import annotations

import collections
import json
import os
from pathlib import Path
import re
import shutil
import statistics
import subprocess
import threading
import time

from uuv_bringup.bench import base_code
from uuv_bringup.bench.common import fleet_cmd, MemorySampler, progress, Section
from uuv_bringup.bench.pyspy import profile_graph
from uuv_bringup.bench.wakeups import totals, WakeSampler
from uuv_bringup.launch.plan import COMPOSE_FROM_VEHICLES, composed
from uuv_bringup.paths import REPO

_RTF = re.compile(r'progress t=([0-9.]+) of ([0-9.]+) s .*real-time factor ([0-9.naninf]+)')


def final_rtf(lines: list[str]) -> tuple[float, float] | None:
    """Return (simulated s, real-time factor) of the last progress line, None if there is none."""
    for line in reversed(lines):
        m = _RTF.search(line)
        if m:
            return float(m.group(1)), float(m.group(3))
    return None


def plant_rtf(reports: Path) -> float | None:
    """Return the plant report's real-time factor (simulated s / wall s from "ready") or None."""
    try:
        rtf = json.loads((reports / 'plant.json').read_text()).get('real_time_factor')
    except (OSError, ValueError):
        return None
    return float(rtf) if isinstance(rtf, (int, float)) and rtf > 0 else None


def stalls(reports: Path) -> dict:
    """
    Return the plant's longest waits: for an acknowledgement (ms) and for the recorder (s).

    A sample published -> acknowledged in more than a few ms on an idle core is a wait, not
    work (a lost message is sent again at Fast DDS's heartbeat, 3 s later).
    """
    try:
        plant = json.loads((reports / 'plant.json').read_text())
    except (OSError, ValueError):
        return {}
    resp, flow = plant.get('controller_response_ms') or {}, plant.get('recorder_flow') or {}
    return {'response_p99_ms': resp.get('p99'), 'response_max_ms': resp.get('max'),
            'recorder_waits': flow.get('waits'),
            'recorder_longest_wait_s': flow.get('longest_wait_s')}


def messages_per_sample(reports: Path) -> dict:
    """Messages published per sample by the plant (per topic kind) and the controllers, summed."""
    try:
        plant = json.loads((reports / 'plant.json').read_text())
        ctrls = [json.loads(f.read_text()) for f in sorted(reports.glob('*controller*.json'))]
    except (OSError, ValueError):
        return {}
    k = max(plant.get('samples') or 0, 1)
    out: dict = collections.Counter()
    for topic, count in plant.get('published', {}).items():
        out['plant ' + topic.rsplit('/', 1)[-1]] += count / k
    for c in ctrls:
        for topic, count in c.get('published', {}).items():
            out['controllers ' + topic.rsplit('/', 1)[-1]] += count / k
    out['controllers sync (acknowledgements)'] = plant.get('acknowledged_vehicle_samples', 0) / k
    return {key: round(v, 3) for key, v in sorted(out.items())}


MODES = ('default', 'compose', 'separate')
"""The launch modes a row runs: run_fleet.py's default (composed from
uuv_bringup.launch.plan.COMPOSE_FROM_VEHICLES vehicles on), ``--compose``, ``--separate``."""


def mode_args(mode: str, code: base_code.Code | None = None) -> list[str]:
    """run_fleet.py's options of ``mode``; the base code (before --separate) separates anyway."""
    if mode == 'separate' and code is not None and code.label == 'base':
        return []
    return {'default': [], 'compose': ['--compose'], 'separate': ['--separate']}[mode]


def mode_label(n: int, mode: str) -> str:
    """Return what the new code runs in ``mode`` with ``n`` vehicles, in words."""
    if mode == 'default':
        how = ('composed controllers (one process)' if composed(n, None)
               else 'one process per controller')
        return f'lockstep, default launch: {how}'
    return 'lockstep, ' + ('composed controllers (one process)' if mode == 'compose'
                           else 'one process per controller (--separate)')


def run_graph(n: int, duration_s: float, mode: str, workdir: Path, profile_s: float = 0.0,
              code: base_code.Code | None = None) -> dict:
    """
    One lockstep mission through run_fleet.py (recording on): RTF, peak memory, start-up time.

    ``mode``: one of :data:`MODES`.
    ``profile_s`` > 0: py-spy the plant and uuv_1's controller that long once the mission runs.
    ``code``: whose code runs (its environment and folder); None: this process's.
    """
    out = workdir / f'graph_{n}_{mode}'
    cmd = fleet_cmd(n, duration_s, out, mode_args(mode, code))
    t0 = time.monotonic()
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=REPO if code is None else code.root, env=None if code is None else code.env,
    )
    sampler = MemorySampler(proc.pid)
    sampler.start()
    wakes = WakeSampler(proc.pid)
    wakes.start()
    lines: list[str] = []
    ready_at = None
    profile: dict = {}
    prof_thread = None
    for line in proc.stdout:
        lines.append(line.rstrip())
        done = _RTF.search(line)
        if done and float(done.group(1)) >= float(done.group(2)):
            wakes.stop()  # the last sample: the end-of-mission delivery is not counted
        if ready_at is None and 'mission started' in line:
            ready_at = time.monotonic() - t0
            wakes.begin()
            if profile_s > 0:
                prof_thread = threading.Thread(
                    target=profile_graph,
                    args=(proc.pid, profile_s, workdir, profile),
                    daemon=True,
                )
                prof_thread.start()
    status = proc.wait()
    wall = time.monotonic() - t0
    sampler.stop()
    wakes.stop()
    if prof_thread is not None:
        prof_thread.join(profile_s + 30)
    got = final_rtf(lines)
    exact = plant_rtf(out / 'reports')
    if got is not None and exact is not None:  # the report's, unrounded (progress: 1 decimal)
        got = (got[0], round(exact, 3))
    row = {
        'vehicles': n,
        'mode': mode_label(n, mode),
        'compose': mode == 'compose',
        'launch_mode': mode,
        'composed': mode == 'compose' or (mode == 'default' and composed(n, None)),
        'executor': os.environ.get('UUV_EXECUTOR', 'events'),
        'rate_hz': 100,
        'simulated_s': duration_s,
        'real_time_factor': got[1] if got else None,
        'peak_rss_mb': round(sampler.peak_rss_kb / 1024.0, 1),
        'peak_pss_mb': round(sampler.peak_pss_kb / 1024.0, 1),
        'memory_samples': sampler.samples,
        'startup_s': None if ready_at is None else round(ready_at, 2),
        'wall_s': round(wall, 2),
        'exit_status': status,
        'wakeups_per_sample': wakes.per_sample(got[1] if got else None),
    }
    if status != 0 or got is None:
        said = [ln for ln in lines if ln.startswith('run_fleet:') and 'progress' not in ln][-4:]
        logs = out / 'logs'
        for log in sorted(logs.glob('*.log')) if logs.is_dir() else []:
            tail = [ln for ln in log.read_text(errors='replace').splitlines() if ln.strip()][-3:]
            if any(
                w in ' '.join(tail).lower() for w in ('error', 'traceback', 'exception', 'killed')
            ):
                said.append(f'{log.name}: ' + ' | '.join(tail))
        row['error'] = '\n'.join(said or lines[-5:])
    if profile_s > 0:
        row['profile'] = profile
    row['messages_per_sample'] = messages_per_sample(out / 'reports')
    row['stalls'] = stalls(out / 'reports')
    shutil.rmtree(out, ignore_errors=True)
    return row


def _median_wakeups(runs: list[dict]) -> dict:
    """Per node kind and figure, the median over the runs that have it (a run is noisy)."""
    out: dict = {}
    kinds = {k for r in runs for k in r.get('wakeups_per_sample', {})}
    for kind in sorted(kinds):
        have = [r['wakeups_per_sample'][kind] for r in runs
                if kind in r.get('wakeups_per_sample', {})]
        row = {key: statistics.median(h[key] for h in have)
               for key in ('processes', 'wakeups', 'preempted', 'cpu_us', 'wait_us')}
        row['processes'] = int(row['processes'])
        near = min(have, key=lambda h: abs(h['wakeups'] - row['wakeups']))
        row['threads'] = near['threads']
        out[kind] = row
    return out


def _median_row(runs: list[dict]) -> dict:
    """
    Return the run of median RTF (a failed run counts lowest), with every run's RTF beside it.

    Its wake-ups are the medians over every run (:func:`_median_wakeups`), each run's kept in
    ``wakeups_runs``.
    """
    ok = sorted(runs, key=lambda r: r['real_time_factor'] or -1.0)
    row = dict(ok[(len(ok) - 1) // 2] if len(ok) % 2 else ok[len(ok) // 2])
    rtfs = [r['real_time_factor'] for r in runs]
    row['rtf_runs'] = rtfs
    row['real_time_factor'] = (statistics.median(rtfs) if all(x is not None for x in rtfs)
                               else None)
    row['wakeups_runs'] = [r.get('wakeups_per_sample', {}) for r in runs]
    row['wakeups_per_sample'] = _median_wakeups(runs)
    for r in runs:
        if 'error' in r:
            row['error'] = r['error']
    return row


def run(cfg: dict, work: Path) -> list[dict]:
    """
    Every (vehicles, simulated s) of ``cfg['runs']`` in each mode, base and new interleaved.

    Each row is the new code's (median of ``cfg['reps']`` runs) with the base code's under
    ``base`` and ``ratio`` = new RTF / base RTF; without a base (``cfg['base']`` None, or it
    cannot be checked out: ``base_error`` says why) the new code alone.
    """
    new = base_code.new_code()
    bad = base_code.verify(new) if new.commit != 'installed' else None
    if bad:
        return [{'vehicles': 0, 'mode': '', 'real_time_factor': None, 'error': bad}]
    base: base_code.Code | str | None = None
    if cfg.get('base'):
        base = base_code.base_code(cfg['base'], work)
        if isinstance(base, str):
            progress(base + '; the new code alone')
    codes = [c for c in (base, new) if isinstance(c, base_code.Code)]
    reps = int(cfg.get('reps', 1))
    rows = []
    try:
        for n, dur in cfg['runs']:
            for mode in cfg['modes']:
                if cfg.get('only') is not None and (n, mode) not in cfg['only']:
                    continue
                got: dict[str, list[dict]] = {c.label: [] for c in codes}
                for k in range(reps):
                    for c in codes:
                        progress(f'graph N={n} {mode} {dur:g} s, {c.label} code ({c.commit}), '
                                 f'run {k + 1} of {reps} ...')
                        got[c.label].append(run_graph(n, dur, mode, work, code=c))
                row = _median_row(got['new'])
                row['code'] = new.commit
                if isinstance(base, base_code.Code):
                    b = _median_row(got['base'])
                    row['base'] = {'commit': base.commit, **b}
                    if row['real_time_factor'] and b['real_time_factor']:
                        row['ratio'] = round(row['real_time_factor'] / b['real_time_factor'], 3)
                elif isinstance(base, str):
                    row['base_error'] = base
                rows.append(row)
    finally:
        if isinstance(base, base_code.Code):
            base_code.remove(base)
    return rows


def run_profiled(quick: bool, work: Path) -> dict:
    """One more N = 3 default-mode run, py-spied (``--profile``; not in the table)."""
    dur = 4.0 if quick else 12.0
    progress(f'profiled graph N=3 default {dur:g} s ...')
    return run_graph(3, dur, 'default', work, profile_s=dur / 3)


def _wake_line(w: dict, n: int, rtf: float | None, st: dict | None = None) -> str:
    """Wake-ups per sample per node kind, their total, and the cores the graph kept busy."""
    if not w:
        return 'no reading'
    t = totals(w)
    busy = f'{t["cpu_us"] * 1e-4 * rtf:.2f}' if rtf else '?'  # CPU per sample / 10 ms x RTF
    parts = [f'{k} {v["wakeups"]:.1f}' + (f' ({v["processes"]} proc)' if v['processes'] > 1
                                          else '')
             for k, v in sorted(w.items(), key=lambda kv: -kv[1]['wakeups'])]
    waits = ''
    if st and st.get('response_max_ms') is not None:
        waits = (f'; ack p99 {st["response_p99_ms"]:g} ms, max {st["response_max_ms"]:g} ms, '
                 f'recorder waits {st["recorder_waits"]} (longest '
                 f'{st["recorder_longest_wait_s"]:g} s)')
    return (f'{t["wakeups"]:.1f} wake-ups, {t["cpu_us"]:.0f} us CPU ({t["cpu_us"] / n:.0f} per '
            f'vehicle) per sample, {busy} cores busy: ' + ', '.join(parts) + waits)


def _mode(r: dict) -> str:
    return r.get('launch_mode') or ('compose' if r['compose'] else 'default')


def show(rows: list[dict]) -> None:
    """Print section 1: base and new side by side, and the wake-ups per sample."""
    print('\n1. ROS graph, lockstep, 100 Hz, recording on (run_fleet.py), base and new code '
          'interleaved')
    first = rows[0] if rows else {}
    if 'base' in first:
        print(f'   base = commit {first["base"]["commit"]} (a git worktree), new = '
              f'{first.get("code")}; RTF = median of {len(first["rtf_runs"])} runs each '
              '(every run in brackets); ratio = new / base')
    elif 'base_error' in first:
        print(f'   {first["base_error"]}; the new code ({first.get("code")}) alone')
    else:
        print(f'   the new code ({first.get("code")}) alone (--base none)')
    print(f'{"N":>3} {"mode":<8} {"sim s":>5} {"base RTF":>9} {"new RTF":>8} {"ratio":>6} '
          f'{"peak RSS MB":>11} {"peak PSS MB":>11} {"start-up s":>10} {"wall s":>7}  runs')
    for r in rows:
        if 'error' in r and not r.get('vehicles'):
            print('    error: ' + r['error'])
            continue
        fmt = lambda x: 'fail' if x is None else f'{x:.2f}'  # noqa: E731
        b = r.get('base', {})
        ratio = f'{r["ratio"]:.2f}' if 'ratio' in r else '-'
        runs = ' '.join(fmt(x) for x in r['rtf_runs'])
        if b:
            runs = ' '.join(fmt(x) for x in b['rtf_runs']) + ' | ' + runs
        print(
            f'{r["vehicles"]:>3} {_mode(r):<8} '
            f'{r["simulated_s"]:>5g} {fmt(b.get("real_time_factor")) if b else "-":>9} '
            f'{fmt(r["real_time_factor"]):>8} {ratio:>6} '
            f'{r["peak_rss_mb"]:>11.0f} {r["peak_pss_mb"]:>11.0f} '
            f'{r["startup_s"] or float("nan"):>10.1f} {r["wall_s"]:>7.1f}  [{runs}]'
        )
        if 'error' in r:
            print('    error: ' + r['error'].replace('\n', '\n    '))
    if any(_mode(r) == 'default' and r.get('composed') for r in rows):
        print(f'   default = run_fleet.py without a mode option: the new code composes the '
              f'controllers from {COMPOSE_FROM_VEHICLES} vehicles on, the base never '
              '(--mode separate: the new code one process per controller)')
    print('   wake-ups per sample (voluntary context switches of every thread, per node kind) and '
          'CPU, medians over the runs:')
    for r in rows:
        if not r.get('vehicles'):
            continue
        tag = f'{r["vehicles"]:>3} {_mode(r):<8}'
        if 'base' in r:
            b = r['base']
            line = _wake_line(b.get('wakeups_per_sample', {}), r['vehicles'],
                              b['real_time_factor'], b.get('stalls'))
            print(f'   {tag} base {line}')
        line = _wake_line(r.get('wakeups_per_sample', {}), r['vehicles'], r['real_time_factor'],
                          r.get('stalls'))
        print(f'   {tag} new  {line}')
    print("   peak memory, start-up, wall s and the waits: the new code's median run (the "
          "base's for its line); cores busy = CPU per sample x samples per wall s; ack = sample "
          'published -> acknowledged; executor ' + first.get('executor', 'events'))


SECTION = Section(
    'graph', 'the ROS graph in lockstep, base and new code: RTF, wake-ups, memory',
    run, show,
    # (vehicles, simulated s), each in both modes, base and new interleaved, reps each
    full={'runs': [(1, 20.0), (3, 20.0), (10, 10.0), (30, 5.0)],
          'modes': ('default', 'compose'), 'reps': 3, 'base': base_code.DEFAULT_BASE},
    quick={'runs': [(3, 1.0), (10, 1.0)], 'modes': ('default', 'compose'), 'reps': 1,
           'only': {(3, 'default'), (10, 'compose')}, 'base': base_code.DEFAULT_BASE},
    failed=lambda rows: any(r['real_time_factor'] is None for r in rows),
)
