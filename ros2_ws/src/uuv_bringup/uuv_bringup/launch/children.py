"""
The node processes a launcher starts: one :class:`Child` each, its output read by a thread.

Started and stopped by the one supervisor of ``run_fleet.py`` (uuv_bringup.launch.supervisor), for
every role: the whole graph, the plant host's part of it, the controllers of a host that joins.
Every child gets SIGTERM if the launcher itself dies (PR_SET_PDEATHSIG), so no orphans remain.
"""

from __future__ import annotations

from collections import deque
import ctypes
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from uuv_node_runtime.status import parse_status

__all__ = ['Child', 'stop', 'reap', 'drain', 'STOP_TIMEOUT_S', 'END_STOP_TIMEOUT_S', 'TAIL_LINES']

STOP_TIMEOUT_S = 2.0
"""Each stop phase (nodes, then recorder) waits this long before SIGKILL: all gone within 5 s."""
END_STOP_TIMEOUT_S = 15.0
"""At the normal end of a mission, how long each stop phase waits before SIGKILL."""
TAIL_LINES = 50
"""Lines of each node's output (status lines aside) the launcher keeps in memory."""


def _niceness(pid: int) -> int | None:
    try:
        return os.getpriority(os.PRIO_PROCESS, pid)
    except OSError:  # already gone
        return None


def _pdeathsig():
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _start_hook(nice: int):
    """Return what the child runs before exec: PR_SET_PDEATHSIG, then ``nice`` if allowed."""
    def hook() -> None:
        _pdeathsig()
        if nice:
            try:
                os.nice(nice)
            except OSError:  # no CAP_SYS_NICE: the run goes on at 0 (Child.nice_refused)
                pass
    return hook


def _write_all(f, data: bytes) -> None:
    """Write ``data`` to the unbuffered file ``f`` whole (a short write is continued)."""
    view = memoryview(data)
    while view:
        n = f.write(view)
        if not n:
            raise OSError(0, 'write made no progress')
        view = view[n:]


class Child:
    """
    One node process; its stdout and stderr (one pipe) are read by a thread of the launcher.

    Each line goes to ``log_path`` (a line that cannot be written, e.g. on a full disk, is
    counted in :attr:`lost_lines`, and a marker says where lines are missing once writing
    works again), non-status lines into :attr:`tail`, status lines (JSON) into
    :attr:`events` by event name and to ``on_status``.
    """

    def __init__(
        self,
        name: str,
        module: str,
        params: dict,
        env: dict,
        logdir: Path,
        namespace: str | None = None,
        on_status=None,
        pre_args: list[str] | None = None,
        role: str = '',
        nice: int = 0,
    ) -> None:
        self.name = name
        self.role = role  # what it is to the supervisor (launch.plan.ROLES)
        self.killed_after_s: float | None = None
        args = [sys.executable, '-m', module, *(pre_args or []), '--ros-args']
        if namespace:
            args += ['-r', f'__ns:={namespace}']
        for k, v in params.items():
            if isinstance(v, bool):
                v = 'true' if v else 'false'
            args += ['-p', f'{k}:={v}']
        self.log_path = logdir / f'{name.strip("/").replace("/", "_")}.log'
        self.log = open(self.log_path, 'wb', buffering=0)
        self.tail: deque[str] = deque(maxlen=TAIL_LINES)
        self.events: dict[str, dict] = {}
        self.log_error: OSError | None = None
        self.lost_lines = 0
        self._missing = 0  # lines lost since the last one written
        self._on_status = on_status
        self.proc = subprocess.Popen(
            args,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=_start_hook(nice),
        )
        self.nice_refused = bool(nice) and _niceness(self.proc.pid) != nice
        self._reader = threading.Thread(target=self._pump, name=f'{name} output', daemon=True)
        self._reader.start()

    def _pump(self) -> None:
        for raw in self.proc.stdout:
            self._log(raw)
            line = raw.decode('utf-8', 'replace').strip()
            if not line:
                continue
            status = parse_status(line)
            if status is None:
                self.tail.append(line)
                continue
            self.events[status['event']] = status
            if self._on_status is not None:
                self._on_status(status)

    def _log(self, data: bytes) -> None:
        if self._missing:
            why = self.log_error.strerror if self.log_error else 'write error'
            data = f'[run_fleet: {self._missing} line(s) lost here: {why}]\n'.encode() + data
        try:
            _write_all(self.log, data)
        except (OSError, ValueError) as err:  # ValueError: the log was closed (the very end)
            if self.log_error is None and isinstance(err, OSError):
                self.log_error = err
            self._missing += 1
            self.lost_lines += 1
            return
        self._missing = 0

    def finish_output(self, timeout: float = 2.0) -> None:
        """Wait (up to ``timeout``) until every line the process wrote has been read."""
        self._reader.join(timeout)

    def poll(self):
        return self.proc.poll()

    def interrupt(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.killed_after_s = timeout
            self.proc.kill()
            return self.proc.wait()

    def why(self) -> str:
        """Return how this child ended: its status and its last log line (one line)."""
        code = self.proc.returncode
        if self.killed_after_s is not None:
            head = f'killed after {self.killed_after_s:.1f} s without exiting on SIGINT'
        else:
            head = f'status {code}'
        cause = self.last_error()
        return f'{head}: {cause}' if cause else head

    def last_error(self) -> str:
        """Return the last line the process wrote, status lines aside ('' if none)."""
        if self.proc.poll() is not None:
            self.finish_output(0.5)  # an ended process: its last lines may still be in the pipe
        return self.tail[-1] if self.tail else ''


def stop(children: list[Child], timeout: float = STOP_TIMEOUT_S) -> None:
    """Interrupt ``children`` (SIGINT), then wait for them; SIGKILL after ``timeout``."""
    for c in children:
        c.interrupt()
    deadline = time.monotonic() + timeout
    for c in children:
        c.wait(max(0.1, deadline - time.monotonic()))


def reap(children: list[Child]) -> None:
    """Kill what still runs of ``children``, read the rest of their output, close their logs."""
    for c in children:
        if c.poll() is None:
            c.proc.kill()
            c.proc.wait()
        c.finish_output()
        c.log.close()


def drain(recorder: Child, timeout: float = END_STOP_TIMEOUT_S) -> None:
    """
    End the recorder at the normal end of a mission: it takes what is still queued, then closes.

    SIGUSR1 (uuv_bringup.record.recorder_node.DRAIN_SIGNAL), then up to ``timeout`` for it to exit;
    after that SIGINT, as :func:`stop` (which a user's interrupt uses: no draining).
    """
    if recorder.proc.poll() is None:
        recorder.proc.send_signal(signal.SIGUSR1)
    try:
        recorder.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        stop([recorder])
