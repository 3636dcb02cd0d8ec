"""
One lockstep acknowledgement per composed process and sample, instead of one per vehicle.

The controllers of a ``--compose`` process share one executor; each still steps its own
vehicle, publishes its own wrench and trigger, and takes its own ``wrench_applied`` echo. Only
the sample's acknowledgement is gathered: once every vehicle of the process has acknowledged
sample k, one ``sync`` message (source ``batch:i=ns,...``, uuv_msgs_py.cdr.batch_source) goes
out on the first vehicle's topic, naming each vehicle and the stamp of its last wrench. The
plant takes it as one acknowledgement per vehicle (uuv_plant.acks), so lockstep waits for the
same things. Not used in real time (a late controller may skip samples) nor with consensus
(a broadcast claim must precede the acknowledgement on the same topic).
"""

from __future__ import annotations

from uuv_msgs_py import cdr


class AckBatch:
    """Gathers the acknowledgements of sample k from every vehicle of a process; sends one."""

    def __init__(self, publisher, vehicles: list[int]) -> None:
        self.publisher = publisher
        self.vehicles = list(vehicles)
        self._stamp: int | None = None  # the sample being gathered (ns)
        self._refs: dict[int, float] = {}  # vehicle -> last wrench stamp (s)
        self.sent = 0

    def ack(self, i: int, stamp: int, last_wrench_t: float) -> None:
        """Vehicle ``i`` acknowledges sample ``stamp`` (ns); send once every vehicle has."""
        if stamp != self._stamp:
            self._stamp, self._refs = stamp, {}
        self._refs[i] = last_wrench_t
        if len(self._refs) == len(self.vehicles):
            refs = [(v, self._refs[v]) for v in self.vehicles]
            self.publisher.publish(cdr.sync_cdr(self.vehicles[0], stamp * 1e-9, 0.0,
                                                cdr.batch_source(refs)))
            self.sent += 1
            self._stamp, self._refs = None, {}


def batch_if_composed(nodes: list) -> AckBatch | None:
    """Give the nodes of a composed process one :class:`AckBatch` where it applies."""
    if len(nodes) < 2 or not all(n.lockstep and not n.consensus for n in nodes):
        return None
    batch = AckBatch(nodes[0].sync_pub, [n.i for n in nodes])
    for n in nodes:
        n.ack_batch = batch
    return batch
