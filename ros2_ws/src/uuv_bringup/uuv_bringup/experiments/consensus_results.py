"""
Consensus over the acoustic network: the README's tables, from one command.

chain10 and the 30-vehicle star through the graph, the rest on the batch core (every core, one
process per run); what each table holds: docs/consensus.md, "Results". These tables are the
old scheme's (neighbours' predicted poses, ``content: target`` or ``state``): the shipped
scenarios select coordinated path following (``content: path``, path_results), so each runs
here as :func:`predictor_variant`, the old scheme written out.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
from uuv_bringup.analysis import consensus_metrics as cm
from uuv_bringup.launch.rosenv import ros_environment
from uuv_bringup.paths import RUN_FLEET, scenario_file
from uuv_ft_controller.scenario import Scenario
from uuv_msgs_py.comms import parse_channel
from uuv_msgs_py.mission import read_mission_file
from uuv_msgs_py.reference import reference_for

CHAIN = scenario_file('consensus_chain10')
RING = scenario_file('consensus_ring3')
STAR = scenario_file('consensus_star30')
T_FROM_S = 60.0
TARGET_PAIR_M = 0.5
PERIODS = (1, 2, 3, 4, 6, 8)
"""Periodic broadcasting: every k-th own slot, for these k."""
SAME_ACCURACY = 1.01
"""A periodic run "reaches" the event-triggered accuracy if its RMS is within 1 % of it."""
PREDICTOR_BROADCAST = {'rule': 'event', 'content': 'target', 'predictor': 'turn'}
"""The old scheme's broadcast section (the shipped files' before issue 24; defaults else)."""


def predictor_variant(scenario_file: Path, **broadcast) -> Scenario:
    """
    Return the shipped scenario in ``scenario_file`` with the old scheme (the predictors).

    The broadcast section PREDICTOR_BROADCAST (``broadcast`` overrides its keys, e.g.
    ``content='state'``); no pace segments, no coordination, no safety filter (the old
    scheme has none of them). Everything else as shipped.
    """
    data = dict(read_mission_file(scenario_file))
    data['communication'] = {**data['communication'],
                             'broadcast': {**PREDICTOR_BROADCAST, **broadcast}}
    data['path'] = {k: v for k, v in data['path'].items() if k != 'speed_profile'}
    for key in ('coordination', 'safety'):
        data.pop(key, None)
    return Scenario.from_mapping(data)


def _with(sc: Scenario, channel: str | None = None, **broadcast) -> Scenario:
    c = sc.communication
    if channel is not None:
        c = replace(c, channel=parse_channel(channel))
    if broadcast:
        c = replace(c, broadcast=replace(c.broadcast, **broadcast))
    return replace(sc, communication=c)


def evaluate(sc: Scenario, t: np.ndarray, eta: np.ndarray, broadcasts: dict[int, np.ndarray],
             outcomes: list[dict[str, Any]], t_from: float = T_FROM_S) -> dict[str, Any]:
    """Return the figures of one run (arrays as the batch core or a bag give them)."""
    n = sc.n_vehicles
    eta_d = reference_for(sc).evaluate(t)[0]
    frame = 'world' if sc.communication is None else sc.communication.formation_frame
    pairs = cm.consecutive_pairs(n)
    pair = cm.pair_errors(eta, sc.offsets(), pairs, eta_d, frame)
    slot = cm.slot_error(t, eta, sc.offsets(), eta_d, frame)
    late = t >= min(t_from, t[-1] / 2)
    duration = float(t[-1])
    kinds = {k: sum(o['outcome'] == k for o in outcomes) for k in cm.OUTCOMES}
    frames = sum(kinds.values())
    rates = [b.size / duration for b in broadcasts.values()] if broadcasts else [0.0]
    out = {
        'pair_max_m': [float(x) for x in pair[late].max(axis=0)],
        'worst_pair_max_m': float(pair[late].max()),
        'pair_rms_m': float(np.sqrt(np.mean(pair[late] ** 2))),
        'worst_slot_max_m': float(slot[late].max()),
        'broadcasts_per_s': float(np.mean(rates)),
        'broadcasts_per_s_by_vehicle': [float(r) for r in rates],
        'broadcasts': int(sum(b.size for b in broadcasts.values())),
        'frames': frames,
        **{f'{k}_share': (kinds[k] / frames if frames else None) for k in cm.OUTCOMES},
        'min_distance_m': float(np.nanmin(cm.min_distance(eta).distance_m)),
    }
    if sc.communication is not None:
        ch = sc.communication.channel
        if ch.access == 'tdma':
            slots = duration / ch.cycle_s(n)
            out['slots_used_share'] = [float(b.size / slots) for b in broadcasts.values()]
            out['cycle_s'] = ch.cycle_s(n)
    return out


def _outcome_dicts(res) -> list[dict[str, Any]]:
    return [{'sender': o.sender, 'receiver': o.receiver, 'seq': o.seq,
             't_send_s': o.t_send_ns * 1e-9, 't_end_s': o.t_end_ns * 1e-9,
             't_delivered_s': (o.t_delivered_ns * 1e-9 if o.t_delivered_ns >= 0 else np.nan),
             'range_m': o.range_m, 'outcome': o.outcome} for o in (res.channel_outcomes or [])]


def batch_case(sc: Scenario) -> dict[str, Any]:
    """Run one scenario on the batch core and evaluate it (a process-pool task)."""
    from uuv_bringup.sim.batch import simulate

    t0 = time.perf_counter()
    res = simulate(sc)
    n = sc.n_vehicles
    bc = ({i: res.t[res.broadcast[:, i - 1]] for i in range(1, n + 1)}
          if res.broadcast is not None else {})
    out = evaluate(sc, res.t, res.eta, bc, _outcome_dicts(res))
    out['wall_s'] = time.perf_counter() - t0
    return out


def run_and_analyze(scenario_file: Path, out: Path,
                    extra: list[str] = ()) -> tuple[Any, float]:
    """Run a scenario file through the ROS graph (run_fleet.py) into ``out``: (analysis, wall)."""
    from uuv_bringup.analysis.bag_analysis import analyze_bag

    cmd = [*RUN_FLEET, '--scenario', str(scenario_file), '--out', str(out), '--quiet', *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=ros_environment(set_domain=False), capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f'run_fleet failed ({proc.returncode}): {proc.stderr.strip()}')
    return analyze_bag(out), wall


def graph_case(scenario_file: Path, duration: float | None, out: Path,
               extra: list[str]) -> dict[str, Any]:
    """Run a scenario through the ROS graph (run_fleet.py) and evaluate its bag."""
    a, wall = run_and_analyze(scenario_file, out, [
        *extra, *(['--duration', str(duration)] if duration is not None else [])])
    c = a.consensus
    if c is None:
        raise RuntimeError(f'{out}: no consensus data in the bag: {"; ".join(a.notes)}')
    sc = a.scenario
    res = evaluate(sc, c.t, c.eta, c.broadcasts, c.outcomes)
    plant = json.loads((out / 'reports' / 'plant.json').read_text())
    res.update(real_time_factor=plant['real_time_factor'], wall_s=wall,
               sim_s=plant['sim_time_s'])
    return res


def _interp_messages(event_acc: float, periodic: list[tuple[int, float, float]]
                     ) -> tuple[float | None, str]:
    """
    Return the periodic message rate that reaches ``event_acc`` (RMS, m), and how it was found.

    ``periodic``: (k, message rate /s, RMS) for increasing k (falling rate). The accuracy is
    reached while every k so far is within SAME_ACCURACY of it; linear interpolation in the
    rate between the last such k and the first k that misses it.
    """
    goal = event_acc * SAME_ACCURACY
    if periodic[0][2] > goal:
        k, m, a = periodic[0]
        return m, f'no k reaches it: even k = {k} gives {a:.4f} m; its rate is the bound used'
    last = periodic[0]
    for k, m, a in periodic[1:]:
        if a > goal:
            k0, m0, a0 = last
            f = (goal - a0) / (a - a0)
            k_star = k0 + f * (k - k0)
            return m0 + f * (m - m0), (f'interpolated between k = {k0} and k = {k}, '
                                       f'k* = {k_star:.2f}')
        last = (k, m, a)
    return last[1], f'k = {last[0]} (the sparsest swept) still reaches it'


def _fmt(x, spec='.3f') -> str:
    return '-' if x is None else format(x, spec)


def main(argv=None) -> int:
    """Run every table's missions and print the tables (docs/consensus.md, "Results")."""
    p = argparse.ArgumentParser(description='Consensus over the acoustic network: README tables.')
    p.add_argument('--quick', action='store_true', help='80 s missions, star 10 s (a smoke run)')
    p.add_argument('--duration', type=float,
                   help='simulated seconds of every mission (default: the whole path)')
    p.add_argument('--no-graph', action='store_true', help='batch core only')
    p.add_argument('--star-duration', type=float, default=60.0,
                   help='simulated seconds of the 30-vehicle star through the graph (default 60)')
    p.add_argument('--json', help='write every figure to this JSON file')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ns = p.parse_args(argv)
    if ns.workers < 1:
        print('consensus_results: --workers: allowed >= 1', file=sys.stderr)
        return 2
    if (ns.duration is not None and not ns.duration > 0) or not ns.star_duration > 0:
        print('consensus_results: --duration/--star-duration: allowed > 0 s', file=sys.stderr)
        return 2
    duration = 80.0 if ns.quick else ns.duration
    star_duration = 10.0 if ns.quick else ns.star_duration
    if duration is not None:
        star_duration = min(star_duration, duration)
    chain = predictor_variant(CHAIN)
    ring = predictor_variant(RING)
    if duration is not None:
        chain, ring = (replace(s, duration_s=duration) for s in (chain, ring))
    t_start = time.perf_counter()
    cases: dict[str, Scenario] = {}
    for ch in ('ideal', 'modem', 'modem_aloha', 'harsh'):
        cases[f'channel {ch}'] = _with(chain, ch)
    for content in ('state', 'target'):
        cases[f'chain10 {content}'] = _with(chain, content=content)
        cases[f'ring3 {content}'] = _with(ring, content=content)
    cases['reference to all'] = replace(chain, communication=None)
    for k in PERIODS:
        cases[f'periodic {k}'] = _with(chain, rule='periodic', period_slots=k)
    print(f'consensus_results: {len(cases)} batch runs on {ns.workers} worker(s)', flush=True)
    with ProcessPoolExecutor(max_workers=ns.workers) as pool:
        futures = {name: pool.submit(batch_case, sc) for name, sc in cases.items()}
        batch = {name: f.result() for name, f in futures.items()}
    print(f'consensus_results: batch runs done in {time.perf_counter() - t_start:.0f} s',
          flush=True)
    result: dict[str, Any] = {'batch': batch}
    _print_batch(result, chain, duration)
    if ns.json:
        Path(ns.json).write_text(json.dumps(result, indent=1, default=float) + '\n')
    if not ns.no_graph:
        with tempfile.TemporaryDirectory(prefix='uuv_consensus_') as tmp:
            print('consensus_results: chain10 through the graph ...', flush=True)
            files = {}
            for name, src in (('chain10', CHAIN), ('star30', STAR)):  # the old scheme written out
                files[name] = Path(tmp) / f'consensus_{name}_predictors.json'
                files[name].write_text(json.dumps(predictor_variant(src).to_dict()))
            result['graph_chain10'] = graph_case(files['chain10'], duration,
                                                 Path(tmp) / 'chain10', [])
            print('consensus_results: star30 through the graph (composed controllers) ...',
                  flush=True)
            result['graph_star30'] = graph_case(files['star30'], star_duration,
                                                Path(tmp) / 'star30', ['--compose'])
    _print_graph(result, duration)
    if ns.json:
        Path(ns.json).write_text(json.dumps(result, indent=1, default=float) + '\n')
        print(f'\nfigures written to {ns.json}')
    print(f'\nconsensus_results: {time.perf_counter() - t_start:.0f} s')
    return 0


