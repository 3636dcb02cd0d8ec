"""
Are two lockstep bags the same, message for message on every topic? Base code against new.

``python -m uuv_bringup.bench.bag_equal [--base REV] [--vehicles N] [--duration S]
[--compose]`` runs the same lockstep mission (recording on) with the base commit's code (a git
worktree, :mod:`.base_code`) and with the new code, then compares the bags: per topic, the
sequence of decoded messages, every field (the recorder's receive times are not compared;
/mission/config differs in its run id and commit only, which are blanked). ``A.mcap B.mcap``
compares two bags. Exit 0 if identical, 1 if not (the differing topics are listed), 2 for
bad input.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path
import re
import subprocess
import sys
import tempfile

from uuv_bringup.bench import base_code
from uuv_bringup.bench.common import fleet_cmd
from uuv_bringup.launch.plan import COMPOSE_FROM_VEHICLES, composed

_RUN_ID = re.compile(r'"id": "[0-9]{8}-[0-9]{6}-[0-9a-f]+"')
_COMMIT = re.compile(r'"git_commit": "[^"]*"')


def messages(bag: Path) -> dict[str, list[str]]:
    """
    Topic -> its messages, decoded (every field; floats exactly), in the bag's order.

    Decoded, not raw: rclpy leaves the CDR padding bytes of a message object uninitialised,
    so two equal messages may differ in their bytes. /mission/config's run id and commit are
    blanked.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[str]] = collections.defaultdict(list)
    with open(bag, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=False):
            text = repr(decoded)
            if channel.topic == '/mission/config':
                text = _COMMIT.sub('"git_commit": ""', _RUN_ID.sub('"id": ""', text))
            out[channel.topic].append(text)
    return out


def compare(a: Path, b: Path) -> tuple[bool, list[str]]:
    """(identical?, one line per topic that differs), and a last line with the counts."""
    ma, mb = messages(a), messages(b)
    lines = [f'{t}: only in {a if t in ma else b}' for t in sorted(set(ma) ^ set(mb))]
    for t in sorted(set(ma) & set(mb)):
        if ma[t] != mb[t]:
            diff = sum(x != y for x, y in zip(ma[t], mb[t]))
            lines.append(f'{t}: {len(ma[t])} against {len(mb[t])} messages, {diff} differ')
    total = sum(len(v) for v in ma.values())
    same = not lines
    lines.append(f'{len(ma)} topics, {total} messages: ' + ('identical' if same else 'DIFFERENT'))
    return same, lines


def _record(code: base_code.Code, ns: argparse.Namespace, out: Path) -> Path:
    extra = ['--compose'] if ns.compose else []
    cmd = fleet_cmd(ns.vehicles, ns.duration, out, extra)
    proc = subprocess.run(cmd, cwd=code.root, env=code.env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bag_equal: the {code.label} code's run failed (exit "
                         f'{proc.returncode}): {proc.stdout.strip().splitlines()[-1:]}')
    return next(out.glob('*.mcap'))


def main(argv: list[str] | None = None) -> int:
    """Compare two bags, or record the base's and the new code's and compare them."""
    p = argparse.ArgumentParser(prog='bag_equal', description=__doc__.split('\n\n')[0].strip())
    p.add_argument('bags', nargs='*', type=Path, help='two bags to compare (else: record them)')
    p.add_argument('--base', default=base_code.DEFAULT_BASE, metavar='REV')
    p.add_argument('--vehicles', type=int, default=3)
    p.add_argument('--duration', type=float, default=20.0, help='simulated s')
    p.add_argument('--compose', action='store_true', help='composed controllers')
    p.add_argument('--keep', type=Path, metavar='DIR', help='record into DIR/base, DIR/new')
    ns = p.parse_args(argv)
    if ns.bags and len(ns.bags) != 2:
        print('bag_equal: give two bags, or none to record them', file=sys.stderr)
        return 2
    if ns.bags:
        same, lines = compare(*ns.bags)
    else:
        with tempfile.TemporaryDirectory(prefix='uuv_bag_equal_') as tmp:
            work = Path(tmp) if ns.keep is None else ns.keep.resolve()
            base = base_code.base_code(ns.base, work)
            if isinstance(base, str):
                print(f'bag_equal: {base}', file=sys.stderr)
                return 2
            try:
                bags = [_record(c, ns, work / c.label) for c in (base, base_code.new_code())]
                same, lines = compare(*bags)
            finally:
                base_code.remove(base)
        mode = ('composed' if ns.compose else 'one process per controller' if not composed(
            ns.vehicles, None) else 'the base one process per controller, the new composed '
            f'(its default from {COMPOSE_FROM_VEHICLES} vehicles)')
        print(f'lockstep, {ns.vehicles} vehicles, {ns.duration:g} s, {mode}: base {base.commit} '
              'against the new code')
    print('\n'.join(lines))
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())
