"""
Coordinated path following on the batch core: pace segments, graphs with cycles, separation.

``python -m uuv_bringup.experiments.path_results [--duration S] [--cases a,b] [--seeds
0,1] [--pace-lead S] [--json F] [--figures DIR]`` runs the shipped consensus scenarios
(``content: path``, issue 24) as they are or as variants: a leader pace of 0.8 over
[40, 60) s and 1.2 over [80, 100) s (unannounced or announced), the safety filter on or off,
the ``harsh`` channel, and prints per case: the worst
consecutive-pair (random10: graph-edge) error from 60 s, the slot error against the
leader's true pace, broadcasts per vehicle per second, the separation on the true positions
(closest distance, margin over min(1 m, initial)) and the share of samples the safety filter
acted (docs/consensus.md); ``--figures``: the distances over time.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import time

import numpy as np
from uuv_bringup import paths
from uuv_bringup.analysis import consensus_metrics as cm
from uuv_ft_controller.scenario import Scenario
from uuv_msgs_py.coordination import pace_at
from uuv_msgs_py.mission import read_mission_file

__all__ = ['variant', 'shipped', 'measure', 'main']

PACE = [{'from_s': 40.0, 'to_s': 60.0, 'scale': 0.8},
        {'from_s': 80.0, 'to_s': 100.0, 'scale': 1.2}]
"""The leader's pace of issue 24's acceptance (times the nominal path speed)."""


def variant(name: str, announced: bool | None = False, safety: bool = True,
            duration: float = 120.0, channel: str | None = None,
            channel_seed: int | None = None, pace_lead_s: float | None = None) -> Scenario:
    """
    Return shipped scenario ``name`` with content path, the pace and safety on or off.

    ``announced``: the acceptance pace (PACE) announced (True) or not (False); None: the
    file's own pace (none in ring3, star30, crossing); 'shipped': the file as it is (pace
    and safety section too; ``safety`` ignored). ``channel``: a preset instead of the
    scenario's; ``channel_seed``: the channel's draws; ``pace_lead_s``:
    coordination.pace_lead_s instead of its default.
    """
    data = dict(read_mission_file(paths.scenario_file(name)))
    if announced == 'shipped':
        data['duration_s'] = duration
        return shipped_with(data, channel, channel_seed, pace_lead_s)
    data['communication'] = {**data['communication'], 'broadcast': {'content': 'path'}}
    path = dict(data['path'])
    if announced is not None:
        path['speed_profile'] = [{**s, 'announced': announced} for s in PACE]
    data['path'] = path
    data['duration_s'] = duration
    data['safety'] = {**data.get('safety', {}), 'enabled': safety}
    return shipped_with(data, channel, channel_seed, pace_lead_s)


def shipped_with(data: dict, channel=None, channel_seed=None, pace_lead_s=None) -> Scenario:
    """Return the mission ``data`` with another channel preset, seed or pace lead (if given)."""
    data = dict(data)
    comm = dict(data['communication'])
    if channel is not None:
        comm['channel'] = channel
    if channel_seed is not None:
        comm['channel'] = {'preset': comm['channel'], 'seed': int(channel_seed)}
    data['communication'] = comm
    if pace_lead_s is not None:
        data['coordination'] = {**data.get('coordination', {}), 'pace_lead_s': float(pace_lead_s)}
    return Scenario.from_mapping(data)


def shipped(name: str, duration: float = 120.0) -> Scenario:
    """Return shipped scenario ``name`` as it is, for ``duration`` s."""
    return variant(name, 'shipped', duration=duration)


def scored_pairs(sc: Scenario) -> list:
    """Return the pairs scored: consecutive along a chain or a directed graph, else the edges."""
    comm = sc.communication
    if sc.name == 'consensus_chain10' or comm.directed:
        return cm.consecutive_pairs(sc.n_vehicles)
    return cm.edge_pairs(comm)


def measure(sc: Scenario, t_from: float = 60.0, figure: Path | None = None) -> dict:
    """
    Run ``sc`` on the batch core and return the figures (module docstring).

    ``figure``: a PNG of the distances over time (figures.plot_separation) is drawn there.
    """
    from uuv_bringup.sim.batch import simulate
    t0 = time.perf_counter()
    res = simulate(sc)
    wall = time.perf_counter() - t0
    comm = sc.communication
    n = sc.n_vehicles
    pairs = scored_pairs(sc)
    err = cm.pair_errors(res.eta, sc.offsets(), pairs)
    late = res.t >= t_from
    per_pair = err[late].max(axis=0) if late.any() else np.zeros(len(pairs))
    worst = int(np.argmax(per_pair))
    t_worst = float(res.t[late][np.argmax(err[late][:, worst])]) if late.any() else 0.0
    # the slots where the leader's true pace puts them: how far the team lags the leader
    w = np.array([pace_at(sc.speed_profile, t) for t in res.t])
    W = np.concatenate([[0.0], np.cumsum(w[:-1] * np.diff(res.t))])
    eta_d = sc.path.evaluate(W)[0]
    lead_err = cm.slot_error(res.t, res.eta, sc.offsets(), eta_d, comm.formation_frame)
    d0 = np.linalg.norm(sc.eta0()[:, None, :2] - sc.eta0()[None, :, :2], axis=-1)
    sep = cm.separation(res.eta)
    if figure is not None:
        from uuv_bringup.analysis.figures import plot_separation
        ds = sc.safety.distance_m if sc.safety is not None and sc.safety.enabled else None
        plot_separation(res.t, sep, figure, ds, title=f'{figure.stem}: nearest vehicle, '
                        'true positions (batch core)')
    st = res.coordination_stats or {}
    return {
        'scenario': sc.name, 'vehicles': n, 'pairs': len(pairs),
        'worst_pair_from_60_m': float(per_pair.max()), 'worst_pair': list(pairs[worst]),
        'worst_pair_t_s': t_worst,
        'rms_pair_from_60_m': float(np.sqrt(np.mean(err[late] ** 2))) if late.any() else 0.0,
        'leader_slot_error_from_60_m': float(lead_err[late].max()) if late.any() else 0.0,
        'broadcasts_per_vehicle_s': float(res.broadcast.sum() / n / sc.mission_duration_s),
        'min_distance_m': sep.min_distance_m,
        'min_initial_distance_m': float(d0[np.triu_indices(n, 1)].min()),
        'separation_margin_m': sep.margin_m, 'margin_pair': list(sep.pair),
        'margin_t_s': float(res.t[sep.index]),
        'safety_acted_share': float(np.mean(st.get('safety_acted_share', [0.0]))),
        'causes': st.get('causes', {}), 'wall_s': wall,
    }


CASES = {
    'chain10': ('consensus_chain10', 'shipped', True),
    'random10': ('consensus_random10', 'shipped', True),
    'ring3': ('consensus_ring3', 'shipped', True),
    'chain10_unannounced': ('consensus_chain10', False, True),
    'chain10_announced': ('consensus_chain10', True, True),
    'random10_unannounced': ('consensus_random10', False, True),
    'random10_announced': ('consensus_random10', True, True),
    'chain10_unannounced_nosafety': ('consensus_chain10', False, False),
    'random10_unannounced_nosafety': ('consensus_random10', False, False),
    'chain10_announced_nosafety': ('consensus_chain10', True, False),
    'random10_announced_nosafety': ('consensus_random10', True, False),
    'ring3_unannounced': ('consensus_ring3', False, True),
    'star30': ('consensus_star30', 'shipped', True),
    'star30_nosafety': ('consensus_star30', None, False),
    'crossing': ('consensus_crossing', 'shipped', True),
    'crossing_nosafety': ('consensus_crossing', None, False),
    'chain10_harsh': ('consensus_chain10', False, True),
    'random10_harsh': ('consensus_random10', False, True),
    'chain10_announced_harsh': ('consensus_chain10', True, True),
    'random10_announced_harsh': ('consensus_random10', True, True),
}
"""Case: (scenario, pace: 'shipped' the file as it is, False/True PACE unannounced/announced,
None the file's own; safety on)."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='path_results', description=__doc__.splitlines()[1])
    ap.add_argument('--duration', type=float, default=120.0)
    ap.add_argument('--cases', default=','.join(CASES),
                    help='comma-separated: ' + ', '.join(CASES))
    ap.add_argument('--seeds', default=None,
                    help="comma-separated channel seeds (default: the scenario's)")
    ap.add_argument('--pace-lead', type=float, default=None,
                    help='coordination.pace_lead_s (s) instead of its default')
    ap.add_argument('--json', default=None)
    ap.add_argument('--figures', default=None, type=Path,
                    help='a directory: separation_<case>.png per case')
    a = ap.parse_args(argv)
    out = {}
    cases = a.cases.split(',')
    bad = [c for c in cases if c not in CASES]
    if bad:
        print(f'--cases: {bad[0]!r}: allowed {", ".join(CASES)}')
        return 2
    try:
        seeds = [None] if a.seeds is None else [int(x) for x in a.seeds.split(',')]
    except ValueError:
        print(f'--seeds = {a.seeds!r}: allowed comma-separated integers')
        return 2
    for case, seed in ((c, s) for c in cases for s in seeds):
        name, announced, safety = CASES[case]
        channel = 'harsh' if case.endswith('_harsh') else None
        case = case if seed is None else f'{case}@{seed}'
        fig = None
        if a.figures is not None:
            a.figures.mkdir(parents=True, exist_ok=True)
            fig = a.figures / f'separation_{case.replace("@", "_seed")}.png'
        r = measure(variant(name, announced, safety, a.duration, channel, seed, a.pace_lead),
                    figure=fig)
        out[case] = r
        print(f'{case:32s} worst pair from 60 s {r["worst_pair_from_60_m"]:.4f} m '
              f'({r["worst_pair"]} at {r["worst_pair_t_s"]:.1f} s), RMS '
              f'{r["rms_pair_from_60_m"]:.5f} m, slot at the leader pace '
              f'{r["leader_slot_error_from_60_m"]:.3f} m, '
              f'{r["broadcasts_per_vehicle_s"]:.4f} bc/s/veh, '
              f'min dist {r["min_distance_m"]:.3f} m (initial {r["min_initial_distance_m"]:.3f}, '
              f'margin {r["separation_margin_m"]:+.3f} pair {r["margin_pair"]} at '
              f'{r["margin_t_s"]:.1f} s), safety acted '
              f'{r["safety_acted_share"]:.3f}, causes {r["causes"]}, {r["wall_s"]:.0f} s wall',
              flush=True)
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
