"""
Analyse fleet bags offline: per-vehicle tracking, triggering and effort metrics, figures.

    python scripts/analyze_bag.py BAG [BAG ...] [--json FILE] [--plots DIR] [--tolerance M]

BAG is a rosbag2 folder (metadata.yaml + .mcap) or an .mcap file written by
the fleet recorder. Prints a table per bag; ``--json`` writes the metrics (structure:
docs/analysis.md), ``--plots`` the PNG figures (uuv_bringup.analysis.figures).
``--tolerance`` is the settling tolerance on the planar position error, in m (default 0.1).

Exit status: 0 success, 2 a problem you can fix (missing or unreadable bag,
bad option, unwritable output), reported as one line ``analyze_bag: ...`` on
stderr; 130 interrupted. A bag whose per-sample streams (odom, accel) have holes (gaps in
their stamps, uuv_bringup.analysis.holes) is said so, one line per bag, before the table; so is
the loss a real-time run counted against its publishers (``custom_data.lost_messages``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import time

from uuv_bringup.analysis.text import report_table

PROG = 'analyze_bag'


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage block
        raise _UsageError(
            f'{message}; usage: {PROG} BAG [BAG ...] [--json FILE] [--plots DIR] [--tolerance M]'
        )


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f'{text!r} is not allowed; allowed a finite number > 0 (m)'
        )
    return value


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description='Metrics and figures of fleet bags (rosbag2, MCAP).')
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folder or .mcap file')
    p.add_argument('--json', metavar='FILE', help='write the metrics as JSON to FILE')
    p.add_argument('--plots', metavar='DIR', help='write PNG figures into DIR (created)')
    p.add_argument(
        '--tolerance',
        metavar='M',
        type=_tolerance,
        default=None,
        help='settling tolerance on the planar position error (m, default 0.1)',
    )
    return p


def _holes(bag: str) -> str:
    """Return the line naming the holes of ``bag``'s per-sample streams ('' if none)."""
    from uuv_bringup.analysis.holes import bag_holes, holes_line
    from uuv_bringup.record import read_bag

    raw = read_bag(bag, lambda t: t.endswith(('/odom', '/accel', '/imu')))
    return holes_line(bag_holes(raw.times))


def _counted_loss(bag: str) -> str:
    """Return the line of the loss the run counted (custom_data.lost_messages; '' if none)."""
    from uuv_bringup.analysis.holes import loss_line
    from uuv_bringup.record.metadata import custom_data

    try:
        loss = json.loads(custom_data(bag).get('lost_messages', '{}'))
    except ValueError:  # not JSON: a bag written by something else
        return ''
    return loss_line(loss) if isinstance(loss, dict) else ''


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
    except _UsageError as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    from uuv_bringup.analysis.bag_analysis import (
        analyze_bags, BagError, DEFAULT_TOLERANCE_M, report
    )

    tol = DEFAULT_TOLERANCE_M if args.tolerance is None else args.tolerance
    t0 = time.perf_counter()
    try:
        analyses = analyze_bags(args.bags, tol)
    except BagError as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130
    for bag in args.bags:  # said before any metric computed over them
        line = _holes(bag)
        if line:
            print(f'{PROG}: {bag}: {line}; the metrics below are over the samples present')
        line = _counted_loss(bag)
        if line:
            print(f'{PROG}: {bag}: the run counted {line} against its publishers '
                  '(metadata.yaml custom_data.lost_messages)')
    result = report(analyses, tol)
    t_analysis = time.perf_counter() - t0
    print(report_table(result))
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(result, indent=1) + '\n')
        except OSError as err:
            print(
                f'{PROG}: --json {args.json}: cannot write ({err.strerror}); '
                f'allowed a writable file path',
                file=sys.stderr,
            )
            return 2
        print(f'\nmetrics written to {args.json}')
    if args.plots:
        from uuv_bringup.analysis.figures import make_figures

        t1 = time.perf_counter()
        try:
            files = make_figures(analyses, args.plots, tol)
        except OSError as err:
            print(
                f'{PROG}: --plots {args.plots}: cannot write ({err.strerror}); '
                f'allowed a writable folder',
                file=sys.stderr,
            )
            return 2
        print(
            f'{len(files)} figures written to {args.plots} ({time.perf_counter() - t1:.1f} s): '
            + ', '.join(p.name for p in files)
        )
    print(f'analysis {t_analysis:.2f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
