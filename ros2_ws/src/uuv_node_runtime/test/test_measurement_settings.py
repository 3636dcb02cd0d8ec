"""The node runtime's measurement settings: the cProfile hook and the collector's pauses."""

from __future__ import annotations

import gc
import pstats

from uuv_node_runtime import lifecycle
from uuv_node_runtime.gcwatch import GcWatch


def test_no_profile_unless_asked(monkeypatch):
    monkeypatch.delenv(lifecycle.PROFILE_ENV, raising=False)
    assert lifecycle._profiler() is None
    lifecycle._dump_profile(None, 'plant')  # nothing to write


def test_the_profile_is_written_where_asked(monkeypatch, tmp_path):
    monkeypatch.setenv(lifecycle.PROFILE_ENV, str(tmp_path / 'prof'))
    prof = lifecycle._profiler()
    sum(i * i for i in range(1000))
    lifecycle._dump_profile(prof, 'uuv_1/controller')
    (path,) = (tmp_path / 'prof').glob('uuv_1_controller-*.prof')
    assert pstats.Stats(str(path)).total_calls > 0


def test_the_gc_watch_counts_collections_while_started():
    w = GcWatch()
    w.start()
    gc.collect()
    w.stop()
    gc.collect()  # not counted: stopped
    s = w.summary()
    assert s['collections'][2] == 1 and s['longest_ms'][2] >= 0.0
    assert s['total_ms'] >= s['longest_ms'][2]
