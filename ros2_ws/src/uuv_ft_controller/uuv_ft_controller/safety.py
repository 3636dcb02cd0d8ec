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
_OCTAGON_XY = [(float(x), float(y)) for x, y in _OCTAGON]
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
    return np.array(_hildreth(float(u_nom[0]), float(u_nom[1]), rows, sweeps, tol))


def _hildreth(ux: float, uy: float, rows, sweeps: int = HILDRETH_SWEEPS,
              tol: float = 1e-10) -> tuple[float, float]:
    """:func:`hildreth` on floats: ``rows`` [(a_x, a_y, b), ...]; returns (u_x, u_y)."""
    # max(a, b) written out as b if b > a else a (what max does, also for nan); a row of
    # norm 0 is skipped, as in the sweep
    act = [(ax, ay, bk, ax * ax + ay * ay) for ax, ay, bk in rows]
    act = [r for r in act if r[3] != 0.0]
    lam = [0.0] * len(act)
    for _ in range(sweeps):
        moved = 0.0
        for k, (ax, ay, bk, nk) in enumerate(act):
            lk = lam[k]
            new = lk + (ax * ux + ay * uy - bk) / nk
            if not new > 0.0:
                new = 0.0
            d = new - lk
            if d != 0.0:
                ux -= d * ax
                uy -= d * ay
                lam[k] = new
                step = abs(d) * nk
                if step > moved:
                    moved = step
        if moved < tol:
            break
    return ux, uy


def filter_velocity(p_i, u_nom, sensed, spec: SafetySpec,
                    v_team=(0.0, 0.0)) -> tuple[np.ndarray, bool]:
    """
    Return (u, acted): u_nom made safe against the ``sensed`` positions (module docstring).

    ``v_team``: the team velocity v_0 (m/s, world) the split is made around.
    """
    # On Python floats in the order of operations of the 2-vector numpy form (a 2-element
    # dot is x0 y0 + x1 y1 there too); only A u stays numpy (its matrix product may fuse).
    pix, piy = float(p_i[0]), float(p_i[1])
    v0x, v0y = float(v_team[0]), float(v_team[1])
    unx, uny = float(u_nom[0]), float(u_nom[1])
    ux, uy = unx, uny
    ds, eps = spec.distance_m, spec.team_velocity_margin_mps
    reach, gain, rate = spec.sensing_range_m, spec.starboard_gain, spec.cbf_rate_per_s
    rows = []
    for p_j in sensed:
        dx, dy = pix - float(p_j[0]), piy - float(p_j[1])
        d = float(np.hypot(dx, dy))
        if d > reach or d == 0.0:
            continue
        nx, ny = -dx / d, -dy / d  # towards j
        closing = (ux - v0x) * nx + (uy - v0y) * ny - eps
        if closing > 0.0:  # else push = gain w max(0, closing) is 0 (or nan): no turn
            push = gain * starboard_weight(d, ds) * closing
            if push > 0.0:  # starboard rule: turn the closing part to the right
                ux, uy = ux + push * ny, uy + push * -nx
        # -delta^T (u - v0) <= gamma h / 4 - d eps / 2
        rows.append((-dx, -dy, rate * (d * d - ds * ds) / 4.0 - d * eps / 2.0
                     - (dx * v0x + dy * v0y)))
    cap2 = spec.max_speed_mps ** 2 * (1.0 + CAP_REL_TOL)
    inside = ux * ux + uy * uy <= cap2
    if inside and rows:
        inside = _inside(ux, uy, rows)
    if not inside:
        u0x, u0y = ux, uy
        ux, uy = _hildreth(u0x, u0y, rows)
        if ux * ux + uy * uy > cap2:  # the speed cap joins as an octagon
            cap = spec.max_speed_mps
            ux, uy = _hildreth(u0x, u0y, rows + [(ox, oy, cap) for ox, oy in _OCTAGON_XY])
    return np.array([ux, uy]), max(abs(ux - unx), abs(uy - uny)) > ACT_TOL_MPS


def _inside(ux: float, uy: float, rows) -> bool:
    """
    Return numpy's ``all(A @ u <= b + 1e-12)`` for ``rows`` [(a_x, a_y, b), ...].

    A u is decided on floats where that cannot differ from numpy's matrix product (which may
    fuse a multiply-add: both within 4.5e-16 (|a_x u_x| + |a_y u_y|) of the exact value);
    within 1e-15 of that of the bound, or not a number, numpy decides.
    """
    for ax, ay, bk in rows:
        px, py = ax * ux, ay * uy
        s, bound = px + py, bk + 1e-12
        m = 1e-15 * (abs(px) + abs(py)) + 1e-300
        if s <= bound - m:
            continue
        if s > bound + m:
            return False
        A = np.array([r[:2] for r in rows])
        b = np.array([r[2] for r in rows])
        return bool(np.all(A @ np.array([ux, uy]) <= b + 1e-12))
    return True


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
        if self.p_r is None:
            self.p_r = np.array([float(eta[0]), float(eta[1])])
        # On floats, in the order of the 2-vector numpy form (element-wise: bit for bit).
        prx, pry = float(self.p_r[0]), float(self.p_r[1])
        k, cap = self.k, self.spec.max_speed_mps
        ux = float(goal_vel_xy[0]) + k * (float(goal_xy[0]) - prx)
        uy = float(goal_vel_xy[1]) + k * (float(goal_xy[1]) - pry)
        sp = float(np.hypot(ux, uy))
        if sp > cap:
            f = cap / sp
            ux, uy = ux * f, uy * f
        u, acted = filter_velocity((float(eta[0]), float(eta[1])), (ux, uy), sensed, self.spec,
                                   v_team)
        self.samples += 1
        self.acted += int(acted)
        p_now = self.p_r
        self.p_r = np.array([prx + self.dt * float(u[0]), pry + self.dt * float(u[1])])
        return p_now, u
