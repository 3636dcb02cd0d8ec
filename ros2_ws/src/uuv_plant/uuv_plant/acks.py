"""
What the plant takes from a controller's ``sync`` topic: readiness, acknowledgements, receipts.

A message's ``source`` says what it is (uuv_msgs_py.cdr, ``SYNC_*``). A sample's
acknowledgement comes per vehicle (``done``), or, from a composed controllers process in
lockstep, one per process and sample (``batch:...``, on its first vehicle's topic) naming
each of its vehicles and the stamp of its last wrench: the plant takes it as one
acknowledgement per vehicle, so what the plant waits for is the same.
"""

from __future__ import annotations

import time

from uuv_msgs_py import cdr

RESPONSE_RING = 256
"""Samples whose publish times are kept to time late acknowledgements (real time)."""


def take_ack(node, j: int, stamp: int, ref: int) -> None:
    """Vehicle j acknowledged sample ``stamp`` (ns) naming its last wrench ``ref`` (ns)."""
    if stamp > node.ack_stamp[j]:  # the first acknowledgement of this sample
        node.acknowledged += 1
        k = stamp // node.dt_ns
        if 0 <= node.k - k < RESPONSE_RING:
            node.response.add(node.last_heard[j] - node._pub_wall[k % RESPONSE_RING][j])
    node.ack_stamp[j] = max(node.ack_stamp[j], stamp)
    node.ack_ref[j] = max(node.ack_ref[j], ref)


def take_sync(node, j: int, data: bytes) -> None:
    """Take a serialized TimeReference (sample acknowledged, last wrench stamp, source)."""
    now = node.last_heard[j] = time.monotonic()
    stamp, ref, source = cdr.sync_from_cdr(data)
    if source.startswith(cdr.SYNC_BATCH):
        for i, ref_i in cdr.batch_refs(source):
            if 1 <= i <= node.n:
                node.last_heard[i - 1] = now
                take_ack(node, i - 1, stamp, ref_i)
    elif source == cdr.SYNC_READY:
        node.ready[j] = True
        node.accel_needed[j] = ref > 0  # the controller subscribes its accel topic
    elif source == cdr.SYNC_APPLIED:
        node.applied_ack[j] = max(node.applied_ack[j], stamp)
    elif source == cdr.SYNC_BROADCAST:
        node.bcast_claim[j] = max(node.bcast_claim[j], int(round(ref * 1e-9)))
    elif source == cdr.SYNC_AIDING:
        if node.sensors is not None:
            node.sensors.take_receipt(j, int(round(ref * 1e-9)))
    elif source == cdr.SYNC_INBOX:
        node.inbox_ack[j] = max(node.inbox_ack[j], int(round(ref * 1e-9)))
    elif source != cdr.SYNC_ALIVE:  # SYNC_DONE (any other source counts as one, as before)
        take_ack(node, j, stamp, ref)
