"""
The life of a node process, written once: build, spin (or run), stop, report, exit status.

* :class:`ExecutorKind`: the executor every node spins. ``UUV_EXECUTOR=events``
  (default) is rclpy's EventsExecutor (rclpy.experimental, a C++ event queue):
  measured several times less CPU per callback than the pure-Python
  SingleThreadedExecutor, which rebuilds its wait set on every spin
  (scripts/bench.py). Its timers are unreliable under use_sim_time, so no node
  uses timers: nodes spin :func:`spin_until_shutdown`, a plain loop with an
  optional wall-clock hook. ``UUV_EXECUTOR=single`` selects the classic executor.
* :func:`run_node`: init, build (bad input: one line, exit 2), spin or run until
  the end or a signal, then ``finish`` each node (reports, files) with further
  signals ignored, shut down, and print the one-line cause of a failure last.
* A full disk (ENOSPC, EDQUOT) is a failure like any other, not a crash: a node whose
  report, log or output cannot be written ends with :attr:`ExitCode.DISK_FULL` and one
  line naming the file (:func:`write_failure`), never a traceback; every node's ``finish``
  is still attempted, and a stderr that cannot be written itself is given up silently
  (the exit status still says it).
* A run's processes carry its identifier (``UUV_RUN_ID``): :func:`run_node` starts rclpy in
  the run's enclave (:mod:`.runguard`), so that other runs and tools in the domain can be
  told from this one; a second publisher on a stream a node subscribes ends it with
  :attr:`ExitCode.FOREIGN_PUBLISHER` (the node's :class:`~uuv_node_runtime.runguard.StreamGuard`).

A node's main needs the exit statuses and status lines (:mod:`.status`, free of ROS) and its
parameters (:mod:`.parameters`) too: their names are importable from here as well.
"""

from __future__ import annotations

import enum
import os
from pathlib import Path
import signal
import sys
import time
import traceback
from typing import Any, Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future

from . import dds_profile, runguard
from .parameters import declare_parameters, Param, ParameterError
from .status import (emit, ExitCode, is_disk_full, parse_status, say, status_word,
                     write_failure)

__all__ = [
    'Param',
    'ParameterError',
    'declare_parameters',
    'ExitCode',
    'ExecutorKind',
    'NodeFailure',
    'make_executor',
    'spin_until_shutdown',
    'spin_for',
    'wait_for_readers',
    'run_node',
    'emit',
    'parse_status',
    'ignore_further_signals',
    'stopped_by_shutdown',
    'status_word',
    'is_disk_full',
    'write_failure',
    'say',
]


class ExecutorKind(enum.Enum):
    """Which rclpy executor the nodes spin (``UUV_EXECUTOR``)."""

    EVENTS = 'events'
    SINGLE = 'single'

    @classmethod
    def from_environment(cls) -> 'ExecutorKind':
        word = os.environ.get('UUV_EXECUTOR', cls.EVENTS.value)
        try:
            return cls(word)
        except ValueError:
            allowed = ', '.join(k.value for k in cls)
            raise ValueError(f'UUV_EXECUTOR = {word!r}: allowed {allowed}') from None

    def make(self) -> Executor:
        if self is ExecutorKind.EVENTS:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=rclpy.get_default_context())
        return SingleThreadedExecutor()


def make_executor(kind: ExecutorKind | None = None) -> Executor:
    """Return the executor of ``kind`` (default: from ``UUV_EXECUTOR``)."""
    return (kind or ExecutorKind.from_environment()).make()


class NodeFailure(Exception):
    """Raised by a node's run function to end the process with ``code`` and a one-line cause."""

    def __init__(self, code: ExitCode, cause: str) -> None:
        super().__init__(cause)
        self.code = code


def spin_until_shutdown(
    nodes,
    every_s: float = 0.1,
    hook: Callable[[], None] | None = None,
    executor: Executor | None = None,
) -> None:
    """Spin ``nodes`` until rclpy shuts down (a signal); call ``hook`` every ``every_s`` (wall)."""
    ex = executor or make_executor()
    for node in nodes:
        ex.add_node(node)
    next_hook = 0.0
    while rclpy.ok():
        spin_for(ex, max(0.0, next_hook - time.monotonic()) if hook is not None else every_s)
        if hook is not None and time.monotonic() >= next_hook:
            hook()
            next_hook = time.monotonic() + every_s