def _print_graph(result: dict[str, Any], duration: float | None) -> None:
    span = 'the whole path' if duration is None else f'{duration:g} s'
    g = result.get('graph_chain10')
    if g is not None:
        print(f'\n### consensus_chain10 through the graph, modem channel ({span})\n')
        print('| pair | max error from 60 s (m) | within 0.5 m |')
        print('|---|---|---|')
        for k, e in enumerate(g['pair_max_m'], start=1):
            print(f'| uuv_{k}-uuv_{k + 1} | {e:.3f} | {"yes" if e <= TARGET_PAIR_M else "no"} |')
        print(f'\nRMS pair error {g["pair_rms_m"]:.4f} m; broadcasts per second per vehicle '
              + ', '.join(f'{r:.3f}' for r in g['broadcasts_per_s_by_vehicle'])
              + f'; share of its TDMA slots used (cycle {g["cycle_s"]:g} s) '
              + ', '.join(f'{s:.2f}' for s in g['slots_used_share'])
              + f'; frames delivered {_fmt(g["delivered_share"])}, lost {_fmt(g["lost_share"])}, '
              f'collided {_fmt(g["collision_share"])}, half duplex '
              f'{_fmt(g["half_duplex_share"])}; real-time factor {g["real_time_factor"]:.2f}')
    s = result.get('graph_star30')
    if s is not None:
        print(f'\n### consensus_star30 through the graph (composed controllers, '
              f'{s["sim_s"]:g} s)\n')
        print(f'real-time factor {s["real_time_factor"]:.2f} ({s["wall_s"]:.0f} s wall for the '
              f'whole run including start-up); worst pair max {s["worst_pair_max_m"]:.3f} m '
              f'(from {min(T_FROM_S, s["sim_s"] / 2):g} s), broadcasts/s per vehicle '
              f'{s["broadcasts_per_s"]:.3f}')


