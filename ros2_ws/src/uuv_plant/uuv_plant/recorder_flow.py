"""
The plant's side of the flow control: in lockstep it runs at most a window ahead of the recorder.

The recorder reports on ``/recorder/taken`` the newest sample it has written of every
per-sample stream (uuv_bringup.record.flow). Before publishing sample k, the plant waits while
k is more than :data:`DEFAULT_WINDOW` samples past it: well inside the readers' history
(uuv_msgs_py.qos.DEPTH, 1000), so a paused recorder pauses the mission and loses nothing. At
the end the plant waits for the recorder to have taken the last sample. A recorder heard from
by no message (not even its heartbeat) for ``recorder_timeout_s`` wall seconds is declared
dead: exit 3 (DEAD_NODE) and one line naming it and the last sample it took. Real time never
waits (the wall clock paces it), but the silence is watched the same. Off with
``record: false`` (``--no-record``).
"""

from __future__ import annotations

import time

from sensor_msgs.msg import TimeReference
from uuv_msgs_py import cdr, names, qos
from uuv_node_runtime.lifecycle import emit, ExitCode, NodeFailure

__all__ = ['DEFAULT_WINDOW', 'DEFAULT_TIMEOUT_S', 'RecorderFlow']

DEFAULT_WINDOW = 100
"""Samples the plant may run ahead of what the recorder has taken (1 s at 100 Hz; the
readers keep 1000)."""
DEFAULT_TIMEOUT_S = 60.0
"""Wall seconds of silence after which the recorder is declared dead (``--recorder-timeout``)."""


class RecorderFlow:
    """What the recorder has taken (``taken_ns``) and the plant's waits for it."""

    def __init__(self, node, enabled: bool, dt_ns: int, window: int = DEFAULT_WINDOW,
                 timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        self.enabled = enabled
        self.dt_ns, self.window, self.timeout_s = dt_ns, int(window), float(timeout_s)
        self.taken_ns = -1
        self.last_heard = time.monotonic()
        self.waits = 0  # samples that waited for the recorder
        self.waited_s = 0.0  # wall seconds spent waiting
        self.longest_wait_s = 0.0
        if enabled:
            node.create_subscription(TimeReference, names.RECORDER_TAKEN, self._on_taken,
                                     qos.CONTROL, raw=True)

    def _on_taken(self, data: bytes) -> None:
        """Take a serialized TimeReference: the stamp taken, time_ref sec 1 if none yet."""
        self.last_heard = time.monotonic()
        t, ref, _ = cdr.sync_from_cdr(data)
        if ref < 1_000_000_000:  # time_ref sec 1: nothing taken yet
            self.taken_ns = max(self.taken_ns, t)

    def start(self) -> None:
        """Start counting the silence now (wall): the mission starts."""
        self.last_heard = time.monotonic()

    def check_silence(self, t_s: float) -> None:
        """Raise the end of the run (exit 3) if the recorder has been silent too long."""
        if not self.enabled:
            return
        silent = time.monotonic() - self.last_heard
        if silent > self.timeout_s:
            took = ('nothing yet' if self.taken_ns < 0
                    else f'the last sample it took t = {self.taken_ns * 1e-9:.3f} s')
            emit('recorder_dead', t_s=round(t_s, 6), silent_s=round(silent, 3),
                 taken_s=None if self.taken_ns < 0 else self.taken_ns * 1e-9)
            raise NodeFailure(ExitCode.DEAD_NODE, (
                f'/recorder silent for {silent:.0f} s (recorder_timeout_s '
                f'{self.timeout_s:g}) at t = {t_s:.3f} s ({took}): declared dead, the '
                'mission stops'))

    def wait(self, ex, k: int) -> None:
        """Spin until the recorder is within the window of sample ``k`` (lockstep)."""
        self._wait_until(ex, k, (k - self.window) * self.dt_ns)

    def wait_all(self, ex, k: int) -> None:
        """Spin until the recorder has taken sample ``k`` (the last one, at the end)."""
        self._wait_until(ex, k, k * self.dt_ns)

    def _wait_until(self, ex, k: int, need_ns: int) -> None:
        if not self.enabled or self.taken_ns >= need_ns:
            return
        t0 = time.monotonic()
        self.waits += 1
        while self.taken_ns < need_ns:
            ex.spin_once(timeout_sec=0.05)
            self.check_silence(k * self.dt_ns * 1e-9)
        waited = time.monotonic() - t0
        self.waited_s += waited
        self.longest_wait_s = max(self.longest_wait_s, waited)

    def report(self) -> dict:
        """Return the flow control's figures for the plant's report."""
        return {'enabled': self.enabled, 'window_samples': self.window,
                'recorder_timeout_s': self.timeout_s,
                'taken_s': None if self.taken_ns < 0 else self.taken_ns * 1e-9,
                'waits': self.waits, 'waited_s': round(self.waited_s, 3),
                'longest_wait_s': round(self.longest_wait_s, 3)}