def spin_for(ex: Executor, seconds: float) -> None:
    """
    Run every callback that becomes ready within ``seconds`` (wall), then return.

    One call into the executor for all of them (``spin_until_future_complete`` on a future
    that never completes), rather than a Python loop of ``spin_once``, one message each
    (docs/speed.md, round six: that loop's share of a process taking a message per vehicle).
    """
    ex.spin_until_future_complete(Future(), timeout_sec=seconds)


def wait_for_readers(node, deadline: float,
                     skip: Callable[[str], bool] | None = None) -> list[str]:
    """
    Wait until every reliable reader has every message ``node`` published, or ``deadline``.

    ``deadline``: on ``time.monotonic()``. ``skip(topic)``: publishers not waited for. Returns
    the topics whose readers had not acknowledged everything by then. Fast DDS's readers
    acknowledge at the writers' heartbeat (3 s; measured: about 2.7 s at the end of a mission),
    and a reader whose process died unannounced holds the wait until its lease ends (20 s).
    """
    late = []
    for pub in node.publishers:
        if skip is not None and skip(pub.topic_name):
            continue
        left = max(0.0, deadline - time.monotonic())
        if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            late.append(pub.topic_name)
    return late


def ignore_further_signals() -> None:
    """
    From here on ignore SIGINT/SIGTERM.

    A node that is already stopping writes its report and closes its files
    without a second signal cutting that short (rclpy's handler raises
    KeyboardInterrupt after shutting the context down). A second signal that
    arrives while this runs (a stopped process resumed with two SIGINTs pending:
    the launcher's and its supervisor's) raises there once; it is the same stop.
    """
    while True:
        try:
            for s in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s, signal.SIG_IGN)
            return
        except KeyboardInterrupt:
            continue


def stopped_by_shutdown(err: BaseException) -> bool:
    """
    Return True if ``err`` is rclpy saying the context was shut down under it (a signal).

    Once a signal has shut the context down, a wait in ``spin_once`` may also fail in
    rclpy's C++ binding with a bare RuntimeError ("Unable to convert call argument '0'").
    """
    return not rclpy.ok() and (
        isinstance(err, (KeyboardInterrupt, RuntimeError))
        or 'context' in str(err).lower()
        or type(err).__name__ in ('RCLError', 'ExternalShutdownException')
    )


def _finish_all(nodes, finish, code: ExitCode, name: str) -> tuple[ExitCode, list[str]]:
    """
    Run ``finish(node, code)`` for every node; return the exit code and the failures' lines.

    A failure of one node's finish does not skip the others'. An OSError's line names the
    node's ``report_path`` when the error itself names no file. A full disk makes the code
    DISK_FULL; another write error makes an OK code FAILURE; a NodeFailure sets its code
    unless the run had already failed otherwise.
    """
    lines: list[str] = []
    for node in nodes:
        try:
            finish(node, code)
        except NodeFailure as err:
            lines.append(f'{name}: {err}')
            if err.code == ExitCode.DISK_FULL or code in (
                    ExitCode.OK, ExitCode.INTERRUPTED, ExitCode.TERMINATED):
                code = err.code
        except OSError as err:
            # A write error names no file; every node of this project keeps its report's.
            report = getattr(node, 'report_path', '')
            lines.append(f'{name}: {write_failure(err, f"its report {report}".strip())}')
            if is_disk_full(err):
                code = ExitCode.DISK_FULL
            elif code == ExitCode.OK:
                code = ExitCode.FAILURE
    return code, lines


PROFILE_ENV = 'UUV_CPROFILE'
"""Measurement setting: a folder; every node process then runs under cProfile from its nodes'
construction to its end and writes ``<name>-<pid>.prof`` there (``python -m pstats``)."""


def _profiler():
    """Return a running cProfile.Profile when ``UUV_CPROFILE`` names a folder, else None."""
    if not os.environ.get(PROFILE_ENV):
        return None
    import cProfile
    prof = cProfile.Profile()
    prof.enable()
    return prof


