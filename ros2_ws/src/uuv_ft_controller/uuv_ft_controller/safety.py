"""
Decentralised safety filter: reciprocal control barrier functions on the reference velocity.

Wang, Ames, Egerstedt, "Safety barrier certificates for collisions-free multirobot systems",
IEEE T-RO 33(3), 2017: for each pair, h_ij = |p_i - p_j|^2 - D_s^2 and
h_dot = 2 (p_i - p_j)^T (u_i - u_j) >= -gamma h. h_dot holds relative velocities only, so
the split is made in the frame moving with the team velocity v_0 every vehicle computes
from the shared plan (the path's velocity at its gamma times its pace): each vehicle takes
half (reciprocal), (p_i - p_j)^T (u_i - v_0) >= -gamma h / 4 + |p_i - p_j| eps / 2, eps
(``team_velocity_margin_mps``) bounding how far two vehicles' v_0 may differ. Split on the
absolute u_i instead (v_0 = 0), a formation moving along its own line of centres at speed
V with spacing d is braked once V d > gamma h / 4 (1 m/s, 4 m, D_s 2 m: always). Then
min |u - u_nom|^2 under these half-planes and a speed cap (an octagon of radius
``max_speed_mps``) by Hildreth's method (dual coordinate ascent, exact for a QP with
linear inequalities). p_i is the vehicle's own measured position, p_j what its
range-and-bearing sensor (uuv_plant.range_sensor) reports within ``sensing_range_m``.

The filtered u moves a reference point p_r (p_r_dot = u) that the backstepping law
tracks (eta_e = eta - p_r, nu_d = u, so d/dt eta_e = eta_dot - nu_d holds); p_r starts at
the vehicle and is pulled to its slot at ``reference_gain``, so no slot far away makes the
vehicle cut through the team. Head-on meetings: the symmetric QP stalls both vehicles on the
line of centres; each one first turns the closing part of u_nom - v_0 beyond eps to its
right (starboard, COLREGs rule 14), fully within STARBOARD_RANGE D_s and fading to nothing
over STARBOARD_FADE D_s beyond, so two vehicles meeting head-on pass port to port; a closing
speed below eps is not a meeting (a formation in its slots, seen through sensor noise).
Tolerant decisions: the filter is continuous in its inputs (the head-on rule ramps in, no
threshold makes u jump), u is "acted on" only if it moved by more than ACT_TOL_MPS, and the
speed cap holds within CAP_REL_TOL, so last-bit differences of the state (the controller
node's fused arithmetic against the batch core's) change neither u nor the flag.
Nothing here imports ROS.
"""

from __future__ import annotations

import math

import numpy as np
from uuv_msgs_py.coordination import SafetySpec

__all__ = ['SafeReference', 'filter_velocity', 'hildreth', 'starboard_weight']

_OCTAGON = np.array([[math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)]
                     for k in range(8)])
STARBOARD_RANGE = 1.5
"""The head-on rule acts fully within this many safety distances (the fade beyond stays
below the 2 D_s slot spacing of the shipped formations: a formation in its slots is not
pushed sideways)."""
STARBOARD_FADE = 0.25
"""Beyond STARBOARD_RANGE D_s the head-on rule fades out linearly over this many D_s."""
ACT_TOL_MPS = 1e-9
"""The filter "acted" only if it moved u by more than this (m/s): a scaling to the cap or a
projection by rounding error is not an action."""
CAP_REL_TOL = 1e-9
"""The speed cap is met if u.u <= cap^2 (1 + CAP_REL_TOL) (a u scaled to the cap is on it
only to the last bit)."""
HILDRETH_SWEEPS = 60
"""Sweeps of Hildreth's method (a handful of constraints: converged to well below 1e-6)."""


def hildreth(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray,
             sweeps: int = HILDRETH_SWEEPS, tol: float = 1e-10) -> np.ndarray:
    """Return argmin |u - u_nom|^2 s.t. A u <= b (Hildreth 1957; dual coordinate ascent)."""
    rows = [(float(a[0]), float(a[1]), float(bk)) for a, bk in zip(A, b)]
    norms = [ax * ax + ay * ay for ax, ay, _ in rows]
    lam = [0.0] * len(rows)
    ux, uy = float(u_nom[0]), float(u_nom[1])
    for _ in range(sweeps):
        moved = 0.0
        for k, (ax, ay, bk) in enumerate(rows):
            if norms[k] == 0.0:
                continue
            new = max(0.0, lam[k] + (ax * ux + ay * uy - bk) / norms[k])
            d = new - lam[k]
            if d != 0.0:
                ux -= d * ax
                uy -= d * ay
                lam[k] = new
                moved = max(moved, abs(d) * norms[k])
        if moved < tol:
            break
    return np.array([ux, uy])


