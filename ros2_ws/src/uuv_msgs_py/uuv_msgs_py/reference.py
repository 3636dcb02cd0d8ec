"""
The reference path, geometry and evaluation in one place: what both sides and the analysis use.

:class:`SPath` is the paper's S-shaped path (the mission's ``path`` section); the reference node
publishes :func:`path_samples` on ``/reference/path``; the controllers, the batch core and the
analysis evaluate the path itself (:class:`PathReference`), and a viewer or the analysis of a
bag rebuilds it from the poses carried (:class:`SampledReference`). Reference pose
eta_d = [x_d, y_d, psi_d] in world ENU (m, m, rad), psi_d the path tangent; eta_d_dot its time
derivative.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Protocol

import numpy as np

__all__ = [
    'SPath',
    'SampledReference',
    'PathReference',
    'wrap_angle',
    'reference_for',
    'path_samples',
    'PATH_SAMPLE_S',
    'PATH_MARGIN_S',
]

PATH_SAMPLE_S = 0.1
"""Spacing (s) of the poses in /reference/path."""

PATH_MARGIN_S = 10.0
"""The path is sampled this long past the mission end, so controllers never extrapolate."""


@dataclass(frozen=True)
class SPath:
    """Analytic S-path: line, left half-circle, line, right half-circle."""

    line_m: float = 30.0
    radius_m: float = 15.0
    speed_mps: float = 1.0
    start: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ('line_m', 'radius_m', 'speed_mps'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'path.{name} = {v!r}: allowed a finite number > 0')

    @property
    def length_m(self) -> float:
        return 2.0 * self.line_m + 2.0 * math.pi * self.radius_m

    @property
    def duration_s(self) -> float:
        """Time to run the whole path at ``speed_mps``."""
        return self.length_m / self.speed_mps

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(eta_d, eta_d_dot) at time(s) t (s); shapes t.shape + (3,)."""
        t = np.asarray(t, dtype=float)
        U, R, Ll = self.speed_mps, self.radius_m, self.line_m
        s = U * t
        arc = math.pi * R
        x0, y0 = self.start
        x = np.empty_like(s)
        y = np.empty_like(s)
        psi = np.empty_like(s)
        r = np.zeros_like(s)
        # Segment 1: line east (also before t = 0: extrapolated).
        s1 = s <= Ll
        x[s1], y[s1], psi[s1] = x0 + s[s1], y0, 0.0
        # Segment 2: left turn, centre (x0 + Ll, y0 + R).
        s2 = (s > Ll) & (s <= Ll + arc)
        th = (s[s2] - Ll) / R
        x[s2] = x0 + Ll + R * np.sin(th)
        y[s2] = y0 + R - R * np.cos(th)
        psi[s2] = th
        r[s2] = U / R
        # Segment 3: line west at y0 + 2R.
        s3 = (s > Ll + arc) & (s <= 2 * Ll + arc)
        x[s3] = x0 + Ll - (s[s3] - Ll - arc)
        y[s3] = y0 + 2 * R
        psi[s3] = math.pi
        # Segment 4: right turn, centre (x0, y0 + 3R).
        s4 = (s > 2 * Ll + arc) & (s <= 2 * Ll + 2 * arc)
        th = (s[s4] - 2 * Ll - arc) / R
        x[s4] = x0 - R * np.sin(th)
        y[s4] = y0 + 3 * R - R * np.cos(th)
        psi[s4] = math.pi - th
        r[s4] = -U / R
        # After the path: straight east from (x0, y0 + 4R).
        s5 = s > 2 * Ll + 2 * arc
        x[s5] = x0 + (s[s5] - 2 * Ll - 2 * arc)
        y[s5] = y0 + 4 * R
        psi[s5] = 0.0
        eta = np.stack([x, y, psi], axis=-1)
        eta_dot = np.stack([U * np.cos(psi), U * np.sin(psi), r], axis=-1)
        return eta, eta_dot

    def sample(
        self, dt: float = 0.1, duration_s: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return times (s) and poses (K, 3) every ``dt`` over [0, duration] (/reference/path)."""
        duration = self.duration_s if duration_s is None else duration_s
        k = int(math.ceil(duration / dt - 1e-9))
        t = np.arange(k + 1) * dt
        return t, self.evaluate(t)[0]


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap to (-pi, pi]."""
    a = np.asarray(a, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _hermite(t, t0, t1, p0, p1, m0, m1) -> tuple[np.ndarray, np.ndarray]:
    """Return the cubic Hermite position and velocity at t (K,) on [t0, t1] (K,) per row."""
    h = (t1 - t0)[:, None]
    s = ((t - t0) / (t1 - t0))[:, None]
    s_c = np.clip(s, 0, 1)
    h00 = 2 * s_c**3 - 3 * s_c**2 + 1
    h10 = s_c**3 - 2 * s_c**2 + s_c
    h01 = -2 * s_c**3 + 3 * s_c**2
    h11 = s_c**3 - s_c**2
    pos = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1
    d00 = 6 * s_c**2 - 6 * s_c
    d10 = 3 * s_c**2 - 4 * s_c + 1
    d01 = -6 * s_c**2 + 6 * s_c
    d11 = 3 * s_c**2 - 2 * s_c
    vel = (d00 * p0 + d01 * p1) / h + d10 * m0 + d11 * m1
    return pos, vel


class SampledReference:
    """
    Reference rebuilt from time-stamped poses (times strictly increasing, s).

    Cubic Hermite on each coordinate (yaw unwrapped first) with slopes from
    central differences; linear extrapolation outside the sampled span.
    """

    def __init__(self, times: np.ndarray, poses: np.ndarray) -> None:
        t = np.asarray(times, dtype=float)
        p = np.array(poses, dtype=float)
        if t.ndim != 1 or p.shape != (t.size, 3) or t.size < 2:
            raise ValueError(f'need K >= 2 times and (K, 3) poses, got {t.shape} and {p.shape}')
        if not np.all(np.diff(t) > 0):
            raise ValueError('reference times must be strictly increasing')
        if not np.all(np.isfinite(p)):
            raise ValueError('reference poses must be finite')
        p[:, 2] = np.unwrap(p[:, 2])
        self.t, self.p = t, p
        m = np.empty_like(p)
        m[1:-1] = (p[2:] - p[:-2]) / (t[2:] - t[:-2])[:, None]
        m[0] = (p[1] - p[0]) / (t[1] - t[0])
        m[-1] = (p[-1] - p[-2]) / (t[-1] - t[-2])
        self.m = m

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(eta_d, eta_d_dot) at time(s) t, shapes t.shape + (3,)."""
        tq = np.asarray(t, dtype=float)
        flat = np.atleast_1d(tq).ravel()
        i = np.clip(np.searchsorted(self.t, flat, side='right') - 1, 0, self.t.size - 2)
        pos, vel = _hermite(flat, self.t[i], self.t[i + 1], self.p[i], self.p[i + 1],
                            self.m[i], self.m[i + 1])
        # Linear extrapolation outside [t_0, t_K].
        before = flat < self.t[0]
        after = flat > self.t[-1]
        pos = np.where(before[:, None], self.p[0] + self.m[0] * (flat - self.t[0])[:, None], pos)
        vel = np.where(before[:, None], self.m[0], vel)
        pos = np.where(after[:, None], self.p[-1] + self.m[-1] * (flat - self.t[-1])[:, None], pos)
        vel = np.where(after[:, None], self.m[-1], vel)
        shape = tq.shape + (3,)
        return pos.reshape(shape), vel.reshape(shape)


class PathReference:
    """
    The S-path's sampled reference, computed where it is asked for: missions of any length.

    The same cubic Hermite interpolation as :class:`SampledReference` on the grid
    t_i = i PATH_SAMPLE_S (poses from :meth:`SPath.evaluate`, central-difference slopes, a
    forward difference at t_0, linear extrapolation before t_0), so for every t in the span
    that /reference/path used to carry the two agree bit for bit (a test checks it); but
    nothing is sampled ahead, so start-up time and memory do not grow with the mission. After
    the S the path runs straight on, for as long as the mission lasts.
    """

    BLOCK = 2048
    """Grid poses are computed (and cached) in blocks of this many samples."""
    CACHED_BLOCKS = 4
    """Blocks kept between calls (bounded memory, whatever the mission's length)."""

    def __init__(self, path: SPath, dt: float = PATH_SAMPLE_S) -> None:
        self.path = path
        self.dt = float(dt)
        self._blocks: dict[int, np.ndarray] = {}  # block -> (BLOCK, 3) poses, insertion = age
        self._rows: dict[int, list] = {}  # block -> the same poses as lists of floats
        self._seg: tuple | None = None  # evaluate1's last grid segment (_segment)

    def _block(self, b: int) -> np.ndarray:
        poses = self._blocks.pop(b, None)
        if poses is None:
            i = np.arange(b * self.BLOCK, (b + 1) * self.BLOCK)
            poses = self.path.evaluate(i.astype(float) * self.dt)[0]
        self._blocks[b] = poses  # most recent last
        return poses

    def _grid(self, i: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the grid times i dt and the path's poses there (cached by block)."""
        blocks = i // self.BLOCK
        out = np.empty((i.size, 3))
        for b in np.unique(blocks).tolist():
            sel = blocks == b
            out[sel] = self._block(b)[i[sel] - b * self.BLOCK]
        while len(self._blocks) > self.CACHED_BLOCKS:
            self._blocks.pop(next(iter(self._blocks)))
        return i.astype(float) * self.dt, out

    def _slope(self, i: np.ndarray) -> np.ndarray:
        """Return the Hermite slope at grid index i (SampledReference's m[i])."""
        lo = np.where(i > 0, i - 1, 0)
        hi = i + 1
        t_lo, p_lo = self._grid(lo)
        t_hi, p_hi = self._grid(hi)
        return (p_hi - p_lo) / (t_hi - t_lo)[:, None]

    def _pose1(self, i: int) -> list:
        """Return grid pose i as a list of floats (blocks cached as for :meth:`_grid`)."""
        b, j = divmod(i, self.BLOCK)
        rows = self._rows.get(b)
        if rows is None:
            rows = self._rows[b] = self._block(b).tolist()
            while len(self._rows) > self.CACHED_BLOCKS:
                self._rows.pop(next(iter(self._rows)))
            while len(self._blocks) > self.CACHED_BLOCKS:
                self._blocks.pop(next(iter(self._blocks)))
        return rows[j]

    def _segment(self, i: int) -> tuple:
        """Return and keep grid segment i's (i, t0, h, p0, p1, slopes m0, m1) for evaluate1."""
        dt = self.dt
        lo = max(i - 1, 0)
        p_lo, p0, p1, p2 = self._pose1(lo), self._pose1(i), self._pose1(i + 1), self._pose1(i + 2)
        t_lo, t0, t1, t2 = float(lo) * dt, float(i) * dt, float(i + 1) * dt, float(i + 2) * dt
        ms0 = [(p1[k] - p_lo[k]) / (t1 - t_lo) for k in range(3)]
        ms1 = [(p2[k] - p0[k]) / (t2 - t0) for k in range(3)]
        self._seg = (i, t0, t1 - t0, p0, p1, ms0, ms1)
        return self._seg

    def evaluate1(self, t: float) -> tuple[tuple, tuple]:
        """
        (eta_d, eta_d_dot) at one time t, as tuples of floats: :meth:`evaluate` on floats.

        The controller node's per-sample path (scalar.py); the same grid, slopes and Hermite
        terms in the same order of operations (a test pins the two within 1e-12).
        """
        t = float(t)
        if t < 0.0:  # before the path starts (linear extrapolation): the array form
            p, v = self.evaluate(t)
            return tuple(p.tolist()), tuple(v.tolist())
        dt = self.dt
        i = int(math.floor(t / dt))
        if float(i + 1) * dt <= t:
            i += 1
        if float(i) * dt > t:
            i -= 1
        i = max(i, 0)
        seg = self._seg if self._seg is not None and self._seg[0] == i else self._segment(i)
        _, t0, h, p0, p1, ms0, ms1 = seg
        s = (t - t0) / h
        s_c = min(max(s, 0.0), 1.0)
        s2, s3 = s_c**2, s_c**3
        h00 = 2 * s3 - 3 * s2 + 1
        h10 = s3 - 2 * s2 + s_c
        h01 = -2 * s3 + 3 * s2
        h11 = s3 - s2
        d00 = 6 * s2 - 6 * s_c
        d10 = 3 * s2 - 4 * s_c + 1
        d01 = -6 * s2 + 6 * s_c
        d11 = 3 * s2 - 2 * s_c
        h10, h11 = h10 * h, h11 * h  # h10 h m0 is (h10 h) m0
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2), (e0, e1, e2) = p0, p1, ms0, ms1
        return ((h00 * a0 + h10 * c0 + h01 * b0 + h11 * e0,
                 h00 * a1 + h10 * c1 + h01 * b1 + h11 * e1,
                 h00 * a2 + h10 * c2 + h01 * b2 + h11 * e2),
                ((d00 * a0 + d01 * b0) / h + d10 * c0 + d11 * e0,
                 (d00 * a1 + d01 * b1) / h + d10 * c1 + d11 * e1,
                 (d00 * a2 + d01 * b2) / h + d10 * c2 + d11 * e2))

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(eta_d, eta_d_dot) at time(s) t, shapes t.shape + (3,)."""
        tq = np.asarray(t, dtype=float)
        flat = np.atleast_1d(tq).ravel()
        i = np.floor(flat / self.dt).astype(np.int64)
        i = np.where((i + 1).astype(float) * self.dt <= flat, i + 1, i)  # the grid's own floats
        i = np.where(i.astype(float) * self.dt > flat, i - 1, i)
        i = np.maximum(i, 0)
        # One look-up of the grid poses i - 1 (i at t_0), i, i + 1, i + 2 (a controller asks
        # for one time per sample: this is on its per-sample path).
        k = i.size
        tg, pg = self._grid(np.concatenate([np.maximum(i - 1, 0), i, i + 1, i + 2]))
        t_lo, t0, t1, t2 = (tg[j * k:(j + 1) * k] for j in range(4))
        p_lo, p0, p1, p2 = (pg[j * k:(j + 1) * k] for j in range(4))
        m0 = (p1 - p_lo) / (t1 - t_lo)[:, None]
        m1 = (p2 - p0) / (t2 - t0)[:, None]
        pos, vel = _hermite(flat, t0, t1, p0, p1, m0, m1)
        before = flat < 0.0
        if before.any():
            z = np.zeros(1, dtype=np.int64)
            _, pz = self._grid(z)
            mz = self._slope(z)
            pos = np.where(before[:, None], pz + mz * flat[:, None], pos)
            vel = np.where(before[:, None], mz, vel)
        shape = tq.shape + (3,)
        return pos.reshape(shape), vel.reshape(shape)


class HasPath(Protocol):
    """What :func:`reference_for` and :func:`path_samples` read of a mission."""

    path: SPath

    @property
    def mission_duration_s(self) -> float:
        """Return the mission's length (s)."""


def reference_for(mission: HasPath) -> PathReference:
    """Return the reference the controllers track (and the batch core, and the analysis)."""
    return PathReference(mission.path)


def path_samples(mission: HasPath) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the poses /reference/path carries, for viewers: a bounded size, any mission length.

    Times (s) and (K, 3) poses every PATH_SAMPLE_S, to the mission end or the end of the S,
    whichever comes first, plus PATH_MARGIN_S (after the S the path runs straight on). The
    controllers and the analysis evaluate the path itself (:class:`PathReference`).
    """
    horizon = min(mission.mission_duration_s, mission.path.duration_s) + PATH_MARGIN_S
    return mission.path.sample(PATH_SAMPLE_S, horizon)
