"""
Multi-vehicle plant: the N-vehicle state, fixed-step RK4 sub-steps, measurements.

Pure numpy/math; the plant node and the batch simulator both drive this class.
Small fleets integrate vehicle by vehicle on Python floats (faster than numpy
on 3-element arrays: :func:`uuv_plant.model.rk4_steps_floats`, the generic step
inlined with the same operations), large ones on arrays over vehicles
(:func:`uuv_plant.model.rk4_components`).
"""

from __future__ import annotations

import math

import numpy as np
from uuv_msgs_py.mission import CurrentSpec

from .model import (
    body_acceleration,
    disturbance,
    model_constants,
    nu_dot,
    rk4_components,
    rk4_current,
    rk4_steps_floats,
    VehicleParams,
)

__all__ = ['FleetPlant', 'Measurement', 'SCALAR_MAX_VEHICLES']

SCALAR_MAX_VEHICLES = 16
"""Up to this many vehicles the float path is used (measured faster; scripts/bench.py)."""


class Measurement:
    """
    What the plant reports at a sample: arrays of shape (N, 3).

    * ``eta``: [x, y, psi] world ENU (m, m, rad), psi unwrapped.
    * ``nu``: [u, v, r] body FLU (m/s, m/s, rad/s).
    * ``a_b``: inertial acceleration in body axes and r_dot (m/s^2, m/s^2, rad/s^2),
      under the wrench held over the interval that just ended.
    """

    __slots__ = ('t', 'eta', 'nu', 'a_b')

    def __init__(self, t: float, eta: np.ndarray, nu: np.ndarray, a_b: np.ndarray) -> None:
        self.t, self.eta, self.nu, self.a_b = t, eta, nu, a_b


class FleetPlant:
    """
    N identical vehicles (true parameters ``params``) under the common disturbance.

    ``tau`` is held between calls to :meth:`advance` (zero-order hold). With
    ``saturate`` (default) it is clipped to the actuator limits ``params.tau_max``;
    ``saturate=False``: no limit.
    """

    def __init__(
        self,
        params: VehicleParams,
        eta0: np.ndarray,
        nu0: np.ndarray | None = None,
        delta: float = 0.0,
        substep_s: float = 0.0025,
        t0: float = 0.0,
        *,
        saturate: bool = True,
        current: CurrentSpec | None = None,
    ) -> None:
        if not substep_s > 0:
            raise ValueError(f'substep_s must be > 0, got {substep_s}')
        self.params = params
        self.eta = np.atleast_2d(np.asarray(eta0, dtype=float)).copy()
        self.nu = (
            np.zeros_like(self.eta)
            if nu0 is None
            else np.atleast_2d(np.asarray(nu0, dtype=float)).copy()
        )
        if self.eta.shape != self.nu.shape or self.eta.ndim != 2 or self.eta.shape[1] != 3:
            raise ValueError(
                f'eta0 and nu0 must both be (N, 3), got {self.eta.shape} and {self.nu.shape}'
            )
        self.n = self.eta.shape[0]
        self.delta = float(delta)
        self.substep_s = float(substep_s)
        self.t = float(t0)
        self.tau = np.zeros_like(self.eta)
        self.saturate = bool(saturate)
        # The clip bounds of set_tau: the actuator limits, or +-inf (no limit).
        self.tau_max = (
            np.asarray(params.tau_max, dtype=float) if self.saturate else np.full(3, np.inf)
        )
        self._k = model_constants(params)
        # An ocean current: the state nu is then the water-relative velocity nu_r, and nu0 the
        # velocity over ground (what odometry reports), so nu_r(0) = nu0 - J^T V_c(0).
        self.current = current if current is not None and current.active else None
        if self.current is not None:
            self.nu = self.nu - self._body_current(self.t)[0]

    def _body_current(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (J^T V_c, J^T V_c_dot) at t for every vehicle: arrays (N, 3), r part 0."""
        vc, vc_dot = self.current.velocity(t)
        c, s = np.cos(self.eta[:, 2]), np.sin(self.eta[:, 2])
        out = []
        for w in (vc, vc_dot):
            b = np.zeros_like(self.eta)
            b[:, 0] = c * w[0] + s * w[1]
            b[:, 1] = -s * w[0] + c * w[1]
            out.append(b)
        return out[0], out[1]

    def tau_w(self, t: float) -> np.ndarray:
        """Body-frame disturbance at t (N / N m), the same on every vehicle."""
        return disturbance(t, self.delta)

    def set_tau(self, tau: np.ndarray, rows=None) -> None:
        """Set the held body wrench, saturated at the actuator limits."""
        tau = np.clip(np.asarray(tau, dtype=float), -self.tau_max, self.tau_max)
        if rows is None:
            self.tau[...] = tau
        else:
            self.tau[rows] = tau

    def advance(self, duration_s: float) -> None:
        """Integrate for ``duration_s`` with equal RK4 sub-steps of at most ``substep_s``."""
        steps = max(1, int(math.ceil(duration_s / self.substep_s - 1e-9)))
        h = duration_s / steps
        d = self.delta
        t = self.t
        ws = [
            d * math.sin(tt) * math.cos(tt)
            for tt in np.linspace(t, t + duration_s, 2 * steps + 1).tolist()
        ]
        if self.current is not None:
            times = np.linspace(t, t + duration_s, 2 * steps + 1)
            cs = [tuple(v) for v in self.current.velocity(times)[0].tolist()]
            st = (*self.eta.T, *self.nu.T)
            tau = tuple(self.tau.T)
            for j in range(steps):
                st = rk4_current(st, tau, ws[2 * j], ws[2 * j + 1], ws[2 * j + 2], h, self._k,
                                 np.cos, np.sin, cs[2 * j], cs[2 * j + 1], cs[2 * j + 2])
            self.eta = np.stack(st[:3], axis=-1)
            self.nu = np.stack(st[3:], axis=-1)
        elif self.n <= SCALAR_MAX_VEHICLES:
            eta, nu, taus = self.eta.tolist(), self.nu.tolist(), self.tau.tolist()
            for i in range(self.n):
                st = rk4_steps_floats((*eta[i], *nu[i]), taus[i], ws, h, self._k)
                eta[i], nu[i] = st[:3], st[3:]
            self.eta[...] = eta
            self.nu[...] = nu
        else:
            st = (*self.eta.T, *self.nu.T)
            tau = tuple(self.tau.T)
            for j in range(steps):
                st = rk4_components(
                    st, tau, ws[2 * j], ws[2 * j + 1], ws[2 * j + 2], h, self._k, np.cos, np.sin
                )
            self.eta = np.stack(st[:3], axis=-1)
            self.nu = np.stack(st[3:], axis=-1)
        self.t = t + duration_s

    def measure(self) -> Measurement:
        """Return what the sensors see: pose, velocity over ground, inertial acceleration."""
        nd = nu_dot(self.nu, self.tau, self.tau_w(self.t), self.params)
        a_b = body_acceleration(self.nu, nd)
        if self.current is None:
            return Measurement(self.t, self.eta.copy(), self.nu.copy(), a_b)
        nu_c, nu_c_dot = self._body_current(self.t)
        return Measurement(self.t, self.eta.copy(), self.nu + nu_c, a_b + nu_c_dot)
