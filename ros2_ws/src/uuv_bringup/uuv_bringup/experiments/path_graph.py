"""
Coordinated path following through the graph: path_results' cases, run by run_fleet.

``python -m uuv_bringup.experiments.path_graph --cases a,b [--duration S] [--out DIR]
[--json F] [--no-batch] [--events] [--compose]`` writes each case's mission
(path_results.variant: the shipped scenario as it is, or with the acceptance pace
announced or not, safety on or off, the ``harsh`` channel) to DIR, runs it through the ROS
graph (lockstep, one process per controller, or all composed in one), and prints what
path_results.measure prints for the batch core, from the bag and the controllers' reports:
the worst pair error from 60 s (consecutive pairs of a directed graph or chain10, else the
graph's edges), broadcasts per vehicle per second, the minimum distance between any two
vehicles and the share of samples the safety filter acted; with the batch core's figures
beside them unless ``--no-batch``; ``--events``: also whether every wrench and broadcast
event of every vehicle falls on the batch core's sample (:func:`event_agreement`). Cases run
one after the other (one graph at a time).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import tempfile

import numpy as np
from uuv_bringup.analysis import consensus_metrics as cm
from uuv_bringup.experiments.consensus_results import run_and_analyze
from uuv_bringup.experiments.path_results import CASES, measure, scored_pairs, variant

__all__ = ['graph_measure', 'event_agreement', 'main']

FIGURES = ('worst_pair_from_60_m', 'rms_pair_from_60_m', 'broadcasts_per_vehicle_s',
           'min_distance_m', 'safety_acted_share')
"""The figures printed for each core (path_results.measure's keys)."""


def graph_measure(sc, out: Path, t_from: float = 60.0, extra: list[str] = ()) -> dict:
    """Run ``sc`` through the graph into ``out`` and return path_results.measure's figures."""
    out.mkdir(parents=True, exist_ok=True)
    mission = out / f'{sc.name}.json'
    mission.write_text(json.dumps(sc.to_dict()))
    bag = out / 'run'
    a, wall = run_and_analyze(mission, bag, list(extra))
    c = a.consensus
    n = sc.n_vehicles
    err = cm.pair_errors(c.eta, sc.offsets(), scored_pairs(sc))
    late = c.t >= t_from
    bc = sum(v.size for v in c.broadcasts.values())
    co = a.metrics['coordination']
    return {
        'scenario': sc.name, 'vehicles': n,
        'worst_pair_from_60_m': float(err[late].max()) if late.any() else 0.0,
        'rms_pair_from_60_m': float(np.sqrt(np.mean(err[late] ** 2))) if late.any() else 0.0,
        'broadcasts_per_vehicle_s': bc / n / sc.mission_duration_s,
        'min_distance_m': co['separation']['min_distance_m'],
        'safety_acted_share': co['fleet']['safety_acted_share'] or 0.0,
        'causes': co['fleet']['broadcast_causes'], 'wall_s': wall, 'bag': str(bag),
    }


def event_agreement(sc, bag: Path) -> dict:
    """
    Return how the graph's run in ``bag`` agrees with the batch core's, vehicle by vehicle.

    ``differing``: [(vehicle, first sample time whose wrench or broadcast event differs, s)];
    ``max_position_difference_m`` over every vehicle and sample.
    """
    from uuv_bringup.analysis.bag_analysis import analyze_bag
    from uuv_bringup.sim.batch import simulate

    res = simulate(sc)
    a = analyze_bag(bag)
    stamps = np.round(res.t * 1e9).astype(np.int64)
    differing, worst = [], 0.0
    for i in range(1, sc.n_vehicles + 1):
        v = a.vehicles[f'uuv_{i}']
        sent = np.round(a.consensus.broadcasts[i] * 1e9).astype(np.int64)
        bad = ((np.isin(stamps, v.event_t_ns) != res.event[:, i - 1])
               | (np.isin(stamps, sent) != res.broadcast[:, i - 1]))
        if bad.any():
            differing.append((i, float(res.t[int(np.argmax(bad))])))
        k = min(v.eta.shape[0], res.eta.shape[0])
        worst = max(worst, float(np.abs(v.eta[:k, :2] - res.eta[:k, i - 1, :2]).max()))
    return {'differing': differing, 'max_position_difference_m': worst}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='path_graph', description=__doc__.splitlines()[1])
    ap.add_argument('--duration', type=float, default=120.0)
    ap.add_argument('--cases', required=True, help='comma-separated: ' + ', '.join(CASES))
    ap.add_argument('--out', type=Path, default=None, help='folder of the runs (default: a '
                    'temporary one)')
    ap.add_argument('--json', default=None)
    ap.add_argument('--no-batch', action='store_true', help='the graph only')
    ap.add_argument('--events', action='store_true', help='also compare every event with a '
                    'batch run (event_agreement)')
    ap.add_argument('--compose', action='store_true', help='all controllers in one process')
    a = ap.parse_args(argv)
    cases = a.cases.split(',')
    bad = [c for c in cases if c not in CASES]
    if bad:
        print(f'--cases: {bad[0]!r}: allowed {", ".join(CASES)}')
        return 2
    root = a.out or Path(tempfile.mkdtemp(prefix='path_graph_'))
    results = {}
    for case in cases:
        name, announced, safety = CASES[case]
        sc = variant(name, announced, safety, a.duration,
                     'harsh' if case.endswith('_harsh') else None)
        g = graph_measure(sc, root / case, extra=['--compose'] if a.compose else [])
        row = {'graph': g}
        if not a.no_batch:
            row['batch'] = measure(sc)
        for core, m in row.items():
            print(f'{case} {core}: ' + ', '.join(f'{k} {m[k]:.4g}' for k in FIGURES)
                  + f', causes {m["causes"]}, wall {m["wall_s"]:.1f} s')
        if a.events:
            row['events'] = ev = event_agreement(sc, Path(g['bag']))
            print(f'{case} events: vehicles with a differing event (vehicle, first t s): '
                  f'{ev["differing"] or "none"}; max position difference '
                  f'{ev["max_position_difference_m"]:.3g} m')
        results[case] = row
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