def _print_batch(result: dict[str, Any], chain: Scenario, duration: float | None) -> None:
    b = result['batch']
    span = f'{chain.mission_duration_s:.0f} s mission' if duration is None else f'{duration:g} s'
    print(f'\n### Channels, chain10 (batch core, {span})\n')
    print('| channel | worst pair max from 60 s (m) | RMS pair (m) | broadcasts/s per vehicle '
          '| delivered | lost | collided | half duplex |')
    print('|---|---|---|---|---|---|---|---|')
    for ch in ('ideal', 'modem', 'modem_aloha', 'harsh'):
        r = b[f'channel {ch}']
        print(f'| {ch} | {r["worst_pair_max_m"]:.3f} | {r["pair_rms_m"]:.4f} | '
              f'{r["broadcasts_per_s"]:.3f} | {_fmt(r["delivered_share"], ".3f")} | '
              f'{_fmt(r["lost_share"], ".3f")} | {_fmt(r["collision_share"], ".3f")} | '
              f'{_fmt(r["half_duplex_share"], ".3f")} |')
    print(f'\n### What a broadcast carries, modem channel (batch core, {span})\n')
    print('| scenario | content | worst pair max from 60 s (m) | RMS pair (m) | worst slot '
          'error from 60 s (m) | broadcasts/s per vehicle |')
    print('|---|---|---|---|---|---|')
    for sc in ('chain10', 'ring3'):
        for content in ('state', 'target'):
            r = b[f'{sc} {content}']
            print(f'| {sc} | {content} | {r["worst_pair_max_m"]:.3f} | {r["pair_rms_m"]:.4f} | '
                  f'{r["worst_slot_max_m"]:.3f} | {r["broadcasts_per_s"]:.3f} |')
    ref, con = b['reference to all'], b['channel modem']
    print(f'\n### Reference to all against neighbour consensus, chain10 (batch core, {span})\n')
    print('| scheme | what each vehicle hears | worst pair max from 60 s (m) | RMS pair (m) | '
          'worst slot error from 60 s (m) | messages/s per vehicle |')
    print('|---|---|---|---|---|---|')
    print(f'| reference to all (the paper) | the whole path, before the start | '
          f'{ref["worst_pair_max_m"]:.3f} | {ref["pair_rms_m"]:.4f} | '
          f'{ref["worst_slot_max_m"]:.3f} | 0 at run time (path latched once) |')
    print(f'| neighbour consensus, modem | uuv_1 the path; the others their predecessor | '
          f'{con["worst_pair_max_m"]:.3f} | {con["pair_rms_m"]:.4f} | '
          f'{con["worst_slot_max_m"]:.3f} | {con["broadcasts_per_s"]:.3f} |')
    event = b['channel modem']
    periodic = [(k, b[f'periodic {k}']['broadcasts_per_s'], b[f'periodic {k}']['pair_rms_m'])
                for k in PERIODS]
    rate, how = _interp_messages(event['pair_rms_m'], periodic)
    print(f'\n### Event-triggered against periodic broadcasting, chain10, modem (batch core, '
          f'{span})\n')
    print('| broadcasting | broadcasts/s per vehicle | RMS pair error over [60 s, end] (m) |')
    print('|---|---|---|')
    print(f'| event-triggered | {event["broadcasts_per_s"]:.4f} | {event["pair_rms_m"]:.4f} |')
    for k, m, a in periodic:
        print(f'| periodic, every {k}. own slot | {m:.4f} | {a:.4f} |')
    ratio = event['broadcasts_per_s'] / rate if rate else None
    result['event_vs_periodic'] = {'periodic_rate_at_event_accuracy': rate, 'how': how,
                                   'ratio': ratio}
    print(f'\nPeriodic broadcasting reaches the event-triggered accuracy at {rate:.4f} '
          f'broadcasts/s per vehicle ({how}); event-triggered broadcasting uses '
          f'{100 * ratio:.0f} % of those messages (target: at most 30 %).')
