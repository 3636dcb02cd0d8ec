"""
3-DOF (surge, sway, yaw) UUV model in the horizontal plane, pure numpy.

Notation (Fossen 2011; Liang, Li, Bao 2026, eqs. 6-7):

    eta_dot = J(psi) nu
    M nu_dot + C(nu) nu + D(nu) nu = tau + tau_w

* ``eta = [x, y, psi]``: position (m) and yaw (rad) in the world frame.
* ``nu = [u, v, r]``: surge, sway (m/s) and yaw rate (rad/s) in the body frame.
* ``tau = [X, Y, N]``: body-frame control force (N, N) and yaw moment (N m).

Frames. ROS messages follow REP-103: world ENU (x east, y north, yaw
counter-clockwise from east) and body FLU (x forward, y left). Marine texts use
NED/FRD. With diagonal M and D, as here, the planar equations are invariant
under the reflection (y, v, psi, r) -> (-y, -v, -psi, -r) that maps one
convention onto the other, so the published parameters apply unchanged and the
whole project integrates directly in ENU/FLU.

Every array function accepts a leading vehicle axis: ``eta`` and ``nu`` may be
``(3,)`` or ``(N, 3)``.
"""

from __future__ import annotations

import math

import numpy as np
from uuv_msgs_py.vehicle import coriolis_times_nu, damping_times_nu, rotation, VehicleParams

__all__ = [
    'VehicleParams',
    'rotation',
    'coriolis_times_nu',
    'damping_times_nu',
    'nu_dot',
    'body_acceleration',
    'disturbance',
    'rk4_components',
    'rk4_current',
    'rk4_steps_floats',
    'model_constants',
]


def nu_dot(
    nu: np.ndarray, tau: np.ndarray, tau_w: np.ndarray, params: VehicleParams
) -> np.ndarray:
    """Body-frame velocity derivative: M^-1 (tau + tau_w - C(nu) nu - D(nu) nu)."""
    rhs = tau + tau_w - coriolis_times_nu(nu, params) - damping_times_nu(nu, params)
    return rhs / np.asarray(params.m)


def body_acceleration(nu: np.ndarray, nu_dot_: np.ndarray) -> np.ndarray:
    """
    Inertial acceleration expressed in body axes, plus r_dot (what an IMU-like sensor gives).

    ``eta_ddot = J(psi) a_b`` with ``a_b = [u_dot - r v, v_dot + r u, r_dot]``.
    """
    a = np.array(nu_dot_, dtype=float, copy=True)
    a[..., 0] -= nu[..., 2] * nu[..., 1]
    a[..., 1] += nu[..., 2] * nu[..., 0]
    return a


def disturbance(t: float, delta: float) -> np.ndarray:
    """tau_w(t) = delta sin(t) cos(t) on every DOF (paper, Section 4), body frame, N / N m."""
    return np.full(3, delta * np.sin(t) * np.cos(t))


def _rhs(x, y, psi, u, v, r, X, Y, N, k, cos, sin):
    """Right-hand side on components; works on floats (math) or arrays (numpy) alike."""
    m11, m22, m33, d1, d2, d3, q1, q2, q3 = k
    c, s = cos(psi), sin(psi)
    return (
        c * u - s * v,
        s * u + c * v,
        r,
        (X + m22 * v * r - (d1 + q1 * abs(u)) * u) / m11,
        (Y - m11 * u * r - (d2 + q2 * abs(v)) * v) / m22,
        (N - (m22 - m11) * u * v - (d3 + q3 * abs(r)) * r) / m33,
    )


def _rhs_current(x, y, psi, u, v, r, X, Y, N, k, cos, sin, cx, cy):
    """Return the right-hand side with a current: eta_dot = J nu_r + (cx, cy, 0), nu_r relative."""
    dx, dy, dpsi, du, dv, dr = _rhs(x, y, psi, u, v, r, X, Y, N, k, cos, sin)
    return dx + cx, dy + cy, dpsi, du, dv, dr


def _rk4(f, st, tau, w0, wm, w1, h, k, cos, sin, e0=(), em=(), e1=()):
    """One classical RK4 step of the right-hand side ``f`` (extra arguments e0, em, e1)."""
    X, Y, N = tau
    k1 = f(*st, X + w0, Y + w0, N + w0, k, cos, sin, *e0)
    s2 = [a + 0.5 * h * b for a, b in zip(st, k1)]
    k2 = f(*s2, X + wm, Y + wm, N + wm, k, cos, sin, *em)
    s3 = [a + 0.5 * h * b for a, b in zip(st, k2)]
    k3 = f(*s3, X + wm, Y + wm, N + wm, k, cos, sin, *em)
    s4 = [a + h * b for a, b in zip(st, k3)]
    k4 = f(*s4, X + w1, Y + w1, N + w1, k, cos, sin, *e1)
    h6 = h / 6.0
    return tuple(
        a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(st, k1, k2, k3, k4)
    )


