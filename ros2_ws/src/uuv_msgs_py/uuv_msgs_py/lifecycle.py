"""
The life of a node process, written once: build, spin (or run), stop, report, exit status.

* :class:`ExitCode`: the exit statuses of every node process and of the launcher.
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
* :func:`emit` / :func:`parse_status`: nodes report progress to the launcher as
  one JSON object per stdout line, not prose.
* A run's processes carry its identifier (``UUV_RUN_ID``): :func:`run_node` starts rclpy in
  the run's enclave (uuv_msgs_py.runguard), so that other runs and tools in the domain can be
  told from this one; a second publisher on a stream a node subscribes ends it with
  :attr:`ExitCode.FOREIGN_PUBLISHER` (the node's :class:`~uuv_msgs_py.runguard.StreamGuard`).
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import errno
import json
import math
import os
import signal
import sys
import time
import traceback
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor

from . import runguard

__all__ = [
    'Param',
    'ParameterError',
    'declare_parameters',
    'ExitCode',
    'ExecutorKind',
    'NodeFailure',
    'make_executor',
    'spin_until_shutdown',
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


class ExitCode(enum.IntEnum):
    """Exit statuses of the node processes and of run_fleet.py."""

    OK = 0
    FAILURE = 1
    """Anything else; the last stderr line names the cause."""
    BAD_INPUT = 2
    """Bad input (scenario, option, parameter): nothing started."""
    DEAD_CONTROLLER = 3
    """The mission ran to its end, but a controller died (its vehicle got zero thrust)."""
    NOT_READY = 4
    """The plant gave up waiting for the readiness hand-shake."""
    DISK_FULL = 5
    """A write failed on a full disk (or quota): the bag, a report or a log; one line names it."""
    FOREIGN_PUBLISHER = 6
    """A publisher (or participant) not of this run on the fleet's topics: the run is aborted,
    its bag marked suspect; one line names the topic and the foreign endpoint."""
    INTERRUPTED = 130
    """SIGINT."""
    TERMINATED = 143
    """SIGTERM."""


class ParameterError(ValueError):
    """A ROS parameter is refused: one line naming it, its value and what is allowed (exit 2)."""


@dataclass(frozen=True)
class Param:
    """
    A read-only ROS parameter of a node, declared with a descriptor so that rclpy validates it.

    ``lo``/``hi``: the range (inclusive) rclpy enforces at declare time, from the type of
    ``default`` (an integer or a floating-point range); ``positive``: also refuse 0 and
    non-finite values (rclpy ranges are closed). ``allowed`` ends the one-line error.
    """

    name: str
    default: Any
    description: str
    allowed: str = ''
    lo: float | None = None
    hi: float | None = None
    positive: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=True)
        if self.lo is not None or self.hi is not None:
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                raise TypeError(f'parameter {self.name}: a range needs a numeric default')
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                                step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo),
                                                             to_value=float(self.hi), step=0.0)]
        return d


def declare_parameters(node, params) -> dict[str, Any]:
    """
    Declare ``params`` (:class:`Param`) on ``node`` and return their values by name.

    A value out of range, of the wrong type or not positive raises :class:`ParameterError`
    with one line: ``parameter NAME = VALUE: allowed ALLOWED``.
    """
    out: dict[str, Any] = {}
    for p in params:
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterTypeException as err:
            why = ' '.join(str(err).split())
            allowed = f'{type(p.default).__name__} {p.allowed}'.rstrip()
            raise ParameterError(
                f'parameter {p.name}: wrong type ({why}); allowed {allowed}') from None
        except InvalidParameterValueException:
            # Out of the descriptor's range. The refused parameter is left undeclared, so
            # declaring it without the range reads the value given, for the message.
            plain = ParameterDescriptor(description=p.description, read_only=True)
            value = node.declare_parameter(p.name, p.default, plain).value
            raise ParameterError(f'parameter {p.name} = {value}: allowed {p.allowed}') from None
        if p.positive and not (value > 0 and math.isfinite(value)):
            raise ParameterError(f'parameter {p.name} = {value}: allowed {p.allowed}')
        out[p.name] = value
    return out


def status_word(code: int) -> str:
    """Return the ``status`` a node report gives for an exit code."""
    return {
        ExitCode.OK: 'completed',
        ExitCode.DEAD_CONTROLLER: 'completed',
        ExitCode.NOT_READY: 'not_ready',
        ExitCode.INTERRUPTED: 'interrupted',
        ExitCode.TERMINATED: 'interrupted',
        ExitCode.BAD_INPUT: 'bad_input',
        ExitCode.DISK_FULL: 'disk_full',
        ExitCode.FOREIGN_PUBLISHER: 'foreign_publisher',
    }.get(code, 'failed')


DISK_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)
"""The errno values of a full disk: no space left, disk quota exceeded."""


def is_disk_full(err: BaseException) -> bool:
    """Return True if ``err`` is an OSError saying the disk (or the user's quota) is full."""
    return isinstance(err, OSError) and err.errno in DISK_FULL_ERRNOS


def write_failure(err: OSError, what: str = '') -> str:
    """
    Return the one-line cause of a failed write: ``disk full: cannot write FILE (reason)``.

    ``what`` names what was being written (e.g. ``its report``) when ``err`` has no file
    name; anything but a full disk reads ``write failed: ...``.
    """
    head = 'disk full' if is_disk_full(err) else 'write failed'
    target = err.filename if err.filename is not None else what
    reason = err.strerror or type(err).__name__
    return f'{head}: cannot write {target} ({reason})' if target else f'{head} ({reason})'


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


def emit(event: str, **fields: Any) -> None:
    """
    One structured status line on stdout for the launcher: ``{"event": ..., ...}``.

    Written with one ``write`` (line and newline together): the launcher reads a node's
    stdout and stderr from one pipe, and a line is never split by a line of the other.
    """
    sys.stdout.write(json.dumps({'event': event, **fields}) + '\n')
    sys.stdout.flush()


def say(line: str) -> None:
    """Write ``line`` to stderr in one write; give up silently if stderr cannot be written."""
    try:
        sys.stderr.write(line + '\n')
        sys.stderr.flush()
    except (OSError, ValueError):  # a full disk under a redirected stderr, a closed pipe
        pass


def parse_status(line: str) -> dict | None:
    """Return the object of a line written by :func:`emit`, or None for any other line."""
    line = line.strip()
    if not line.startswith('{'):
        return None
    try:
        obj = json.loads(line)
    except ValueError:
        return None
    return obj if isinstance(obj, dict) and 'event' in obj else None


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
        ex.spin_once(timeout_sec=every_s)
        if hook is not None and time.monotonic() >= next_hook:
            hook()
            next_hook = time.monotonic() + every_s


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
    KeyboardInterrupt after shutting the context down).
    """
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)


def stopped_by_shutdown(err: BaseException) -> bool:
    """Return True if ``err`` is rclpy saying the context was shut down under it (a signal)."""
    return not rclpy.ok() and (
        isinstance(err, (KeyboardInterrupt,))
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
    except ValueError as err:
        say(f'{name}: {err}')
        return int(ExitCode.BAD_INPUT)
    rclpy.init(args=args)
    nodes: list[Any] = []
    code: ExitCode = on_signal
    cause = ''
    try:
        try:
            built = make()
        except bad_input as err:
            say(f'{name}: {err}')
            code = ExitCode.BAD_INPUT
            return int(code)
        nodes = list(built) if isinstance(built, (list, tuple)) else [built]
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
        ignore_further_signals()
        code, late = _finish_all(nodes, finish, code, name)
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
