"""
Process wake-ups and CPU per sample of a running graph, per node kind (plant, controller, ...).

Read from /proc while the mission runs: every thread's ``voluntary_ctxt_switches`` (a thread
that blocked and was woken: the wake-ups), ``nonvoluntary_ctxt_switches`` (preempted) and
``schedstat`` (CPU ns on the core, ns runnable but waiting for one). /proc/PID/status counts
the main thread only, so the sampler sums /proc/PID/task/*/ (Fast DDS's receive and event
threads do most of the waking). Rates over the mission (first reading after "mission
started" to the last before the process ended) divided by samples per wall s (RTF x 100 Hz).
"""

from __future__ import annotations

import collections
import os
from pathlib import Path
import threading
import time

from uuv_bringup.bench.common import process_tree

EVERY_S = 0.5
"""Period of the readings, wall s (each reads every thread's status of the tree)."""
KINDS = (
    ('uuv_plant.plant_node', 'plant'),
    ('--composed', 'controllers (composed)'),
    ('uuv_ft_controller.controller_node', 'controller'),
    ('recorder_node', 'recorder'),
    ('reference_node', 'reference'),
    ('launch.launcher', 'launcher'),
)
"""Cmdline mark -> node kind (first match)."""
MIN_WINDOW_S = 0.1
"""A process read over a shorter window than this (wall s) has no figures."""
FIELDS = ('wakeups', 'preempted', 'cpu_ns', 'wait_ns')


def kind_of(cmdline: str) -> str:
    """Return the node kind of a process's command line (``other`` if none matches)."""
    for mark, kind in KINDS:
        if mark in cmdline:
            return kind
    return 'other'


def read_process(pid: int) -> dict[int, tuple[int, int, int, int]] | None:
    """Per thread of ``pid``: (wake-ups, preemptions, CPU ns, run-queue wait ns)."""
    try:
        tids = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return None
    out = {}
    for tid in tids:
        base = f'/proc/{pid}/task/{tid}'
        vol = invol = 0
        try:
            with open(base + '/status') as f:
                for line in f:
                    if line.startswith('voluntary_ctxt_switches'):
                        vol = int(line.split()[1])
                    elif line.startswith('nonvoluntary_ctxt_switches'):
                        invol = int(line.split()[1])
            run_ns, wait_ns, _ = Path(base + '/schedstat').read_text().split()
        except (OSError, ValueError):
            continue
        out[int(tid)] = (vol, invol, int(run_ns), int(wait_ns))
    return out


def _thread_name(pid: int, tid: int) -> str:
    try:
        return Path(f'/proc/{pid}/task/{tid}/comm').read_text().strip()
    except OSError:
        return '?'


class WakeSampler(threading.Thread):
    """
    Reads :func:`read_process` for every process below ``root`` every ``EVERY_S`` once started.

    ``begin()`` marks the mission's start (no reading before it), ``stop()`` its last sample
    (a last reading; the end-of-mission delivery is not counted); ``per_sample(rtf)`` gives
    the per-kind figures per sample.
    """

    def __init__(self, root: int) -> None:
        super().__init__(daemon=True)
        self.root = root
        self.first: dict[int, tuple[float, dict]] = {}  # pid -> (time, per-thread readings)
        self.last: dict[int, tuple[float, dict]] = {}
        self.kind: dict[int, str] = {}
        self.comm: dict[int, str] = {}  # tid -> thread name
        self._go = threading.Event()
        self._stop_evt = threading.Event()

    def begin(self) -> None:
        self._go.set()

    def run(self) -> None:
        self._go.wait()
        while not self._stop_evt.is_set():
            self._read()
            self._stop_evt.wait(EVERY_S)

    def _read(self) -> None:
        now = time.monotonic()
        for pid in process_tree(self.root):
            if pid not in self.kind:
                try:
                    cmd = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ')
                except OSError:
                    continue
                self.kind[pid] = kind_of(cmd.decode(errors='replace'))
            got = read_process(pid)
            if got is None:
                continue
            for tid in got:
                if tid not in self.comm:
                    self.comm[tid] = _thread_name(pid, tid)
            self.first.setdefault(pid, (now, got))
            kept = self.last.get(pid, (now, {}))[1]  # a thread that ended keeps its last
            self.last[pid] = (now, {**kept, **got})

    def stop(self) -> None:
        """Stop; once begun, take a last reading now (at the mission's last sample)."""
        if self._stop_evt.is_set():
            return
        begun = self._go.is_set()
        self._stop_evt.set()
        self._go.set()
        self.join(3.0)
        if begun:
            self._read()

    def per_sample(self, rtf: float | None, rate_hz: float = 100.0) -> dict:
        """
        Per node kind: processes, wake-ups, preemptions, CPU us and run-queue wait us per sample.

        Each process's rate over its own readings (first to last; a thread started between
        them counts from zero), summed per kind, divided by the samples per wall s (``rtf`` x
        ``rate_hz``). Empty without two readings or an RTF.
        """
        if not rtf or rtf <= 0:
            return {}
        samples_per_s = rtf * rate_hz
        out: dict = collections.defaultdict(lambda: dict.fromkeys(('processes', *FIELDS), 0.0))
        threads: dict = collections.defaultdict(collections.Counter)  # kind -> name -> wake-ups
        for pid, (t1, v1) in self.last.items():
            t0, v0 = self.first[pid]
            if t1 - t0 < MIN_WINDOW_S:
                continue
            row = out[self.kind.get(pid, 'other')]
            row['processes'] += 1
            for tid, now in v1.items():
                then = v0.get(tid, (0, 0, 0, 0))
                for name, a, b in zip(FIELDS, then, now):
                    row[name] += (b - a) / (t1 - t0) / samples_per_s
                threads[self.kind.get(pid, 'other')][self.comm.get(tid, '?')] += (
                    (now[0] - then[0]) / (t1 - t0) / samples_per_s)
        res = {}
        for kind, row in out.items():
            res[kind] = {
                'processes': int(row['processes']),
                'wakeups': round(row['wakeups'], 2),
                'preempted': round(row['preempted'], 2),
                'cpu_us': round(row['cpu_ns'] * 1e-3, 1),
                'wait_us': round(row['wait_ns'] * 1e-3, 1),
                'threads': {t: round(v, 2) for t, v in threads[kind].most_common(4) if v > 0.05},
            }
        return res


def totals(kinds: dict) -> dict:
    """Sum of the per-kind figures (launcher and other included)."""
    keys = ('wakeups', 'preempted', 'cpu_us', 'wait_us')
    return {k: round(sum(r[k] for r in kinds.values()), 2) for k in keys}