def rk4_current(st, tau, w0, wm, w1, h, k, cos, sin, c0, cm, c1):
    """
    One RK4 step like :func:`rk4_components`, with the world current (cx, cy) at t, t+h/2, t+h.

    ``st`` holds the water-relative velocity nu_r (Fossen 2011, ch. 10).
    """
    return _rk4(_rhs_current, st, tau, w0, wm, w1, h, k, cos, sin, c0, cm, c1)


def rk4_components(st, tau, w0, wm, w1, h, k, cos, sin):
    """
    One RK4 step on a 6-tuple state ``st`` = (x, y, psi, u, v, r) under held ``tau`` = (X, Y, N).

    ``w0, wm, w1``: the (DOF-uniform) disturbance at t, t + h/2, t + h. Floats or arrays.
    """
    return _rk4(_rhs, st, tau, w0, wm, w1, h, k, cos, sin)


def rk4_steps_floats(st, tau, ws, h, k):
    """
    :func:`rk4_components` on Python floats (math.cos, math.sin), len(ws) // 2 steps at once.

    ``ws``: the disturbance at t, t + h/2, t + h, ... (2 steps + 1 values). The same
    operations in the same order as :func:`_rhs` and :func:`_rk4` (bit for bit), inlined:
    the plant's per-vehicle hot loop.
    """
    x, y, psi, u, v, r = st
    X, Y, N = tau
    m11, m22, m33, d1, d2, d3, q1, q2, q3 = k
    m21 = m22 - m11
    hh, h6 = 0.5 * h, h / 6.0
    cos, sin = math.cos, math.sin
    for j in range(len(ws) // 2):
        w0, wm, w1 = ws[2 * j], ws[2 * j + 1], ws[2 * j + 2]
        Xa, Ya, Na = X + w0, Y + w0, N + w0
        c, s = cos(psi), sin(psi)
        a1, b1, c1 = c * u - s * v, s * u + c * v, r
        e1 = (Xa + m22 * v * r - (d1 + q1 * abs(u)) * u) / m11
        f1 = (Ya - m11 * u * r - (d2 + q2 * abs(v)) * v) / m22
        g1 = (Na - m21 * u * v - (d3 + q3 * abs(r)) * r) / m33
        Xa, Ya, Na = X + wm, Y + wm, N + wm
        ps, us, vs, rs = psi + hh * c1, u + hh * e1, v + hh * f1, r + hh * g1
        c, s = cos(ps), sin(ps)
        a2, b2, c2 = c * us - s * vs, s * us + c * vs, rs
        e2 = (Xa + m22 * vs * rs - (d1 + q1 * abs(us)) * us) / m11
        f2 = (Ya - m11 * us * rs - (d2 + q2 * abs(vs)) * vs) / m22
        g2 = (Na - m21 * us * vs - (d3 + q3 * abs(rs)) * rs) / m33
        ps, us, vs, rs = psi + hh * c2, u + hh * e2, v + hh * f2, r + hh * g2
        c, s = cos(ps), sin(ps)
        a3, b3, c3 = c * us - s * vs, s * us + c * vs, rs
        e3 = (Xa + m22 * vs * rs - (d1 + q1 * abs(us)) * us) / m11
        f3 = (Ya - m11 * us * rs - (d2 + q2 * abs(vs)) * vs) / m22
        g3 = (Na - m21 * us * vs - (d3 + q3 * abs(rs)) * rs) / m33
        Xa, Ya, Na = X + w1, Y + w1, N + w1
        ps, us, vs, rs = psi + h * c3, u + h * e3, v + h * f3, r + h * g3
        c, s = cos(ps), sin(ps)
        a4, b4, c4 = c * us - s * vs, s * us + c * vs, rs
        e4 = (Xa + m22 * vs * rs - (d1 + q1 * abs(us)) * us) / m11
        f4 = (Ya - m11 * us * rs - (d2 + q2 * abs(vs)) * vs) / m22
        g4 = (Na - m21 * us * vs - (d3 + q3 * abs(rs)) * rs) / m33
        x += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        y += h6 * (b1 + 2.0 * (b2 + b3) + b4)
        psi += h6 * (c1 + 2.0 * (c2 + c3) + c4)
        u += h6 * (e1 + 2.0 * (e2 + e3) + e4)
        v += h6 * (f1 + 2.0 * (f2 + f3) + f4)
        r += h6 * (g1 + 2.0 * (g2 + g3) + g4)
    return x, y, psi, u, v, r


def model_constants(params: VehicleParams) -> tuple[float, ...]:
    """(m11, m22, m33, d_lin..., d_quad...) as Python floats, for :func:`rk4_components`."""
    return (*params.m, *params.d_lin, *params.d_quad)
