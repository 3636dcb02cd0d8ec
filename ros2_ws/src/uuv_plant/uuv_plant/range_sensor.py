"""
An onboard range-and-bearing sensor: what each vehicle sees of the others nearby.

It needs the true positions, so it runs where the channel runs (the plant's process; the
batch core steps it). A scan every 1 / ``rate_hz`` s gives each vehicle, for every other
vehicle within ``range_m`` of it, the range (m) and bearing (rad, from its own heading)
with Gaussian noise of ``range_noise_m`` and ``bearing_noise_rad`` (1 sigma), drawn keyed
by (seed, scan), so results do not depend on call order. The defaults (uuv_msgs_py
.coordination.SafetySpec: 10 m, 5 Hz, 0.05 m, 1 deg) are of the order of a multibeam
imaging sonar (Tritech Gemini 720is datasheet: 0.2-120 m range, 8 mm range resolution,
about 1 deg bearing resolution, up to 30 Hz), whose 130 deg sector this model widens to a
full circle (a project simplification, docs/consensus.md). No ROS here.
"""

from __future__ import annotations

import numpy as np
from uuv_msgs_py.coordination import readings_to_world

__all__ = ['RangeBearingSensor']


class RangeBearingSensor:
    """Scans of the whole fleet (module docstring); vehicles are rows 0..N-1."""

    def __init__(self, range_m: float, rate_hz: float, range_noise_m: float,
                 bearing_noise_rad: float, sample_period_s: float, seed: int = 0) -> None:
        self.range_m = float(range_m)
        self.every = max(1, int(round(1.0 / (rate_hz * sample_period_s))))
        self.sr = float(range_noise_m)
        self.sb = float(bearing_noise_rad)
        self.seed = int(seed)

    def due(self, k: int) -> bool:
        """Return True at the samples a scan is taken."""
        return k % self.every == 0

    def scan(self, k: int, eta: np.ndarray) -> list[list[tuple[int, float, float]]]:
        """Return, per vehicle i, [(j, range_m, bearing_rad), ...] from true poses (N, 3)."""
        eta = np.asarray(eta, dtype=float)
        n = eta.shape[0]
        dx = eta[None, :, 0] - eta[:, None, 0]
        dy = eta[None, :, 1] - eta[:, None, 1]
        rng_m = np.hypot(dx, dy)
        bearing = np.arctan2(dy, dx) - eta[:, None, 2]
        draws = np.random.default_rng([self.seed, k]).standard_normal((2, n, n))
        rng_m = rng_m + self.sr * draws[0]
        bearing = bearing + self.sb * draws[1]
        out = []
        for i in range(n):
            seen = np.nonzero((rng_m[i] <= self.range_m) & (np.arange(n) != i))[0]
            out.append([(int(j), float(rng_m[i, j]), float(bearing[i, j])) for j in seen])
        return out

    to_world = staticmethod(readings_to_world)
