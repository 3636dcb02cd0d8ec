"""
What a ``content: path`` bag adds: broadcast causes, the safety filter's activity, separation.

The figures the batch core reports for coordinated path following
(uuv_bringup.sim.path_network.PathNetwork.stats, experiments.path_results): from the bag,
the separation on the recorded poses (consensus_metrics.separation: the smallest distance
between any two vehicles and the margin against min(1 m, initial distance)); from the
controllers' reports beside the bag (``reports/uuv_<i>_controller.json``, which the launcher
writes; the bag does not hold them), each vehicle's broadcast causes, the share of samples
its safety filter acted and its final gamma.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from uuv_msgs_py.names import vehicle_name

from .consensus_metrics import separation

__all__ = ['coordination_summary', 'reports_folder']


def reports_folder(bag: Path) -> Path:
    """Return where the launcher wrote the run's reports: ``reports`` beside the bag."""
    bag = Path(bag)
    return (bag if bag.is_dir() else bag.parent) / 'reports'


def _controller_path(reports: Path, i: int) -> dict | None:
    try:
        rep = json.loads((reports / f'{vehicle_name(i)}_controller.json').read_text())
    except (OSError, ValueError):
        return None
    return rep.get('path') if isinstance(rep, dict) else None


def coordination_summary(t: np.ndarray, eta: np.ndarray, sc, reports: Path | None) -> dict:
    """
    Return ``{safety_distance_m, separation, vehicles, fleet, reports}`` of a path bag.

    ``eta`` (K, N, 3) the recorded poses (the truth when the bag has no other: no noise),
    ``sc`` the mission, ``reports`` the reports folder (None or missing: no per-vehicle part).
    """
    n = eta.shape[1]
    sf = sc.safety
    out: dict[str, Any] = {
        'safety_distance_m': sf.distance_m if sf is not None and sf.enabled else None}
    if n >= 2 and eta.shape[0]:
        sep = separation(eta)
        out['separation'] = {'min_distance_m': sep.min_distance_m,
                             'margin_m': sep.margin_m, 'pair': f'{sep.pair[0]}-{sep.pair[1]}',
                             't_s': float(t[sep.index])}
    vehicles: dict[str, Any] = {}
    causes: dict[str, int] = {}
    shares = []
    for i in range(1, n + 1):
        p = None if reports is None else _controller_path(reports, i)
        if p is None:
            continue
        share = (None if not p.get('safety_samples') else
                 p['safety_acted'] / p['safety_samples'])
        vehicles[vehicle_name(i)] = {'broadcast_causes': dict(p.get('causes', {})),
                                     'safety_acted_share': share, 'gamma_final': p.get('gamma')}
        for c, m in p.get('causes', {}).items():
            causes[c] = causes.get(c, 0) + int(m)
        if share is not None:
            shares.append(share)
    out['vehicles'] = vehicles
    out['fleet'] = {'broadcast_causes': causes,
                    'safety_acted_share': float(np.mean(shares)) if shares else None}
    out['reports'] = None if not vehicles else str(reports)
    return out
