"""
Coordinated path following: every vehicle holds the path; the team agrees on gamma and pace.

Ihle, Arcak, Fossen (Automatica 43(8), 2007) and Ghabcheloo et al. (SIAM J. Control Optim.
48(1), 2009): vehicle i tracks its slot at the path parameter gamma_i (s of nominal path
time; eta_d(gamma), the S-path evaluated at t = gamma) and the team runs consensus on gamma:

    gamma_i_dot = w_i(t) - k e_i,
    e_i = (sum_j a_ij (gamma_i - gamma_j_hat(t)) + b_i (gamma_i - gamma_0(t))) / d_i,
    gamma_j_hat(t) = gamma_j(t_j) + W_i(t) - W_i(t_j),   W_i(t) = int_0^t w_i,

w_i the pace i knows (the announced speed profile times the latest pace changes it heard),
t_j the stamp of j's last frame, gamma_0 the pinned vehicles' W. Only neighbours' values are
stale, never one's own: with z_i = gamma_i - W(t) the update is a convex combination of z_i
and delayed z_j, delay-independent stable on any graph (docs/consensus.md derives it). A
pinned vehicle learns a pace change when it happens and applies it ``pace_lead_s`` later,
so the news reaches every vehicle before it takes effect (:class:`PaceKnowledge`).
Nothing here imports ROS.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
import math
import struct

import numpy as np
from uuv_msgs_py.coordination import CoordinationSpec, pace_at, SafetySpec
from uuv_msgs_py.reference import PathReference, SPath

from .safety import SafeReference

__all__ = ['PaceKnowledge', 'PathFrame', 'CoordinatedPathFollowing', 'PathBroadcastTrigger',
           'FRAME_FORMAT']

FRAME_FORMAT = '<BBIfhBIhffBhh'
"""The modem frame (little endian, all 32 bytes): sender, seq (mod 256), stamp (ms), gamma
(s, float32), pace (1e-4), the latest pace change: version (mod 256), t_apply (ms), pace
(1e-4); x, y (m, float32); the change before it: version (0: none), t_apply (10 ms after
the stamp, int16: within 327 s of it, else not sent), pace (1e-4). Dropped from the old
32-byte frame: the body velocity (a receiver predicts gamma with the pace), the float64
stamp and the heading (nobody reads it: the path gives every slot's heading)."""

PREV_SPAN_S = 327.0
"""The older change rides along only if its t_apply is within this of the stamp (int16)."""


@dataclass(frozen=True)
class PathFrame:
    """What a vehicle broadcasts (values as the modem carries them, :meth:`pack`)."""

    sender: int
    seq: int
    stamp_s: float
    gamma: float
    pace: float
    version: int
    t_apply_s: float
    change_pace: float
    x: float
    y: float
    prev_version: int = 0
    prev_t_apply_s: float = 0.0
    prev_pace: float = 1.0

    def pack(self) -> bytes:
        dt = self.prev_t_apply_s - self.stamp_s
        pv = self.prev_version % 256 if abs(dt) <= PREV_SPAN_S else 0
        return struct.pack(FRAME_FORMAT, self.sender, self.seq % 256, round(self.stamp_s * 1e3),
                           self.gamma, round(self.pace * 1e4), self.version % 256,
                           round(self.t_apply_s * 1e3), round(self.change_pace * 1e4),
                           self.x, self.y, pv, round(dt * 100) if pv else 0,
                           round(self.prev_pace * 1e4) if pv else 10000)

    @classmethod
    def unpack(cls, data: bytes) -> 'PathFrame':
        s, q, st, g, p, v, ta, cp, x, y, pv, pdt, pp = struct.unpack(FRAME_FORMAT, data)
        return cls(s, q, st / 1e3, g, p / 1e4, v, ta / 1e3, cp / 1e4, x, y, pv,
                   st / 1e3 + pdt / 100, pp / 1e4)

    @classmethod
    def plan(cls, sender: int) -> 'PathFrame':
        """Return what the shared plan says of ``sender`` before any frame: gamma 0 at t 0."""
        return cls(int(sender), 0, 0.0, 0.0, 1.0, 0, 0.0, 1.0, 0.0, 0.0)

    def quantised(self) -> 'PathFrame':
        """Return the frame as a receiver decodes it (float32 and fixed-point rounding)."""
        return PathFrame.unpack(self.pack())


class PaceKnowledge:
    """
    The pace a vehicle knows, w(t), and its integral W(t) = int_0^t w (module docstring).

    ``announced``: segments every vehicle holds; ``unannounced``: those only a pinned vehicle
    holds (it reads them causally, :meth:`observe`); changes heard are (version, t_apply,
    factor): from t_apply the unannounced factor is ``factor``.
    """

    def __init__(self, announced=(), unannounced=(), lead_s: float = 0.0) -> None:
        self.announced = tuple(announced)
        self.unannounced = tuple(unannounced)
        self.lead_s = float(lead_s)
        self.changes: dict[int, tuple[float, float]] = {}
        self._factor_seen = 1.0
        self._rebuild()

    @property
    def version(self) -> int:
        return max(self.changes, default=0)

    def latest(self) -> tuple[int, float, float]:
        v = self.version
        return (v, *self.changes[v]) if v else (0, 0.0, 1.0)

    def previous(self) -> tuple[int, float, float]:
        """Return the change before the latest (version, t_apply, factor); version 0: none."""
        v = max((u for u in self.changes if u < self.version), default=0)
        return (v, *self.changes[v]) if v else (0, 0.0, 1.0)

    def observe(self, t: float) -> bool:
        """Read the unannounced pace now (a pinned vehicle); True if it changed (news)."""
        f = pace_at(self.unannounced, t)
        if f == self._factor_seen:
            return False
        self._factor_seen = f
        self.changes[self.version + 1] = (t + self.lead_s, f)
        self._rebuild()
        return True

    def hear(self, version: int, t_apply_s: float, factor: float) -> bool:
        """Take a change heard from a neighbour; True if it was news."""
        if version <= 0 or version in self.changes:
            return False
        self.changes[version] = (float(t_apply_s), float(factor))
        self._rebuild()
        return True

    def _rebuild(self) -> None:
        marks = {0.0}
        for s in self.announced:
            marks.update((s.from_s, s.to_s))
        marks.update(ta for ta, _ in self.changes.values())
        self._t = sorted(m for m in marks if m >= 0.0)
        self._w = [self.pace(t) for t in self._t]
        c = [0.0]
        for k in range(1, len(self._t)):
            c.append(c[-1] + self._w[k - 1] * (self._t[k] - self._t[k - 1]))
        self._c = c

    def factor(self, t: float) -> float:
        """Return the unannounced factor at t: the latest version applied by t (1 before any)."""
        best, f = -1, 1.0
        for v, (ta, fac) in self.changes.items():
            if ta <= t and v > best:
                best, f = v, fac
        return f

    def pace(self, t: float) -> float:
        """w(t), times the nominal path speed."""
        return pace_at(self.announced, t) * self.factor(t)

    def integral(self, t: float) -> float:
        """W(t) = int_0^t w (s of nominal path time); W(t) = t before 0."""
        if t <= 0.0:
            return t
        k = bisect_right(self._t, t) - 1
        return self._c[k] + self._w[k] * (t - self._t[k])


class CoordinatedPathFollowing:
    """
    The error source of one vehicle (N = 1): gamma consensus, slot, optional safety filter.

    ``path`` the shared geometry; ``offset`` d_i; ``neighbours`` (j, a_ij); ``pinning_gain``
    b_i; ``pace`` its :class:`PaceKnowledge`; ``frame`` ``world`` or ``heading`` (offsets
    turn with the path tangent); ``safety`` a SafetySpec (None: track the slot directly).
    """

    def __init__(self, vehicle: int, path: SPath, offset, neighbours, pinning_gain: float,
                 pace: PaceKnowledge, spec: CoordinationSpec, dt: float, frame: str = 'world',
                 safety: SafetySpec | None = None) -> None:
        self.vehicle = int(vehicle)
        self.path = PathReference(path)
        self.offset = np.asarray(offset, dtype=float)
        self.weights = {int(j): float(a) for j, a in neighbours}
        self.b = float(pinning_gain)
        self.pace = pace
        self.spec = spec
        self.dt = float(dt)
        self.frame = frame
        self.gamma = 0.0
        self.gamma_t = 0.0
        self.gamma_dot = pace.pace(0.0)
        # the plan is everyone's first frame (gamma_j(0) = 0): predicted from t = 0 on
        self.heard: dict[int, PathFrame] = {j: PathFrame.plan(j) for j in self.weights}
        self.safe = (SafeReference(safety, spec.reference_gain_per_s, dt)
                     if safety is not None and safety.enabled else None)
        self.sensed: list[np.ndarray] = []
        self._t_last: float | None = None

    @property
    def informed(self) -> bool:
        return True  # the plan (path, pace, start) is shared before the dive

    def receive(self, frame: PathFrame) -> bool:
        """Take a neighbour's frame (ignored if not a neighbour or not newer)."""
        j = frame.sender
        if j not in self.weights:
            return False
        old = self.heard.get(j)
        if old is not None and old.stamp_s >= frame.stamp_s:
            return False
        self.heard[j] = frame
        self.pace.hear(frame.prev_version, frame.prev_t_apply_s, frame.prev_pace)
        self.pace.hear(frame.version, frame.t_apply_s, frame.change_pace)
        return True

    def consensus_error(self, t: float) -> float:
        """e_i (module docstring), s of path time; 0 with no neighbour and not pinned."""
        acc, total = 0.0, 0.0
        W = self.pace.integral
        wt = W(t)
        for j, fr in self.heard.items():
            a = self.weights[j]
            acc += a * (self.gamma - (fr.gamma + wt - W(fr.stamp_s)))
            total += a
        if self.b > 0:
            acc += self.b * (self.gamma - wt)
            total += self.b
        return acc / total if total > 0 else 0.0

    def slot(self, gamma: float, gamma_dot: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the slot's pose and world velocity at path parameter gamma, moving gamma_dot."""
        eta_d, deta = self.path.evaluate1(gamma)
        eta_d, deta = np.array(eta_d), np.array(deta)
        self._tangent = deta  # d eta_d / d gamma (the team velocity at pace 1)
        deta = deta * gamma_dot
        d = self.offset
        if self.frame == 'heading':
            c, s = math.cos(eta_d[2]), math.sin(eta_d[2])
            p = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])
            dp = deta[2] * np.array([-p[1], p[0], 0.0])
        else:
            p, dp = d, np.zeros(3)
        return eta_d + p, deta + dp

    def errors(self, t: float, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return (eta_e, nu_d), (1, 3), at pose ``eta``; advances gamma to the next sample.

        A second call at the same t (the batch core's error on the true pose) reuses the
        reference of the first and advances nothing.
        """
        e, nd = self.errors1(t, np.asarray(eta, dtype=float).reshape(3).tolist())
        return np.array([e]), np.array([nd])

    def errors1(self, t: float, eta_i) -> tuple[tuple, tuple]:
        """:meth:`errors` on floats: (eta_e, nu_d) as 3-tuples at pose ``eta_i`` (3 floats)."""
        if self._t_last is not None and t == self._t_last:
            ref, nu_d = self._cached
        else:
            ref, nu_d = self._advance(t, eta_i)
        # wrap_angle on a float: Python's % is numpy's mod (fmod, then the sign of 2 pi)
        e_psi = math.pi - (math.pi - (eta_i[2] - ref[2])) % (2.0 * math.pi)
        return (eta_i[0] - ref[0], eta_i[1] - ref[1], e_psi), nu_d

    def _advance(self, t: float, eta_i) -> tuple[tuple, tuple]:
        if self.b > 0 and self.pace.unannounced:
            self.pace.observe(t)
        e = self.consensus_error(t)
        w = self.pace.pace(t)
        self.gamma_dot = gd = w - self.spec.k_gamma_per_s * e
        # slot() on floats (its element-wise numpy operations, in its order: bit for bit)
        (ex, ey, ez), (tx, ty, tz) = self.path.evaluate1(self.gamma)
        self._tangent = (tx, ty, tz)
        vx, vy, vz = tx * gd, ty * gd, tz * gd
        d0, d1, d2 = self.offset.tolist()
        if self.frame == 'heading':
            c, s = math.cos(ez), math.sin(ez)
            p0, p1 = c * d0 - s * d1, s * d0 + c * d1
            goal = (ex + p0, ey + p1, ez + d2)
            goal_dot = (vx + vz * -p1, vy + vz * p0, vz + vz * 0.0)
        else:
            goal = (ex + d0, ey + d1, ez + d2)
            goal_dot = (vx + 0.0, vy + 0.0, vz + 0.0)
        if self.safe is None:
            ref, nu_d = goal, goal_dot
        else:
            p_r, u = self.safe.step(eta_i, goal[:2], goal_dot[:2], self.sensed,
                                    (tx * w, ty * w))
            ref = (float(p_r[0]), float(p_r[1]), goal[2])
            nu_d = (float(u[0]), float(u[1]), goal_dot[2])
        self.gamma_t = self.gamma  # gamma at t (what a frame stamped t carries)
        self.gamma += self.dt * gd
        self._t_last, self._cached = t, (ref, nu_d)
        return ref, nu_d


class PathBroadcastTrigger:
    """
    When a vehicle broadcasts its :class:`PathFrame` (at a medium-access opportunity).

    The plan is everyone's first frame (gamma 0 at t 0), so a vehicle speaks only for: a
    pace change its listeners have not shown they know ('pace'), told again at the next
    ``news_repeats`` opportunities unless every listener has shown it meanwhile ('repeat': a
    sender cannot know a frame was lost; a listener it hears shows a change by carrying it);
    the receivers' prediction of its gamma (its last frame advanced with its pace) off by
    ``drift_m`` along the path ('drift'); ``max_silence_s`` without a frame ('silence').
    ``listeners``: the vehicles that hear it (None: unknown, never shown); with none it never
    speaks.
    """

    def __init__(self, spec: CoordinationSpec, channel, vehicle: int, n_vehicles: int,
                 dt: float, speed_mps: float, listeners=None) -> None:
        self.spec = spec
        self.channel = channel
        self.vehicle = int(vehicle)
        self.n = int(n_vehicles)
        self.dt = float(dt)
        self.dt_ns = int(round(dt * 1e9))
        self.airtime_ns = int(round(channel.airtime_s * 1e9))
        self.speed = float(speed_mps)
        self.listeners = None if listeners is None else tuple(int(j) for j in listeners)
        self.busy_until_ns = 0
        self.seq = 0
        self.last = PathFrame.plan(self.vehicle)
        self.told = 0  # the latest change version told (or shown by every listener)
        self.repeats_left = 0
        self.causes: dict[str, int] = {}

    def shown(self, src: CoordinatedPathFollowing, version: int) -> bool:
        """Return True if every listener's last frame that ``src`` heard carries ``version``."""
        if self.listeners is None:
            return False
        heard = src.heard
        return all(j in heard and heard[j].version >= version % 256 for j in self.listeners)

    def _cause(self, t: float, src: CoordinatedPathFollowing, version: int) -> str:
        if version > self.told:
            if not self.shown(src, version):
                return 'pace'
            self.told, self.repeats_left = version, 0
        if self.repeats_left > 0:
            if not self.shown(src, version):
                return 'repeat'
            self.repeats_left = 0
        W = src.pace.integral
        hat = self.last.gamma + W(t) - W(self.last.stamp_s)
        if self.speed * abs(hat - src.gamma_t) >= self.spec.drift_m:
            return 'drift'
        if (self.spec.max_silence_s > 0
                and t - self.last.stamp_s >= self.spec.max_silence_s - 1e-9):
            return 'silence'
        return ''

    def speak(self, k: int, src: CoordinatedPathFollowing, eta) -> PathFrame | None:
        """Return the frame to send at sample k, or None."""
        if self.listeners == ():
            return None  # nobody hears it (the last vehicle of a directed chain)
        if not self.channel.may_start(self.vehicle, self.n, k, self.dt_ns, self.busy_until_ns):
            return None
        t = k * self.dt
        version, t_apply, factor = src.pace.latest()
        cause = self._cause(t, src, version)
        if not cause:
            return None
        if version > self.told:
            self.told, self.repeats_left = version, self.spec.news_repeats
        else:
            self.repeats_left = max(0, self.repeats_left - 1)
        self.seq += 1
        eta = np.asarray(eta, dtype=float).reshape(3)
        frame = PathFrame(self.vehicle, self.seq, t, src.gamma_t, src.pace.pace(t), version,
                          t_apply, factor, float(eta[0]), float(eta[1]),
                          *src.pace.previous()).quantised()
        self.last = frame
        self.busy_until_ns = k * self.dt_ns + self.airtime_ns
        self.causes[cause] = self.causes.get(cause, 0) + 1
        return frame
