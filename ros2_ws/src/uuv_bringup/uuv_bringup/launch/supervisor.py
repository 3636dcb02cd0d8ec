"""
The one supervisor of ``run_fleet.py``: runs launch plans (launch.plan) for every role.

It starts a plan's nodes in order, watches them, stops them (the nodes, then the recorder,
the viewer last; the recorder drained at a normal end), reaps them and moves the run's work
folder into its run folder. SIGINT/SIGTERM to the launcher become a flag that stops every node
(exit 130 / 143). A plan with a plant ends when the plant ends; another when all its nodes
have ended. docs/faults.md tells what each ending says.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import shutil
import signal
import time
from typing import Any, Callable, Mapping

from uuv_bringup.launch import runinfo
from uuv_bringup.launch.children import Child, drain, END_STOP_TIMEOUT_S, reap, stop
from uuv_bringup.launch.children import STOP_TIMEOUT_S
from uuv_bringup.launch.plan import LaunchPlan
from uuv_bringup.launch.runfolder import move_into
from uuv_node_runtime.dds_shm import remove_zombie_segments
from uuv_node_runtime.status import ExitCode

__all__ = ['Supervisor', 'Outcome', 'POLL_S']

POLL_S = 0.05
"""How often (wall s) the supervisor looks at its nodes."""
_LATE = ('recorder', 'viewer')  # stopped after the nodes they record or show


@dataclass
class Outcome:
    """How the run of a plan ended."""

    reason: str
    """``done`` (the plant, or every node, ended), ``signal``, ``foreign`` (another run's
    publisher was seen), ``failed`` (a write failed: the bag, or a node on a full disk),
    ``recorder`` (the recorder died during the mission)."""
    children: list[Child]
    signal: int | None = None
    foreign: tuple[Child, dict] | None = None
    died: dict[str, str] = field(default_factory=dict)
    """Node name -> how it ended badly (a plan with a plant: every node but the plant)."""
    plant_code: int | None = None

    @property
    def signal_status(self) -> int:
        return ExitCode.INTERRUPTED if self.signal == signal.SIGINT else ExitCode.TERMINATED

    def first_failure(self) -> int:
        """Return the first non-zero exit status of the plan's nodes (0 if none)."""
        return next((c.proc.returncode for c in self.children if c.proc.returncode != 0), 0)

    def child(self, role: str) -> Child | None:
        return next((c for c in self.children if c.role == role), None)


