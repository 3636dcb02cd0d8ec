"""
One acknowledgement per composed process and sample (issue 25), without ROS.

The controllers' gathering and the plant's taking of it. The graph runs of test_modes.py
(compose) and the bags' equality (docs/speed.md, bench/bag_equal.py) cover the rest.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from uuv_ft_controller.ack_batch import (AckBatch, batch_if_composed, REAL_TIME_ENV,
                                         REAL_TIME_HOLD_S)
from uuv_msgs_py import cdr
from uuv_plant.acks import take_sync

DT_NS = 10_000_000


class _Pub:
    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def publish(self, data: bytes) -> None:
        self.sent.append(data)


def _plant(n: int) -> SimpleNamespace:
    return SimpleNamespace(
        n=n, k=0, dt_ns=DT_NS, ack_stamp=[-1] * n, ack_ref=[0] * n, acknowledged=0,
        last_heard=[0.0] * n, response=SimpleNamespace(add=lambda x: None),
        _pub_wall=[[0.0] * n for _ in range(256)], ready=[False] * n,
        accel_needed=[True] * n, applied_ack=[-1] * n, bcast_claim=[0] * n, inbox_ack=[0] * n,
        sensors=None)


def test_one_message_once_every_vehicle_acknowledged():
    pub = _Pub()
    batch = AckBatch(pub, [2, 3, 5])
    stamp = 7 * DT_NS
    batch.ack(3, stamp, 0.03)
    batch.ack(2, stamp, 0.07)
    assert pub.sent == []
    batch.ack(5, stamp, 0.0)
    (msg,) = pub.sent
    got_stamp, _, source = cdr.sync_from_cdr(msg)
    assert got_stamp == stamp and source.startswith(cdr.SYNC_BATCH)
    # Each vehicle's last wrench stamp, in ns exactly as its own acknowledgement would carry it.
    own = {i: cdr.sync_from_cdr(cdr.sync_cdr(i, stamp * 1e-9, t))[1]
           for i, t in ((2, 0.07), (3, 0.03), (5, 0.0))}
    assert dict(cdr.batch_refs(source)) == own
    batch.ack(2, stamp + DT_NS, 0.07)  # the next sample starts a new gathering
    assert len(pub.sent) == 1 and batch.sent == 1


def test_the_plant_takes_a_batch_as_one_acknowledgement_per_vehicle():
    per_vehicle, batched = _plant(3), _plant(3)
    stamp, refs = 4 * DT_NS, [(1, 0.02), (2, 0.0), (3, 0.04)]
    for i, t in refs:
        take_sync(per_vehicle, i - 1, cdr.sync_cdr(i, stamp * 1e-9, t))
    take_sync(batched, 0, cdr.sync_cdr(1, stamp * 1e-9, 0.0, cdr.batch_source(refs)))
    for key in ('ack_stamp', 'ack_ref', 'acknowledged'):
        assert getattr(batched, key) == getattr(per_vehicle, key), key
    assert all(t > 0 for t in batched.last_heard)  # every vehicle of the batch was heard
    # The other sources are unchanged: a receipt is not an acknowledgement.
    take_sync(batched, 1, cdr.sync_cdr(2, 0.05, 0.0, cdr.SYNC_APPLIED))
    assert batched.applied_ack[1] == 50_000_000 and batched.acknowledged == 3


@pytest.mark.parametrize('nodes, batched, hold', [
    ([(1, True, False, True)], False, None),  # one vehicle: its own acknowledgement
    ([(1, True, False, True), (2, True, False, True)], True, math.inf),
    ([(1, True, False, True), (2, False, False, True)], False, None),  # modes mixed
    ([(1, False, False, True), (2, False, False, True)], True, REAL_TIME_HOLD_S),
    ([(1, False, False, False), (2, False, False, False)], False, None),  # no acks at all
    ([(1, True, True, True), (2, True, True, True)], False, None),  # consensus: claim first
])
def test_batched_only_composed_without_consensus(nodes, batched, hold, monkeypatch):
    monkeypatch.delenv(REAL_TIME_ENV, raising=False)
    made = [SimpleNamespace(i=i, lockstep=lock, consensus=cons, ack_samples=acks,
                            sync_pub=_Pub(), ack_batch=None)
            for i, lock, cons, acks in nodes]
    got = batch_if_composed(made)
    assert (got is not None) == batched
    assert all((n.ack_batch is got) for n in made)
    if batched:
        assert got.hold_s == hold


def _rt_batch(pub, vehicles, hold_s=1.0):
    return AckBatch(pub, vehicles, hold_s)


def test_real_time_sends_what_a_newer_sample_leaves_behind():
    """A vehicle that skipped sample k (real time): k goes out with the others at k + 1."""
    pub = _Pub()
    batch = _rt_batch(pub, [1, 2, 3])
    k = 5 * DT_NS
    batch.ack(1, k, 0.0)
    batch.ack(2, k, 0.01)
    assert pub.sent == []
    batch.ack(3, k + DT_NS, 0.0)  # uuv_3 skipped k
    (msg,) = pub.sent
    stamp, _, source = cdr.sync_from_cdr(msg)
    assert stamp == k and [i for i, _ in cdr.batch_refs(source)] == [1, 2]
    batch.ack(1, k + DT_NS, 0.0)
    batch.ack(2, k + DT_NS, 0.0)  # complete: at once
    assert len(pub.sent) == 2
    stamp, _, source = cdr.sync_from_cdr(pub.sent[1])
    assert stamp == k + DT_NS and [i for i, _ in cdr.batch_refs(source)] == [1, 2, 3]


def test_real_time_a_straggler_goes_alone_and_a_held_batch_goes_after_hold():
    pub = _Pub()
    batch = _rt_batch(pub, [1, 2, 3], hold_s=0.0)  # every acknowledgement has waited enough
    k = 9 * DT_NS
    batch.ack(2, k, 0.0)
    assert len(pub.sent) == 1  # held 0 s: out at once
    batch = _rt_batch(pub, [1, 2, 3])
    batch.ack(2, k, 0.0)
    batch.ack(1, k - DT_NS, 0.0)  # older than the one gathered: alone, the gathering kept
    stamp, _, source = cdr.sync_from_cdr(pub.sent[-1])
    assert stamp == k - DT_NS and cdr.batch_refs(source) == [(1, 0)]
    batch.flush_stale()  # 1 s not passed: kept
    assert len(pub.sent) == 2
    batch.flush()
    stamp, _, source = cdr.sync_from_cdr(pub.sent[-1])
    assert stamp == k and cdr.batch_refs(source) == [(2, 0)]
    taken = _plant(3)  # the plant takes each as that vehicle's acknowledgement
    for msg in pub.sent[1:]:
        take_sync(taken, 0, msg)
    assert taken.ack_stamp == [k - DT_NS, k, -1] and taken.acknowledged == 2


def test_real_time_batch_off_as_a_measurement_setting(monkeypatch):
    monkeypatch.setenv(REAL_TIME_ENV, 'off')
    made = [SimpleNamespace(i=i, lockstep=False, consensus=False, ack_samples=True,
                            sync_pub=_Pub(), ack_batch=None) for i in (1, 2)]
    assert batch_if_composed(made) is None
    lock = [SimpleNamespace(i=i, lockstep=True, consensus=False, ack_samples=True,
                            sync_pub=_Pub(), ack_batch=None) for i in (1, 2)]
    assert batch_if_composed(lock) is not None  # lockstep: batched whatever the setting


def test_real_time_the_rest_of_a_held_sample_goes_when_its_last_vehicle_acknowledges():
    """A batch sent after the hold: the other vehicles of that sample complete it at once."""
    pub = _Pub()
    batch = _rt_batch(pub, [1, 2, 3], hold_s=0.0)
    k = 3 * DT_NS
    batch.ack(1, k, 0.0)  # held 0 s: out with its own acknowledgement
    batch.hold_s = 1.0
    batch.ack(2, k, 0.0)
    assert len(pub.sent) == 1
    batch.ack(3, k, 0.0)  # every vehicle of k has acknowledged: out now, not at k + 1
    assert len(pub.sent) == 2
    assert [i for i, _ in cdr.batch_refs(cdr.sync_from_cdr(pub.sent[1])[2])] == [2, 3]
