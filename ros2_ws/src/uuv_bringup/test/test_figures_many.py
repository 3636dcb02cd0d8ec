"""
The analysis figures read at 30 vehicles and stay readable at 3 (issue 24; no ROS, no bag).

Synthetic analyses: N vehicles line abreast 3 m apart on the S-path (uuv_bringup's
reference), each starting 5 m behind its slot and closing on it, events every 0.5 s. Every
figure is drawn, caught before it is closed, and measured: legend entries (at most a bound,
none per vehicle beyond six), a colour bar beyond six vehicles and none below, legends
outside every plotting area (so they cover no curve), planar axes fitted to the data.
Not a pixel comparison.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from uuv_bringup.analysis import bag_analysis as A
from uuv_bringup.analysis import consensus_metrics as C
from uuv_bringup.analysis import figures as F
from uuv_bringup.analysis import figures_network as FN
from uuv_bringup.analysis.figures_style import LEGEND_MAX_VEHICLES, VehicleColours
from uuv_msgs_py.reference import PathReference, SPath

DT = 0.05
T_END = 20.0
LEGEND_BOUND = 12
"""The most entries any legend may have (30 vehicles make 60 today's way)."""


def analysis(n: int) -> A.BagAnalysis:
    """Return a synthetic :class:`BagAnalysis` of ``n`` vehicles (module docstring)."""
    ref = PathReference(SPath())
    t = np.arange(0.0, T_END + DT / 2, DT)
    t_ns = np.round(t * 1e9).astype(np.int64)
    eta_d0, nu_d = ref.evaluate(t)
    vehicles = {}
    for i in range(1, n + 1):
        off = np.array([0.0, 3.0 * (i - (n + 1) / 2), 0.0])
        eta_d = eta_d0 + off
        behind = 5.0 * np.exp(-t / (2.0 + 0.05 * i))
        eta = eta_d.copy()
        eta[:, 0] -= behind
        nu = np.column_stack([nu_d[:, 0], np.zeros_like(t), np.zeros_like(t)])
        ev = t_ns[::10]
        tau = np.column_stack([100.0 * np.cos(ev * 1e-9 + i), np.zeros(ev.size),
                               np.sin(ev * 1e-9)])
        v = A.VehicleSeries(f'uuv_{i}', t_ns, eta, nu, ev, tau, ev.size, offset=off,
                            eta_d=eta_d, nu_d=nu_d)
        v.position_error = np.linalg.norm(eta[:, :2] - eta_d[:, :2], axis=1)
        v.yaw_error = eta[:, 2] - eta_d[:, 2]
        v.tau_held = np.zeros((t.size, 3))
        vehicles[v.name] = v
    a = A.BagAnalysis(Path(f'synthetic{n}'), f'synthetic{n}', vehicles, ref, None, None, {})
    vm = {name: A._vehicle_metrics(v, 0.1) for name, v in vehicles.items()}
    a.metrics = {'fleet': A._fleet_metrics(a, vm), 'vehicles': vm}
    return a


@pytest.fixture
def caught(monkeypatch):
    """Catch every figure at its save (drawn, so extents are known) instead of writing it."""
    figs = []

    def keep(fig, path):
        fig.canvas.draw()
        figs.append(fig)
        return path
    monkeypatch.setattr(F, '_save', keep)
    monkeypatch.setattr(FN, '_save', keep)
    yield figs
    import matplotlib.pyplot as plt
    for f in figs:
        plt.close(f)


def _legends(fig) -> list:
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + fig.legends


def _plot_axes(fig) -> list:
    return [ax for ax in fig.axes if ax.get_label() != '<colorbar>']


def _colour_bars(fig) -> int:
    return sum(1 for ax in fig.axes if ax.get_label() == '<colorbar>')


def _check_readable(fig, n: int) -> None:
    """Legends short and outside every plotting area; a colour bar exactly when n > 6."""
    r = fig.canvas.get_renderer()
    for leg in _legends(fig):
        texts = [t.get_text() for t in leg.get_texts()]
        assert len(texts) <= LEGEND_BOUND, texts
        if n > LEGEND_MAX_VEHICLES:
            assert not any(t.startswith('uuv_') for t in texts), texts
        box = leg.get_window_extent(r)
        for ax in _plot_axes(fig):
            assert not box.overlaps(ax.get_window_extent(r)), (texts, ax.get_ylabel())
    assert (_colour_bars(fig) >= 1) == (n > LEGEND_MAX_VEHICLES)


@pytest.mark.parametrize('n', [3, 30])
def test_every_per_bag_figure_reads(tmp_path, caught, n):
    a = analysis(n)
    files = F.make_figures([a], tmp_path)
    assert len(caught) == len(files) == 7  # five per bag, two across bags (no consensus)
    for fig in caught:
        _check_readable(fig, n)
    if n == 3:  # the vehicles are named in a legend
        names = {t.get_text() for fig in caught[:1] for leg in _legends(fig)
                 for t in leg.get_texts()}
        assert {'uuv_1', 'uuv_2', 'uuv_3'} <= names


@pytest.mark.parametrize('n', [3, 30])
def test_trajectories_fit_the_data(tmp_path, caught, n):
    a = analysis(n)
    F.plot_trajectories(a, tmp_path / 't.png')
    fig = caught[0]
    ax = _plot_axes(fig)[0]
    xy = np.concatenate([v.eta[:, :2] for v in a.vehicles.values()]
                        + [v.eta_d[:, :2] for v in a.vehicles.values()])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    span = float(np.max(hi - lo))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for got, want, sign in ((x0, lo[0], -1), (x1, hi[0], 1), (y0, lo[1], -1), (y1, hi[1], 1)):
        assert 0.0 <= sign * (got - want) <= 0.1 * span, (got, want)
    # equal aspect, and the box takes the data's shape: no thin strip under a legend
    box = ax.get_window_extent(fig.canvas.get_renderer())
    data_ratio = (y1 - y0) / (x1 - x0)
    assert box.height / box.width == pytest.approx(data_ratio, rel=0.02)
    assert box.height > 0.5 * fig.bbox.height or box.width > 0.5 * fig.bbox.width


def test_position_errors_one_panel_per_bag_beyond_six(tmp_path, caught):
    F.plot_position_errors([analysis(30)], tmp_path / 'e.png')
    assert len(_plot_axes(caught[0])) == 1
    F.plot_position_errors([analysis(3)], tmp_path / 'e3.png')
    assert len(_plot_axes(caught[1])) == 3


def test_overlay_of_two_bags_has_one_entry_per_bag(tmp_path, caught):
    a, b = analysis(30), analysis(30)
    b.label = 'second'
    F.plot_trajectories_overlay([a, b], tmp_path / 'o.png')
    texts = [t.get_text() for leg in _legends(caught[0]) for t in leg.get_texts()]
    assert sum(1 for t in texts if t.startswith(('synthetic30', 'second'))) == 2


def test_colours_follow_the_vehicle_index():
    few, many = VehicleColours(3), VehicleColours(30)
    assert not few.many and many.many
    assert few.label('uuv_1') == 'uuv_1' and many.label('uuv_1') is None
    assert len({many(i) for i in range(1, 31)}) == 30  # thirty distinct colours


# ------------------------------------------------------------------ network figures, 30 vehicles


def _team(n: int = 30, k: int = 401):
    t = np.linspace(0.0, 40.0, k)
    ref = PathReference(SPath())
    off = np.array([[0.0, 3.0 * (i - (n + 1) / 2), 0.0] for i in range(1, n + 1)])
    eta_d = ref.evaluate(t)[0]
    eta = np.repeat(eta_d[:, None, :], n, axis=1)
    eta[:, :, :2] += off[None, :, :2]
    eta[:, :, 0] -= 4.0 * np.exp(-t / 5.0)[:, None] * (1 + np.arange(n) / n)
    return t, eta, off, eta_d, ref


def test_formation_errors_of_435_pairs_are_a_band(tmp_path, caught):
    t, eta, off, eta_d, _ = _team()
    pairs = C.all_pairs(30)
    pe = C.pair_errors(eta, off, pairs, eta_d)
    FN.plot_formation_errors(t, pe, pairs, tmp_path / 'f.png', tolerance=0.5, t_from=20.0)
    fig = caught[0]
    _check_readable(fig, 3)  # no colour bar: a band over pairs, not a colour per pair
    texts = [x.get_text() for leg in _legends(fig) for x in leg.get_texts()]
    assert 'range over the 435 pairs' in texts and 'worst pair at each sample' in texts
    # the worst pair after 20 s is drawn alone: 1-30 (the spread of the catch-up grows with i)
    assert any(x.startswith('pair 1-30: the largest after') for x in texts), texts
    lo, hi = _plot_axes(fig)[0].get_ylim()
    assert lo <= max(pe.min(), 1e-6) and hi >= pe.max()


@pytest.mark.parametrize('n', [3, 30])
def test_separation_reads(tmp_path, caught, n):
    t, eta, *_ = _team(n)
    sep = C.separation(eta)
    FN.plot_separation(t, sep, tmp_path / 's.png', safety_distance_m=2.0)
    fig = caught[0]
    _check_readable(fig, 3)  # the band has no colour bar either
    texts = [x.get_text() for leg in _legends(fig) for x in leg.get_texts()]
    if n == 30:
        assert 'the closest pair of the team (min over all pairs)' in texts
        line = [ln for ln in _plot_axes(fig)[0].get_lines()
                if ln.get_label().startswith('the closest pair')][0]
        np.testing.assert_allclose(line.get_ydata(), sep.closest_m.min(axis=1))
    else:
        assert sum(1 for x in texts if x.endswith('to its nearest')) == n


def test_lag_figure_names_the_lag(tmp_path, caught):
    from uuv_msgs_py.coordination import parse_speed_profile
    t, eta, off, eta_d, ref = _team()
    lag = C.along_path_lag(t, eta, off, ref)
    se = C.slot_error(t, eta, off, eta_d)
    prof = parse_speed_profile([{'from_s': 10.0, 'to_s': 20.0, 'scale': 0.8}])
    FN.plot_along_path_lag(t, lag, se, tmp_path / 'l.png', prof, 1.0)
    fig = caught[0]
    _check_readable(fig, 3)
    assert 'along-path lag' in fig.get_suptitle() and 'nominal timing' in fig.get_suptitle()