class Supervisor:
    """
    Run plans within one ``with`` block: signals swapped on entry, everything reaped on exit.

    ``work``: the run's work folder, moved into ``out`` on exit (``out`` may be set later;
    ``replace_out``: an existing ``out`` is removed first, as ``--overwrite`` allowed).
    """

    def __init__(self, work: Path, out: Path, say: Callable[..., Any],
                 replace_out: bool = False) -> None:
        self.work, self.out, self.say, self.replace_out = work, out, say, replace_out
        self.children: list[Child] = []
        self.signal: int | None = None
        self._old: dict = {}

    def _on_signal(self, signum, _frame) -> None:
        self.signal = signum

    def __enter__(self) -> Supervisor:
        self._old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *_exc) -> None:
        try:
            stop([c for c in self.children if c.role == 'viewer'])
            reap(self.children)
            remove_zombie_segments()  # what the nodes' os._exit left in /dev/shm
        finally:
            for s, h in self._old.items():
                signal.signal(s, h)
            if self.replace_out and self.out.exists():  # checked at the start: a run folder
                shutil.rmtree(self.out, ignore_errors=True)
            move_into(self.work, self.out)

    def start(self, plan: LaunchPlan,
              on_status: Mapping[str, Callable[[dict], Any]] | None = None) -> list[Child]:
        """Start the nodes of ``plan`` in order; ``on_status``: role -> status line handler."""
        started = []
        for spec in plan.nodes:
            c = Child(spec.name, spec.module, dict(spec.params), dict(spec.env),
                      self.work / 'logs', namespace=spec.namespace,
                      on_status=(on_status or {}).get(spec.role), pre_args=list(spec.args),
                      role=spec.role, nice=spec.nice)
            self.children.append(c)
            started.append(c)
        refused = [c.name for c in started if c.nice_refused]
        if refused:
            self.say(f'run_fleet: note: {", ".join(refused)} at normal priority (raising it '
                     'needs root or CAP_SYS_NICE): real time may lag under load')
        return started

    def _stop_all(self, timeout: float, first: Child | None = None) -> None:
        """Stop every node (``first`` first), then the recorder; the viewer stays to the end."""
        nodes = [c for c in self.children if c.role not in _LATE and c is not first]
        stop(([first] if first is not None else []) + nodes, timeout)
        recorders = [c for c in self.children if c.role == 'recorder']
        if recorders:
            stop(recorders, timeout)

    def _failed(self, children: list[Child], plant: Child, died: dict[str, str]) -> bool:
        """
        Note which nodes ended before the plant; return True if a write failed.

        Nothing is said here: the run's summary says each abnormal end once, on one line.
        """
        for c in children:
            if (c is not plant and c.poll() not in (None, ExitCode.FOREIGN_PUBLISHER)
                    and c.name not in died):
                died[c.name] = c.why()
        recorder = next((c for c in children if c.role == 'recorder'), None)
        return (recorder is not None and 'bag_failed' in recorder.events) or any(
            c.poll() == ExitCode.DISK_FULL for c in children if c is not plant)

    def _watch(self, children: list[Child], plant: Child | None, o: Outcome) -> str:
        running = ((lambda: plant.poll() is None) if plant is not None
                   else (lambda: any(c.poll() is None for c in children)))
        while running():
            if self.signal is not None:
                return 'signal'
            o.foreign = runinfo.foreign_event(children)
            if o.foreign is not None:
                return 'foreign'
            if plant is not None and self._failed(children, plant, o.died):
                return 'failed'
            if plant is not None and any(c.role == 'recorder' and c.poll() is not None
                                         for c in children):
                return 'recorder'  # it died: the mission stops at once (exit 3)
            time.sleep(POLL_S)
        # The plant ended as the signal came (a terminal's Ctrl-C reaches every node).
        return 'signal' if plant is not None and self.signal is not None else 'done'

    def watch(self, children: list[Child]) -> Outcome:
        """Watch ``children`` (a started plan) to their end, stop them, return how it ended."""
        plant = next((c for c in children if c.role == 'plant'), None)
        o = Outcome('done', children)
        o.reason = self._watch(children, plant, o)
        if o.reason == 'signal':
            o.signal = self.signal
            self.say(f'run_fleet: {signal.Signals(self.signal).name} received, stopping every '
                     'node')
            self._stop_all(STOP_TIMEOUT_S, plant)
            if plant is not None:
                plant.finish_output(1.0)
            return o
        if o.reason != 'done':
            if o.reason == 'failed':
                self.say('run_fleet: a write failed (see below), stopping every node')
            self._stop_all(END_STOP_TIMEOUT_S, plant)
            o.plant_code = plant.proc.returncode if plant is not None else None
        elif plant is not None:
            o.plant_code = plant.wait(1.0)
            plant.finish_output(1.0)
            if 'recorder_dead' in plant.events:  # declared dead by the plant: not drained
                for c in children:
                    if c.role == 'recorder' and c.poll() is None:
                        c.proc.kill()
                        c.proc.wait()
            # A normal end: nodes write their reports on the way out; with many processes on
            # few cores that can take longer than the 2 s an interrupt allows. The recorder
            # first takes what is still queued for it (children.drain: it may lag the plant).
            stop([c for c in children if c.role not in _LATE and c is not plant],
                 END_STOP_TIMEOUT_S)
            for c in children:
                if c.role == 'recorder':
                    drain(c)
        for c in children:
            c.finish_output()
        o.foreign = o.foreign or runinfo.foreign_event(children)
        if plant is not None and o.foreign is None:
            self._ended_badly(children, plant, o.died)
        return o

    def _ended_badly(self, children: list[Child], plant: Child, died: dict[str, str]) -> None:
        for c in children:
            if (c.poll() is not None and c is not plant and c.name not in died
                    and c.proc.returncode not in (ExitCode.OK, -signal.SIGINT,
                                                  ExitCode.INTERRUPTED)):
                died[c.name] = c.why()  # said by the summary, once
