"""
How a node's abnormal end is said: one line with the signal, the simulated time, the bag.

``run_fleet: /plant killed by SIGKILL at t = 3.210 s (the last sample in the bag); bag
partial, repairable: python scripts/repair_bag.py BAG`` (issue 21). The time is the newest
odometry stamp in the bag (simulated), read from the bag as it is (a killed recorder's bag is
read as partial); what became of the bag: complete (closed), partial and repairable (with the
command), or none. A node whose end did not stop the mission (the reference) says the mission
ran on to that time; a dead controller is placed by the plant, which declared it dead at the
sample it stopped answering (lockstep; in real time after ``--ack-timeout``), and by its own
last message in the bag.
"""

from __future__ import annotations

from pathlib import Path
import re
import signal

from uuv_msgs_py import names

__all__ = ['how_it_ended', 'last_sample_s', 'bag_fate', 'when_and_bag', 'end_line',
           'declared_dead', 'controller_line']


def how_it_ended(code: int | None, killed_after_s: float | None = None) -> str:
    """Return ``killed by SIGKILL`` / ``status 1`` / ``still running`` for an exit status."""
    if code is None:
        return 'still running'
    if killed_after_s is not None:
        return f'killed by the launcher after {killed_after_s:.1f} s without exiting on SIGINT'
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'status {code}'


def last_sample_s(bag: Path | None, leaves: tuple[str, ...] = (names.ODOM, names.IMU),
                  prefix: str = '') -> float | None:
    """
    Return the newest stamp (s, simulated) in ``bag`` of the topics ``prefix.../leaf``.

    The default: the newest odometry sample. None: no such message (or no bag).
    """
    if bag is None or not bag.is_dir():
        return None
    from uuv_bringup.record import read_bag

    ends_with = tuple('/' + leaf for leaf in leaves)
    try:
        raw = read_bag(bag, lambda t: t.startswith(prefix) and t.endswith(ends_with))
    except Exception:  # noqa: B902 - an unreadable bag: no time to say, its fate says the rest
        return None
    stamps = [max(ts) for ts in raw.times.values() if ts]
    return max(stamps) * 1e-9 if stamps else None


_DECLARED = re.compile(r'(?P<node>/\S+/controller) (?P<how>.+?) for \S+ s at t=(?P<t>[0-9.]+) s: '
                       r'declared dead')
"""The plant's line (uuv_plant.plant_node._declare_dead)."""


def declared_dead(plant_log: Path | None) -> dict[str, tuple[str, float]]:
    """Return controller -> (why, t_s): what the plant's log says it declared dead, and when."""
    try:
        text = plant_log.read_text(errors='replace') if plant_log is not None else ''
    except OSError:
        return {}
    return {m['node']: (m['how'], float(m['t'])) for m in _DECLARED.finditer(text)}


def controller_line(node: str, how: str, declared: tuple[str, float] | None,
                    bag: Path | None) -> str:
    """
    Return one dead controller's part of the line: how, when, its last message in the bag.

    ``node``: ``/uuv_2/controller``; ``how``: ``killed by SIGKILL`` ('' if it still ran:
    the plant's words then).
    """
    why, t = declared if declared is not None else ('', None)
    head = f'{node} {how or why or "declared dead"}'
    when = (' (not declared dead by the plant)' if t is None
            else f', declared dead by the plant at t = {t:.3f} s')
    last = last_sample_s(bag, (names.WRENCH, names.TRIGGER, names.NAV, names.BROADCAST),
                         node[:-len('/controller')] + '/')
    mine = ('no message of it in the bag' if last is None
            else f'its last message in the bag at t = {last:.3f} s')
    return f'{head}{when} ({mine})'


def bag_fate(bag: Path | None) -> str:
    """Return what became of the bag: complete, partial and repairable (the command), none."""
    if bag is None:
        return 'no bag (--no-record)'
    if (bag / 'metadata.yaml').is_file():
        return 'bag complete'
    if bag.is_dir() and any(bag.glob('*.mcap')):
        return f'bag partial, repairable: python scripts/repair_bag.py {bag}'
    return 'no bag written'


def when_and_bag(bag: Path | None, ran_on: bool = False) -> str:
    """
    Return ``at t = 3.210 s (the last sample in the bag); bag complete``.

    ``ran_on``: the node's end did not stop the mission (``; the mission ran on to t = ...``).
    """
    t = last_sample_s(bag)
    if t is None:
        at = 'before any sample reached the bag'
    elif ran_on:
        at = f'while the mission ran on to t = {t:.3f} s (the last sample in the bag)'
    else:
        at = f'at t = {t:.3f} s (the last sample in the bag)'
    return f'{at}; {bag_fate(bag)}'


def end_line(name: str, code: int | None, bag: Path | None, cause: str = '',
             killed_after_s: float | None = None, ran_on: bool = False) -> str:
    """Return the one line of a node's abnormal end (``name`` without the leading /)."""
    why = f' ({cause})' if cause else ''
    return (f'run_fleet: /{name} {how_it_ended(code, killed_after_s)}{why} '
            f'{when_and_bag(bag, ran_on)}')
