"""
Holes in the per-sample streams of a bag: samples missing between their neighbours' stamps.

Odometry and acceleration carry one message per sample, stamped t_k = k * sample_period (the
plant's clock); a bag that lost some (a recorder whose history overflowed in real time, issue
21) shows a gap of more than one period. Found from the stamps alone, so it works on any bag;
the period is the most common difference between consecutive stamps.

The event streams (wrench, echoes, triggers, the network's) have no period: what did not reach
the bag is counted against what their publishers report at their end (:func:`message_loss`,
the launcher after a run; docs/faults.md, "Stalls").
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from uuv_msgs_py import names

__all__ = ['period_ns', 'stream_holes', 'bag_holes', 'holes_line', 'published_counts',
           'message_loss', 'loss_line']


def period_ns(stamps: Sequence[int]) -> int | None:
    """Return the most common positive step between consecutive stamps (None: fewer than 2)."""
    steps = Counter(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
    return steps.most_common(1)[0][0] if steps else None


def stream_holes(stamps: Sequence[int], dt_ns: int | None = None) -> tuple[int, list]:
    """
    Return (samples missing, [(from_s, to_s), ...]) of one stream's sorted stamps (ns).

    A hole spans the stamps of the missing samples, from the first to the last one missing.
    """
    dt = dt_ns or period_ns(stamps)
    if not dt:
        return 0, []
    lost, spans = 0, []
    for a, b in zip(stamps, stamps[1:]):
        gap = int(round((b - a) / dt)) - 1
        if gap > 0:
            lost += gap
            spans.append(((a + dt) * 1e-9, (b - dt) * 1e-9))
    return lost, spans


def bag_holes(times: Mapping[str, Sequence[int]]) -> dict[str, dict]:
    """Return topic -> {'lost': n, 'holes': [[from_s, to_s], ...]} of the streams with holes."""
    out = {}
    for topic, stamps in sorted(times.items()):
        if not topic.endswith(('/' + names.ODOM, '/' + names.ACCEL, '/' + names.IMU)):
            continue
        lost, spans = stream_holes(sorted(stamps))
        if lost:
            out[topic] = {'lost': lost, 'holes': [[round(a, 6), round(b, 6)] for a, b in spans]}
    return out


def holes_line(holes: Mapping[str, dict]) -> str:
    """Return the one line that says which streams have holes ('' if none)."""
    if not holes:
        return ''
    parts = []
    for topic, h in holes.items():
        first = h['holes'][0]
        more = f' and {len(h["holes"]) - 1} more' if len(h['holes']) > 1 else ''
        parts.append(f'{topic} {h["lost"]} samples missing (t = {first[0]:.3f}..{first[1]:.3f} s'
                     f'{more})')
    return 'incomplete bag: ' + '; '.join(parts)


PER_SAMPLE = (names.ODOM, names.ACCEL, names.IMU, names.POSE_GT)
"""The plant's streams of one message per sample, stamped k * sample_period, k = 0, 1, ..."""
INDEXED = {names.TRIGGER: 'event_index', names.BROADCAST_TRIGGER: 'seq'}
"""Event streams whose messages carry their 1-based number (cdr.TRIGGER_KEYS, BROADCAST_KEYS)."""


def published_counts(reports: Iterable[Mapping]) -> dict[str, int]:
    """
    Return topic -> messages published, from the nodes' JSON reports written at their end.

    ``published`` of the plant, controllers and reference, and of the acoustic channel (under
    the plant's ``channel``: its inboxes and /channel/log). A node without a report (killed)
    counts nothing.
    """
    out: dict[str, int] = {}
    for rep in reports:
        for topic, n in (rep.get('published') or {}).items():
            out[topic] = out.get(topic, 0) + int(n)
        channel = rep.get('channel') if isinstance(rep.get('channel'), dict) else {}
        for topic, n in (channel.get('published') or {}).items():  # the plant's channel node
            out[topic] = out.get(topic, 0) + int(n)
    return out


def _runs(ks: Sequence[int]) -> list[tuple[int, int]]:
    """Return the maximal runs (first, last) of consecutive integers in sorted ``ks``."""
    runs: list[list[int]] = []
    for k in ks:
        if runs and k == runs[-1][1] + 1:
            runs[-1][1] = k
        else:
            runs.append([k, k])
    return [(a, b) for a, b in runs]


def _sample_holes(stamps: Sequence[int], published: int, dt: int) -> list:
    """Return [[from_s, to_s], ...]: the stamps of the samples k < ``published`` not in the bag."""
    kept = {int(round(t / dt)) for t in stamps}
    missing = [k for k in range(published) if k not in kept]
    return [[round(a * dt * 1e-9, 6), round(b * dt * 1e-9, 6)] for a, b in _runs(missing)]