def filter_velocity(p_i, u_nom, sensed, spec: SafetySpec,
                    v_team=(0.0, 0.0)) -> tuple[np.ndarray, bool]:
    """
    Return (u, acted): u_nom made safe against the ``sensed`` positions (module docstring).

    ``v_team``: the team velocity v_0 (m/s, world) the split is made around.
    """
    p_i = np.asarray(p_i, dtype=float)
    v0 = np.asarray(v_team, dtype=float)
    u = np.asarray(u_nom, dtype=float).copy()
    u_nom = np.asarray(u_nom, dtype=float)
    ds, eps = spec.distance_m, spec.team_velocity_margin_mps
    rows, rhs = [], []
    for p_j in sensed:
        delta = p_i - np.asarray(p_j, dtype=float)
        d = float(np.hypot(delta[0], delta[1]))
        if d > spec.sensing_range_m or d == 0.0:
            continue
        n = -delta / d  # towards j
        closing = float((u - v0) @ n)
        push = spec.starboard_gain * starboard_weight(d, ds) * max(0.0, closing - eps)
        if push > 0.0:  # starboard rule: turn the closing part to the right
            u = u + push * np.array([n[1], -n[0]])
        # -delta^T (u - v0) <= gamma h / 4 - d eps / 2
        rows.append(-delta)
        rhs.append(spec.cbf_rate_per_s * (d * d - ds * ds) / 4.0 - d * eps / 2.0
                   - float(delta @ v0))
    A = np.array(rows).reshape(-1, 2)
    b = np.array(rhs)
    cap2 = spec.max_speed_mps ** 2 * (1.0 + CAP_REL_TOL)
    if not (np.all(A @ u <= b + 1e-12) and u @ u <= cap2):
        u0 = u
        u = hildreth(u0, A, b)
        if u @ u > cap2:  # the speed cap joins as an octagon
            u = hildreth(u0, np.vstack([A, _OCTAGON]),
                         np.concatenate([b, np.full(8, spec.max_speed_mps)]))
    return u, bool(np.abs(u - u_nom).max() > ACT_TOL_MPS)


def starboard_weight(d: float, ds: float) -> float:
    """
    Return the head-on rule's weight at distance d (m), safety distance ds (m).

    1 within STARBOARD_RANGE ds, 0 beyond (STARBOARD_RANGE + STARBOARD_FADE) ds, linear
    between (no jump: module docstring).
    """
    return min(1.0, max(0.0, (STARBOARD_RANGE + STARBOARD_FADE - d / ds) / STARBOARD_FADE))


class SafeReference:
    """The reference point p_r of one vehicle and its filtered velocity (module docstring)."""

    def __init__(self, spec: SafetySpec, reference_gain: float, dt: float) -> None:
        self.spec = spec
        self.k = float(reference_gain)
        self.dt = float(dt)
        self.p_r: np.ndarray | None = None
        self.samples = 0
        self.acted = 0

    def step(self, eta, goal_xy, goal_vel_xy, sensed,
             v_team=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """Return (p_r at this sample, its velocity u); p_r advances by dt u for the next."""
        eta = np.asarray(eta, dtype=float)
        if self.p_r is None:
            self.p_r = eta[:2].copy()
        u_nom = np.asarray(goal_vel_xy, float) + self.k * (np.asarray(goal_xy, float) - self.p_r)
        sp = float(np.hypot(u_nom[0], u_nom[1]))
        if sp > self.spec.max_speed_mps:
            u_nom = u_nom * (self.spec.max_speed_mps / sp)
        u, acted = filter_velocity(eta[:2], u_nom, sensed, self.spec, v_team)
        self.samples += 1
        self.acted += int(acted)
        p_now = self.p_r.copy()
        self.p_r = self.p_r + self.dt * u
        return p_now, u