def _dump_profile(prof, name: str) -> None:
    """Write the profile of this process (``_profiler``) into the ``UUV_CPROFILE`` folder."""
    if prof is None:
        return
    prof.disable()
    folder = Path(os.environ[PROFILE_ENV])
    try:
        folder.mkdir(parents=True, exist_ok=True)
        prof.dump_stats(str(folder / f'{name.replace("/", "_")}-{os.getpid()}.prof'))
    except OSError as err:
        say(f'{name}: the profile was not written: {err}')


def run_node(
    make: Callable[[], Any],
    name: str,
    bad_input: tuple[type[BaseException], ...],
    finish: Callable[[Any, ExitCode], None],
    args=None,
    run: Callable[[Sequence[Any], Executor], ExitCode | None] | None = None,
    on_signal: ExitCode = ExitCode.OK,
    exit_process: bool = True,
) -> int:
    """
    Return the life of a node process; returns its exit status.

    * ``make()`` builds the node (or a list of nodes); an exception of
      ``bad_input`` is bad input: one line ``<name>: <reason>``, exit 2.
    * ``run(nodes, executor)`` runs the process's work and returns its exit code
      (None: OK); by default the nodes spin until a signal. It may raise
      :class:`NodeFailure` to end with a code and a one-line cause.
    * ``on_signal``: the exit code when SIGINT/SIGTERM ends the run (spinning
      nodes are stopped by the launcher this way, so OK by default).
    * ``finish(node, code)`` runs for each node with signals ignored, every one of them even
      if one fails. An OSError it raises (a report that cannot be written) is one line
      (:func:`write_failure`) and, on a full disk, exit :attr:`ExitCode.DISK_FULL`; a
      :class:`NodeFailure` it raises sets the code and the cause, as one from ``run`` does.
    * An OSError of a full disk raised by ``run`` is exit DISK_FULL with one line, no
      traceback (any other unexpected error keeps its traceback, then one line).
    * A failure's one-line cause is the last line written to stderr.
    * ``exit_process``: once every ``finish`` has run (reports written, files closed) the
      process ends at once with the exit status (``os._exit``), without tearing the DDS
      participant down. Measured: about one node exit in a hundred hung in that teardown
      (rclpy/Fast DDS, after the report was written; the launcher killed it after 15 s and
      failed the run), so a node's life ends where its work does. False: tear down and
      return (for a caller that is not the process's entry point).
    """
    bad_input = (*bad_input, ParameterError)
    try:
        args = runguard.init_args(args)  # the run's enclave (UUV_RUN_ID)
        dds_profile.apply()  # a participant lease longer than any tolerated stall
    except ValueError as err:
        say(f'{name}: {err}')
        return int(ExitCode.BAD_INPUT)
    rclpy.init(args=args)
    nodes: list[Any] = []
    code: ExitCode = on_signal
    cause = ''
    profiler = None
    try:
        try:
            built = make()
        except bad_input as err:
            say(f'{name}: {err}')
            code = ExitCode.BAD_INPUT
            return int(code)
        nodes = list(built) if isinstance(built, (list, tuple)) else [built]
        profiler = _profiler()
        ex = make_executor()
        if run is None:
            spin_until_shutdown(nodes, executor=ex)  # returns only once a signal stopped rclpy
            code = on_signal
        else:
            for node in nodes:
                ex.add_node(node)
            code = ExitCode(run(nodes, ex) or ExitCode.OK)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = on_signal
    except NodeFailure as err:
        code, cause = err.code, f'{name}: {err}'
    except Exception as err:  # rclpy raises on publish once a signal has shut the context down
        if stopped_by_shutdown(err):
            code = on_signal
        elif is_disk_full(err):
            code, cause = ExitCode.DISK_FULL, f'{name}: {write_failure(err)}'
        else:
            try:
                traceback.print_exc()
            except (OSError, ValueError):
                pass
            code, cause = ExitCode.FAILURE, f'{name}: failed: {type(err).__name__}: {err}'
    finally:
        try:
            ignore_further_signals()
        except KeyboardInterrupt:  # raised before the call got into its own loop
            ignore_further_signals()
        code, late = _finish_all(nodes, finish, code, name)
        _dump_profile(profiler, name)
        for line in late + ([cause] if cause else []):
            say(line)
        if exit_process:
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(int(code))
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return int(code)
