"""
The batch core's coordinated path following (``communication.broadcast.content: path``).

Each vehicle's :class:`~uuv_ft_controller.path_consensus.CoordinatedPathFollowing` and
:class:`~uuv_ft_controller.path_consensus.PathBroadcastTrigger`, cut from what it may know
(:func:`path_knowledge`: the path, its slot, its neighbours, the announced pace; the
unannounced pace only if pinned), the acoustic channel and the range-and-bearing sensor
(uuv_plant.range_sensor), stepped in the lockstep order of batch.simulate.
"""

from __future__ import annotations

import numpy as np
from uuv_ft_controller.path_consensus import (CoordinatedPathFollowing, PaceKnowledge,
                                              PathBroadcastTrigger)
from uuv_msgs_py.coordination import CoordinationSpec
from uuv_plant.channel import AcousticChannel
from uuv_plant.range_sensor import RangeBearingSensor

__all__ = ['PathNetwork', 'path_network', 'path_knowledge']


def path_knowledge(scenario, i: int) -> dict:
    """Return vehicle i's (1-based) knowledge: the keyword arguments of its error source."""
    comm = scenario.communication
    spec = scenario.coordination or CoordinationSpec()
    b = comm.pinning_gain(i)
    profile = scenario.speed_profile
    pace = PaceKnowledge([s for s in profile if s.announced],
                         [s for s in profile if not s.announced] if b > 0 else (),
                         spec.pace_lead_s)
    return {'vehicle': i, 'path': scenario.path, 'offset': scenario.offsets()[i - 1],
            'neighbours': comm.neighbours(i), 'pinning_gain': b, 'pace': pace, 'spec': spec,
            'dt': scenario.sample_period_s, 'frame': comm.formation_frame,
            'safety': scenario.safety}


def path_network(scenario):
    """Return a :class:`PathNetwork` if the scenario selects ``content: path``, else None."""
    comm = scenario.communication
    if comm is None or comm.broadcast.content != 'path':
        return None
    return PathNetwork(scenario)


class PathNetwork:
    """The consensus of a batch run, the interface of batch._Network."""

    def __init__(self, scenario) -> None:
        comm = scenario.communication
        n = scenario.n_vehicles
        self.n = n
        self.dt = scenario.sample_period_s
        spec = scenario.coordination or CoordinationSpec()
        self.sources = [CoordinatedPathFollowing(**path_knowledge(scenario, i))
                        for i in range(1, n + 1)]
        self.triggers = [PathBroadcastTrigger(spec, comm.channel, i, n, self.dt,
                                              scenario.path.speed_mps, comm.listeners(i))
                         for i in range(1, n + 1)]
        dt_ns = int(round(self.dt * 1e9))
        self.channel = AcousticChannel(comm.channel, n,
                                       {j: comm.listeners(j) for j in range(1, n + 1)}, dt_ns)
        sf = scenario.safety
        self.sensor = (None if sf is None or not sf.enabled else RangeBearingSensor(
            sf.sensing_range_m, sf.sensor_rate_hz, sf.range_noise_m, sf.bearing_noise_rad,
            self.dt, sf.seed))
        self.fired: list[tuple[int, int]] = []
        self._meas = None

    def errors(self, t: float, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._meas = np.asarray(eta, dtype=float)
        rows = self._meas.tolist()  # each source on floats (its errors(), bit for bit)
        pairs = [src.errors1(t, rows[i]) for i, src in enumerate(self.sources)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def broadcast(self, k: int, eta, nu, eta_e, nu_d, true_eta: np.ndarray) -> None:
        for i, trig in enumerate(self.triggers):
            frame = trig.speak(k, self.sources[i], eta[i])
            if frame is not None:
                self.fired.append((k, i + 1))
                self.channel.send(i + 1, frame.seq, k, true_eta, frame)
        if self.sensor is not None and self.sensor.due(k):
            for i, readings in enumerate(self.sensor.scan(k, true_eta)):
                self.sources[i].sensed = RangeBearingSensor.to_world(eta[i], readings)

    def deliver(self, k: int) -> None:
        for receiver, _sender, _seq, frame in self.channel.deliver_due(k):
            self.sources[receiver - 1].receive(frame)

    def events(self, K: int) -> np.ndarray:
        out = np.zeros((K, self.n), dtype=bool)
        for k, i in self.fired:
            out[k, i - 1] = True
        return out

    def stats(self) -> dict:
        """Broadcast causes and how often each vehicle's safety filter acted (share of samples)."""
        causes: dict[str, int] = {}
        for trig in self.triggers:
            for c, m in trig.causes.items():
                causes[c] = causes.get(c, 0) + m
        acted = [0.0 if s.safe is None or s.safe.samples == 0 else s.safe.acted / s.safe.samples
                 for s in self.sources]
        return {'causes': causes, 'safety_acted_share': acted,
                'gamma': [s.gamma for s in self.sources]}
