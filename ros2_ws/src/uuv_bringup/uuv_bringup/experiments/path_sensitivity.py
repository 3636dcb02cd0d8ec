"""
How the batch core departs from itself under a last-bit perturbation (coordinated paths).

``python -m uuv_bringup.experiments.path_sensitivity --cases a,b [--duration S]
[--kick M] [--vehicle I] [--noise M] [--seeds 1,2]`` runs each path_results case twice on
the batch core: once as it is, once perturbed, either by moving one vehicle's true position
by ``--kick`` metres once at t = 1 s, or by adding ``--noise`` metres (1 sigma, seeded) to
every vehicle's position after every step (the size of the graph's last-bit differences
from the batch core, docs/consensus.md). It prints the first sample at which each vehicle's
wrench or broadcast event differs, when the position difference first exceeds 1e-10, 1e-8
and 1e-6 m, and, for ``--kick``, whether the safety filter's output and its "acted" flag
agree at every call (the filter wrapped, both runs). The question it answers: does a graph
run that departs from the batch core late in a mission point at a defect, or at a closed
loop that amplifies last bits.
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager

import numpy as np
from uuv_bringup.experiments.path_results import CASES, variant

__all__ = ['perturbed_run', 'compare', 'main']


@contextmanager
def _patched(kick_m: float, vehicle: int, noise_m: float, seed: int, log: list | None):
    import uuv_ft_controller.safety as safety
    from uuv_plant.fleet import FleetPlant

    advance, fv = FleetPlant.advance, safety.filter_velocity
    rng = np.random.default_rng(seed)
    steps = [0]

    def adv(self, dt):
        out = advance(self, dt)
        steps[0] += 1
        if kick_m and steps[0] == 100:
            self.eta[vehicle - 1, 0] += kick_m
        if noise_m:
            self.eta[:, :2] += noise_m * rng.standard_normal(self.eta[:, :2].shape)
        return out

    def logged(p_i, u_nom, sensed, spec, v_team=(0.0, 0.0)):
        u, acted = fv(p_i, u_nom, sensed, spec, v_team)
        log.append((np.array(u, dtype=float), bool(acted)))
        return u, acted

    FleetPlant.advance = adv
    if log is not None:
        safety.filter_velocity = logged
    try:
        yield
    finally:
        FleetPlant.advance, safety.filter_velocity = advance, fv


def perturbed_run(sc, kick_m=0.0, vehicle=1, noise_m=0.0, seed=0, log=None):
    """Return the batch run of ``sc`` perturbed as the module docstring says."""
    from uuv_bringup.sim.batch import simulate

    with _patched(kick_m, vehicle, noise_m, seed, log):
        return simulate(sc)


def compare(a, b) -> dict:
    """Return where run ``b`` departs from run ``a``: first differing event per vehicle, growth."""
    ev = (a.event != b.event) | (a.broadcast != b.broadcast)
    first = [(i + 1, float(a.t[int(np.argmax(ev[:, i]))])) for i in range(ev.shape[1])
             if ev[:, i].any()]
    d = np.abs(a.eta[..., :2] - b.eta[..., :2]).max(axis=(1, 2))
    growth = {f'{thr:g}': (float(a.t[int(np.argmax(d > thr))]) if (d > thr).any() else None)
              for thr in (1e-10, 1e-8, 1e-6)}
    return {'differing': first, 'first_above_m': growth,
            'max_position_difference_m': float(d.max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='path_sensitivity', description=__doc__.splitlines()[1])
    ap.add_argument('--cases', required=True, help='comma-separated: ' + ', '.join(CASES))
    ap.add_argument('--duration', type=float, default=120.0)
    ap.add_argument('--kick', type=float, default=0.0, help='m, once at t = 1 s')
    ap.add_argument('--vehicle', type=int, default=4, help='the vehicle kicked (1-based)')
    ap.add_argument('--noise', type=float, default=0.0, help='m per step, every vehicle')
    ap.add_argument('--seeds', default='1', help='comma-separated noise seeds')
    a = ap.parse_args(argv)
    cases = a.cases.split(',')
    bad = [c for c in cases if c not in CASES]
    if bad or not (a.kick or a.noise) or a.kick < 0 or a.noise < 0:
        print(f'path_sensitivity: --cases from {", ".join(CASES)}; --kick or --noise > 0')
        return 2
    for case in cases:
        name, announced, safety = CASES[case]
        sc = variant(name, announced, safety, a.duration,
                     'harsh' if case.endswith('_harsh') else None)
        if not 1 <= a.vehicle <= sc.n_vehicles:
            print(f'path_sensitivity: --vehicle = {a.vehicle}: allowed 1..{sc.n_vehicles}')
            return 2
        la, lb = ([], []) if a.kick else (None, None)
        clean = perturbed_run(sc, log=la)
        for seed in ([0] if a.kick else [int(s) for s in a.seeds.split(',')]):
            run = perturbed_run(sc, a.kick, a.vehicle, a.noise, seed, lb)
            r = compare(clean, run)
            how = (f'kick {a.kick:g} m to uuv_{a.vehicle}' if a.kick
                   else f'noise {a.noise:g} m, seed {seed}')
            line = (f'{case} ({how}): differing events (vehicle, first t s) '
                    f'{r["differing"] or "none"}; position difference first above '
                    f'{r["first_above_m"]} (s); max '
                    f'{r["max_position_difference_m"]:.3g} m')
            if lb is not None and la:
                du = max(float(np.abs(x[0] - y[0]).max()) for x, y in zip(la, lb))
                flags = sum(x[1] != y[1] for x, y in zip(la, lb))
                line += (f'; safety filter: {len(la)} calls, outputs within {du:.2g} m/s, '
                         f'{flags} flags differ')
            print(line, flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
