"""
One lockstep acknowledgement per composed process (issue 25), without ROS.

The controllers' gathering and the plant's taking of it. The graph runs of test_modes.py
(compose) and the bags' equality (docs/speed.md, bench/bag_equal.py) cover the rest.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from uuv_ft_controller.ack_batch import AckBatch, batch_if_composed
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


@pytest.mark.parametrize('nodes, batched', [
    ([(1, True, False)], False),  # one vehicle: its own acknowledgement
    ([(1, True, False), (2, True, False)], True),
    ([(1, True, False), (2, False, False)], False),  # real time: a late one skips samples
    ([(1, True, True), (2, True, True)], False),  # consensus: the claim precedes the ack
])
def test_batched_only_in_lockstep_composed_without_consensus(nodes, batched):
    made = [SimpleNamespace(i=i, lockstep=lock, consensus=cons, sync_pub=_Pub(), ack_batch=None)
            for i, lock, cons in nodes]
    got = batch_if_composed(made)
    assert (got is not None) == batched
    assert all((n.ack_batch is got) for n in made)
