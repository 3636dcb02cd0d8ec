"""
Benchmarks of the fleet simulator, measured in one run and printed as one table.

The driver: the options, the table of sections (one module each), the JSON output. What each
section measures and how: docs/speed.md, "What the bench measures".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import sys
import tempfile

from uuv_bringup.bench import (base_code, batch_core, dds, graph, live_view, mission_length,
                               multi_host, real_time, soak, steps, trigger)
from uuv_bringup.bench.common import loadavg, machine_info, Section
from uuv_bringup.bench.report import print_table, targets

SECTIONS: tuple[Section, ...] = (
    graph.SECTION, steps.SECTION, trigger.SECTION, batch_core.SECTION, dds.SECTION,
    real_time.SECTION, mission_length.SECTION, soak.SECTION, live_view.SECTION,
    multi_host.SECTION,
)
"""Every section, in the table's order (which is also the order they run in)."""
KEYS = tuple(s.key for s in SECTIONS)


def _epilog() -> str:
    width = max(len(k) for k in KEYS)
    lines = ["sections, in the table's order (--only SECTION runs one; repeatable):"]
    lines += [f'  {k:>2}. {s.key:<{width}}  {s.about}' for k, s in enumerate(SECTIONS, 1)]
    named = [s.key for s in SECTIONS if s.named_in_quick]
    lines += [f'--quick runs {" and ".join(named)} only if --only names them. Targets are '
              'reported,', 'never asserted; the load average at start and end is printed.']
    return '\n'.join(lines)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Return the options (``--help`` lists the sections from :data:`SECTIONS`)."""
    p = argparse.ArgumentParser(prog='bench.py', description=__doc__.split('\n\n')[0].strip(),
                                epilog=_epilog(),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--json', type=Path, help='write every figure to this JSON file')
    p.add_argument('--quick', action='store_true', help='a short run (1 s graphs, small batch)')
    p.add_argument(
        '--profile',
        action='store_true',
        help='py-spy the plant and a controller during the N = 3 run',
    )
    p.add_argument(
        '--only',
        action='append',
        choices=KEYS,
        metavar='SECTION',
        help=f'run only this section (repeatable): {", ".join(KEYS)}',
    )
    p.add_argument('--base', default=base_code.DEFAULT_BASE, metavar='REV',
                   help='graph: the commit whose code runs beside the new code, interleaved '
                   f'(default {base_code.DEFAULT_BASE}, main when issue 25 began; none: '
                   'the new code alone)')
    p.add_argument('--vehicles', type=int, nargs='+', metavar='N',
                   help='graph and real_time: only these team sizes of the table (graph 1, 3, '
                   '10, 30; real_time 3, 10, 30 composed)')
    p.add_argument('--mode', choices=graph.MODES, action='append',
                   help='graph: only this mode (repeatable; default and compose unless named; '
                   'separate: --separate, one process per controller)')
    p.add_argument('--reps', type=int, metavar='R', help='graph: runs of each code (default 3)')
    p.add_argument('--rt-seconds', type=float, metavar='S',
                   help="real_time: seconds of each run (default 300, issue 25's Done-when)")
    # A section's child processes (batch_core, dds) run this module with these.
    p.add_argument('--batch-worker', nargs=2, metavar=('N', 'S'), help=argparse.SUPPRESS)
    p.add_argument('--pong', action='store_true', help=argparse.SUPPRESS)
    p.add_argument('--ping', type=int, metavar='COUNT', help=argparse.SUPPRESS)
    return p.parse_args(argv)


def _graph_settings(settings: dict, ns: argparse.Namespace) -> None:
    """Apply ``--base``, ``--vehicles``, ``--mode`` and ``--reps`` to the graph's settings."""
    settings['base'] = None if ns.base.lower() == 'none' else ns.base
    if ns.vehicles:
        settings['runs'] = [r for r in settings['runs'] if r[0] in ns.vehicles]
    if ns.mode:
        settings['modes'] = tuple(m for m in graph.MODES if m in ns.mode)
        settings.pop('only', None)
    if ns.reps:
        settings['reps'] = max(1, ns.reps)


def measure(ns: argparse.Namespace) -> dict:
    """Run the sections asked for, in the table's order; return every figure."""
    named = set(ns.only or ())
    res: dict = {'quick': ns.quick, 'machine': machine_info()}
    work = Path(tempfile.mkdtemp(prefix='uuv_bench_'))
    try:
        for section in SECTIONS:
            if named and section.key not in named:
                continue
            if ns.quick and section.named_in_quick and section.key not in named:
                continue  # not in the --quick default
            settings = dict(section.quick if ns.quick else section.full)
            if section.key == 'graph':
                _graph_settings(settings, ns)
            if section.key == 'real_time' and not ns.quick:
                if ns.vehicles:
                    settings['runs'] = [r for r in settings['runs'] if r[0] in ns.vehicles]
                if ns.rt_seconds:
                    settings['seconds'] = ns.rt_seconds
            res[section.key] = section.run(settings, work)
        if ns.profile:
            res['profile'] = graph.run_profiled(ns.quick, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    res['machine']['loadavg_end'] = loadavg()
    res['targets'] = targets(res)
    return res


def main(argv: list[str] | None = None) -> int:
    """Run the bench; exit 1 if a section failed (its row says why)."""
    ns = parse_args(argv)
    if ns.batch_worker:
        return batch_core.worker_main(int(ns.batch_worker[0]), float(ns.batch_worker[1]))
    if ns.pong:
        return dds.pong_main()
    if ns.ping:
        return dds.ping_main(ns.ping)
    res = measure(ns)
    print_table(res, SECTIONS)
    if ns.json:
        ns.json.parent.mkdir(parents=True, exist_ok=True)
        ns.json.write_text(json.dumps(res, indent=1))
    failed = [s.key for s in SECTIONS if s.key in res and s.failed(res[s.key])]
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