def _index_of(data: bytes, key: str) -> int | None:
    from uuv_bringup.record.metadata import jazzy_typestore

    try:
        msg = jazzy_typestore().deserialize_cdr(data, 'diagnostic_msgs/msg/DiagnosticArray')
        return int({v.key: v.value for v in msg.status[0].values}[key])
    except Exception:  # noqa: B902 - corrupt bytes: no number to place it by
        return None


def _between(numbered: Mapping[int, int], published: int, end_s: float) -> list:
    """Return [[after_s, before_s], ...]: the kept neighbours of each run of missing numbers."""
    missing = [k for k in range(1, published + 1) if k not in numbered]
    out = []
    for a, b in _runs(missing):
        after = numbered[a - 1] * 1e-9 if a - 1 in numbered else 0.0
        before = numbered[b + 1] * 1e-9 if b + 1 in numbered else end_s
        out.append([round(after, 6), round(before, 6)])
    return out


def _numbered(raw, topic: str) -> dict[int, int]:
    """Return number -> stamp (ns) of an indexed stream's messages in the bag."""
    key = INDEXED[topic.rsplit('/', 1)[-1]]
    out = {}
    for data, t in zip(raw.data.get(topic, []), raw.times.get(topic, [])):
        k = _index_of(data, key)
        if k is not None:
            out[k] = t
    return out


def _wrench_spans(raw, topic: str, published: int, lost: int, end_s: float) -> dict:
    """Place a vehicle's missing wrenches by its triggers (one of each per event, same stamp)."""
    trigger = topic[:-len(names.WRENCH)] + names.TRIGGER
    numbered = _numbered(raw, trigger)
    kept = set(raw.times.get(topic, []))
    at = sorted(t for t in numbered.values() if t not in kept)
    out = {'at': [round(t * 1e-9, 6) for t in at]}
    if lost > len(at):  # the rest among the events whose trigger was lost too
        out['between'] = _between(numbered, published, end_s) if numbered else None
    return out


def message_loss(bag: Path, published: Mapping[str, int], written: Mapping[str, int],
                 end_s: float) -> dict[str, dict]:
    """
    Return topic -> {published, in_bag, lost, and where} of each recorded stream that lost any.

    ``written``: the recorder's counts (its report); the bag is read only for the streams
    short of their publishers' counts. Where: per-sample streams ``holes`` (the stamps of the
    missing samples, s); numbered streams (triggers) ``between`` (the stamps of the kept
    neighbours of each run of missing ones; ``end_s`` the mission end); wrenches ``at`` (the
    stamps of their vehicle's kept triggers without a wrench) and ``between``; other event
    streams ``between: None`` (nothing in them to place a missing message by).
    """
    from uuv_bringup.record import read_bag

    short = {t: p for t, p in published.items() if t in written and p > written[t]}
    if not short:
        return {}
    wanted = set(short) | {t[:-len(names.WRENCH)] + names.TRIGGER for t in short
                           if t.endswith('/' + names.WRENCH)}
    raw = read_bag(bag, lambda t: t in wanted)
    out = {}
    for topic, p in sorted(short.items()):
        stamps = sorted(raw.times.get(topic, []))
        lost = p - len(stamps)
        if lost <= 0:
            continue
        entry: dict = {'published': p, 'in_bag': len(stamps), 'lost': lost}
        leaf = topic.rsplit('/', 1)[-1]
        dt = period_ns(stamps)
        if leaf in PER_SAMPLE and dt:
            entry['holes'] = _sample_holes(stamps, p, dt)
        elif leaf in INDEXED:
            entry['between'] = _between(_numbered(raw, topic), p, end_s)
        elif leaf == names.WRENCH:
            entry.update(_wrench_spans(raw, topic, p, lost, end_s))
        else:
            entry['between'] = None
        out[topic] = entry
    return out


def _first_s(entry: Mapping) -> float | None:
    spans = entry.get('holes') or entry.get('between') or [[t] for t in entry.get('at') or []]
    return min((s[0] for s in spans), default=None)


def loss_line(loss: Mapping[str, dict]) -> str:
    """Return ``N messages missing in K stream(s) from t = T s (topic n, ...)`` ('' if none)."""
    if not loss:
        return ''
    total = sum(v['lost'] for v in loss.values())
    firsts = [f for f in map(_first_s, loss.values()) if f is not None]
    since = f' from t = {min(firsts):.3f} s' if firsts else ''
    each = ', '.join(f'{t} {v["lost"]} of {v["published"]}' for t, v in loss.items())
    return f'{total} messages missing in {len(loss)} stream(s){since} ({each})'
