"""The safety filter's float forms against the numpy expressions they replace, bit for bit."""

from __future__ import annotations

import numpy as np
from uuv_ft_controller.safety import _hildreth, _inside, hildreth
from uuv_msgs_py.reference import PathReference, SPath


def _numpy_inside(ux, uy, rows):
    A = np.array([r[:2] for r in rows])
    b = np.array([r[2] for r in rows])
    return bool(np.all(A @ np.array([ux, uy]) <= b + 1e-12))


def test_inside_decides_as_numpy_also_on_the_boundary():
    rng = np.random.default_rng(11)
    boundary = 0
    for _ in range(4000):
        m = int(rng.integers(1, 6))
        rows = [tuple(v) for v in (rng.standard_normal((m, 3)) * 3.0).tolist()]
        ux, uy = (rng.standard_normal(2) * 1.5).tolist()
        if rng.random() < 0.5:  # put u on a row's bound (to the last bits)
            ax, ay, _ = rows[0]
            rows[0] = (ax, ay, ax * ux + ay * uy - 1e-12 * float(rng.integers(0, 2)))
            boundary += 1
        assert _inside(ux, uy, rows) == _numpy_inside(ux, uy, rows)
    assert boundary > 1000


def _hildreth_with_max(u_nom, A, b, sweeps=60, tol=1e-10):
    """Return the sweep as first written (max(), norms by index): the float form's reference."""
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
    return ux, uy


def test_hildreth_is_the_sweep_as_first_written_to_the_bit():
    rng = np.random.default_rng(5)
    for _ in range(500):
        m = int(rng.integers(1, 12))
        A = rng.standard_normal((m, 2))
        A[rng.random(m) < 0.1] = 0.0  # a row of norm 0 is skipped
        b = rng.standard_normal(m)
        u0 = rng.standard_normal(2) * 2.0
        want = _hildreth_with_max(u0, A, b)
        assert tuple(hildreth(u0, A, b).tolist()) == want
        rows = [(float(a[0]), float(a[1]), float(bk)) for a, bk in zip(A, b)]
        assert _hildreth(float(u0[0]), float(u0[1]), rows) == want


def test_evaluate1_with_its_kept_segment_is_a_fresh_evaluation():
    path = SPath(line_m=30.0, radius_m=15.0, speed_mps=1.0)
    kept = PathReference(path)
    rng = np.random.default_rng(3)
    ts = np.concatenate([np.arange(0.0, 80.0, 0.01), rng.uniform(0.0, 300.0, 500)])
    fresh = PathReference(path)  # its grid blocks cached alike, its segment never kept
    for k, t in enumerate(ts.tolist()):
        fresh._seg = None
        got = kept.evaluate1(t)
        assert got == fresh.evaluate1(t)
        if k % 16 == 0 or k >= 8000:  # a new object (no cache at all): 1 ms each
            assert got == PathReference(path).evaluate1(t)
