"""
One acknowledgement message per composed process and sample, instead of one per vehicle.

The controllers of a ``--compose`` process share one executor; each still steps its own
vehicle, publishes its own wrench and trigger, and takes its own ``wrench_applied`` echo. Only
the sample's acknowledgement is gathered: once every vehicle of the process has acknowledged
sample k, one ``sync`` message (source ``batch:i=ns,...``, uuv_msgs_py.cdr.batch_source) goes
out on the first vehicle's topic, naming each vehicle and the stamp of its last wrench. The
plant takes it as one acknowledgement per vehicle (uuv_plant.acks), so lockstep waits for the
same things. Not used with consensus (a broadcast claim must precede the acknowledgement on
the same topic).

Real time with ``acknowledge_samples`` (``--measure-response``): a late controller skips to
the newest sample, so a gathering may never be complete. There a batch also goes out with
the first acknowledgement that comes after its first one has waited :data:`REAL_TIME_HOLD_S`,
when a vehicle acknowledges a newer sample (the rest skipped this one), and from the spin
loop's hook (:meth:`AckBatch.flush_stale`, every 0.1 s); an acknowledgement of an older
sample than the one gathered goes out at once, on its own.
"""

from __future__ import annotations

import math
import os
import time

from uuv_msgs_py import cdr

REAL_TIME_HOLD_S = 0.001
"""Real time: the longest an acknowledgement waits for the rest of its batch (wall s)."""
REAL_TIME_ENV = 'UUV_RT_ACK_BATCH'
"""Measurement setting: ``off`` gives each real-time controller its own acknowledgements
(as before the batch), to compare the two."""


class AckBatch:
    """Gathers the acknowledgements of sample k from every vehicle of a process; sends one."""

    def __init__(self, publisher, vehicles: list[int], hold_s: float = math.inf) -> None:
        """Gather for ``publisher``; ``hold_s``: a partial batch waits this long at most (s)."""
        self.publisher = publisher
        self.vehicles = list(vehicles)
        self.hold_s = float(hold_s)
        self._partial = math.isfinite(self.hold_s)  # real time: a batch may go out partial
        self._stamp: int | None = None  # the sample being gathered (ns)
        self._refs: dict[int, float] = {}  # vehicle -> last wrench stamp (s), not sent yet
        self._acked = 0  # vehicles that acknowledged _stamp, sent or not
        self._opened = 0.0  # wall clock of the first acknowledgement in _refs
        self.sent = 0

    def ack(self, i: int, stamp: int, last_wrench_t: float) -> None:
        """Vehicle ``i`` acknowledges sample ``stamp`` (ns); send once every vehicle has."""
        partial = self._partial
        if stamp != self._stamp:
            if partial and self._stamp is not None and stamp < self._stamp:
                self._send(stamp, {i: last_wrench_t})  # a straggler: on its own
                return
            if partial:
                self.flush()  # real time: the rest of that sample's vehicles skipped it
            self._stamp, self._refs, self._acked = stamp, {}, 0
        if not self._refs and partial:
            self._opened = time.monotonic()
        self._refs[i] = last_wrench_t
        self._acked += 1
        if self._acked == len(self.vehicles) or (
                partial and time.monotonic() - self._opened >= self.hold_s):
            self.flush()

    def flush(self) -> None:
        """Send what has been gathered and not sent yet (nothing if nothing)."""
        if self._refs:
            self._send(self._stamp, self._refs)
        self._refs = {}

    def flush_stale(self) -> None:
        """Real time: send a gathering whose first acknowledgement has waited ``hold_s``."""
        if self._refs and time.monotonic() - self._opened >= self.hold_s:
            self.flush()

    def _send(self, stamp: int, refs: dict[int, float]) -> None:
        ordered = [(v, refs[v]) for v in self.vehicles if v in refs]
        self.publisher.publish(cdr.sync_cdr(self.vehicles[0], stamp * 1e-9, 0.0,
                                            cdr.batch_source(ordered)))
        self.sent += 1


def batch_if_composed(nodes: list) -> AckBatch | None:
    """Give the nodes of a composed process one :class:`AckBatch` where it applies."""
    if len(nodes) < 2 or any(n.consensus for n in nodes):
        return None
    if all(n.lockstep for n in nodes):
        batch = AckBatch(nodes[0].sync_pub, [n.i for n in nodes])
    elif os.environ.get(REAL_TIME_ENV, '') != 'off' and all(
            not n.lockstep and n.ack_samples for n in nodes):
        batch = AckBatch(nodes[0].sync_pub, [n.i for n in nodes], REAL_TIME_HOLD_S)
    else:
        return None
    for n in nodes:
        n.ack_batch = batch
    return batch
