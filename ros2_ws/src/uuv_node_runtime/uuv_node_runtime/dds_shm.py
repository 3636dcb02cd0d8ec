"""
Fast DDS shared-memory segments left behind by processes that are gone.

Every Fast DDS participant maps a segment ``/dev/shm/fastrtps_<16 hex>`` and holds an
exclusive ``flock`` on its ``_el`` file while it lives; a process that ends without destroying
its participant (``os._exit``, a kill) leaves both behind, about 0.5 MB each (13 segments a
3-vehicle run). :func:`remove_zombie_segments` removes the segments whose lock nobody holds,
as Fast DDS's own ``fastdds shm clean`` does; the launcher calls it when a run ends.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import re

__all__ = ['SHM_DIR', 'remove_zombie_segments']

SHM_DIR = Path('/dev/shm')
_LOCK = re.compile(r'^fastrtps_[0-9a-z]{16}_el$')


def _held(lock: Path) -> bool:
    """Return True if a live process holds ``lock`` (or it cannot be opened)."""
    try:
        with open(lock, 'ab') as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    return False


def remove_zombie_segments(folder: Path = SHM_DIR) -> int:
    """Remove the segments of ``folder`` whose ``_el`` lock no process holds; return how many."""
    try:
        names = os.listdir(folder)
    except OSError:
        return 0
    removed = 0
    for name in names:
        if not _LOCK.match(name) or _held(folder / name):
            continue
        for path in (folder / name[:-3], folder / name):
            try:
                path.unlink()
            except OSError:
                pass
        removed += 1
    return removed
