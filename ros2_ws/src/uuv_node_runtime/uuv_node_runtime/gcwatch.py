"""
The garbage collector's pauses in this process: how many, the longest, their sum (wall s).

A collection stops the interpreter; in real time a long one delays the next sample. The
plant starts a :class:`GcWatch` at its mission start and reports ``summary()``
(docs/speed.md, round four, says what they measured).
"""

from __future__ import annotations

import gc
import time

__all__ = ['GcWatch']


class GcWatch:
    """Times every collection (``gc.callbacks``) from :meth:`start` to :meth:`stop`."""

    def __init__(self) -> None:
        self.count = [0, 0, 0]  # per generation
        self.longest_s = [0.0, 0.0, 0.0]
        self.total_s = 0.0
        self._t0 = 0.0

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == 'start':
            self._t0 = time.perf_counter()
            return
        dt = time.perf_counter() - self._t0
        g = min(int(info.get('generation', 0)), 2)
        self.count[g] += 1
        self.longest_s[g] = max(self.longest_s[g], dt)
        self.total_s += dt

    def start(self) -> None:
        if self._on_gc not in gc.callbacks:
            gc.callbacks.append(self._on_gc)

    def stop(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)

    def summary(self) -> dict:
        """Return the collections and the longest pause (ms) per generation, and their sum (ms)."""
        return {'collections': list(self.count),
                'longest_ms': [round(1e3 * s, 3) for s in self.longest_s],
                'total_ms': round(1e3 * self.total_s, 3)}
