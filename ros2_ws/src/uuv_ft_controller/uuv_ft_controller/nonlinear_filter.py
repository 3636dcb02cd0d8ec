"""
Nonlinear (tracking-differentiator) filter, eq. 32, with an implicit step.

Continuous form, as printed (``K1Reading.DIVISOR``, word ``divisor``):

    k1 ad_dot = -sig^a0(ad - a_v) - sig^b0(ad - a_v),   ad(0) = a_v(0)

or with k1 read as a gain (``K1Reading.GAIN``, word ``gain``):
``ad_dot = -k1 (sig^a0 + sig^b0)``. Both are ``ad_dot = -h (sig^a0(x) + sig^b0(x))``
with x = ad - a_v and h = ``K1Reading.rate_gain(k1)`` = 1/k1 or k1.

Discretisation. With 0 < a0 < 1, sig^a0 has infinite slope at 0: an explicit
Euler step overshoots and the filter output chatters by about (h dt)^(1/(1-a0))
around a_v, and its derivative (fed straight into the control law, eq. 40) by
that over dt. The backward-Euler step used here (Acary and Brogliato 2010;
Efimov, Polyakov, Levant, Perruquetti, IEEE TAC 62(11), 2017):

    x_{k+1} + dt h (sig^a0(x_{k+1}) + sig^b0(x_{k+1})) = ad_k - a_v,k+1

has a unique root with the sign of the right-hand side and a smaller modulus
(the left side is odd and strictly increasing), so the step never overshoots a_v.
"""

from __future__ import annotations

import numpy as np

from .gains import K1Reading

__all__ = ['solve_implicit', 'NonlinearFilter']


def _solve_scalar(S: float, c: float, a0: float, b0: float, iters: int) -> float:
    """Root y in [0, S] of y + c (y^a0 + y^b0) = S for one element (Python floats)."""
    if S <= 0.0:
        return 0.0
    if c <= 0.0:
        return S
    y = min(S, (S / c) ** (1.0 / a0), (S / c) ** (1.0 / b0))
    lo, hi = 0.0, S
    for _ in range(iters):
        ya, yb = y**a0, y**b0
        phi = y + c * (ya + yb) - S
        if phi < 0.0:
            lo = y
        elif phi > 0.0:
            hi = y
        else:
            return y
        den = y + c * (a0 * ya + b0 * yb)
        # den = 0 only where y underflowed to 0 (S ~ 1e-300): bisect, as the array form does
        # with its 0/0 = nan.
        y_new = y - phi * y / den if den > 0.0 else hi
        if not lo < y_new < hi:
            y_new = 0.5 * (lo + hi)
        if abs(y_new - y) <= 1e-13 * y_new:
            return y_new
        y = y_new
    return y


def solve_implicit(
    s: np.ndarray, c: np.ndarray, a0: float, b0: float, iters: int = 60
) -> np.ndarray:
    """
    Solve ``x + c (sig^a0(x) + sig^b0(x)) = s`` element-wise for x (c >= 0).

    Newton on y = |x| from the smallest one-term solution (an upper bound of
    the root), safeguarded in the bracket [0, |s|]: a step that leaves the
    bracket is replaced by bisection. Converges to ~1e-13 relative in a few
    iterations. Small inputs (a controller node's 3 DOFs) go element by
    element on floats, large ones (the batch core) on arrays: same iteration.
    """
    s = np.asarray(s, dtype=float)
    c = np.broadcast_to(np.asarray(c, dtype=float), s.shape)
    if s.size <= 12:
        out = np.array(
            [
                _solve_scalar(abs(si), ci, a0, b0, iters)
                for si, ci in zip(s.ravel().tolist(), c.ravel().tolist())
            ]
        )
        return np.sign(s) * out.reshape(s.shape)
    S = np.abs(s)
    lo = np.zeros_like(S)
    hi = S.copy()
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        Sc = S / c
        y = np.minimum(S, np.minimum(Sc ** (1.0 / a0), Sc ** (1.0 / b0)))
        y = np.where(np.isfinite(y), y, S)
        for _ in range(iters):
            ya = y**a0
            yb = y**b0
            phi = y + c * (ya + yb) - S
            lo = np.where(phi < 0, y, lo)
            hi = np.where(phi > 0, y, hi)
            y_new = y - phi * y / (y + c * (a0 * ya + b0 * yb))
            bad = ~((y_new > lo) & (y_new < hi))
            y_new = np.where(bad, 0.5 * (lo + hi), y_new)
            y_new = np.where(phi == 0, y, y_new)
            done = np.all(np.abs(y_new - y) <= 1e-13 * y_new)
            y = y_new
            if done:
                break
    return np.sign(s) * y


class NonlinearFilter:
    """
    State ``ad`` of eq. 32 for N vehicles; :meth:`step` returns (ad, ad_dot).

    ``reading``: how k1 is read (:class:`~uuv_ft_controller.gains.K1Reading`), which gives
    the rate gain ``h``.
    """

    def __init__(
        self,
        k1: np.ndarray,
        a0: float,
        b0: float,
        dt: float,
        reading: K1Reading = K1Reading.DIVISOR,
        implicit: bool = True,
    ) -> None:
        self.reading = reading
        self.h = reading.rate_gain(np.asarray(k1, dtype=float))
        self.a0, self.b0, self.dt, self.implicit = a0, b0, dt, implicit
        self.ad: np.ndarray | None = None

    def rate(self, x: np.ndarray) -> np.ndarray:
        """ad_dot for x = ad - a_v (continuous right-hand side)."""
        return -self.h * (np.sign(x) * (np.abs(x) ** self.a0 + np.abs(x) ** self.b0))

    def step(self, a_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance to the new virtual control a_v; first call sets ad = a_v, ad_dot = 0."""
        if self.ad is None:
            self.ad = np.array(a_v, dtype=float)
            return self.ad.copy(), np.zeros_like(self.ad)
        if self.implicit:
            x = solve_implicit(self.ad - a_v, self.dt * self.h, self.a0, self.b0)
            ad_dot = self.rate(x)
        else:  # explicit Euler, kept to show the chatter it causes
            ad_dot = self.rate(self.ad - a_v)
        self.ad = self.ad + self.dt * ad_dot
        return self.ad.copy(), ad_dot
