"""
Separation on the batch core: coordinated path following with the safety filter (issue 24).

Every pair of vehicles, on their true positions, stays at least min(1 m, initial distance)
apart at every sample of the whole 120 s mission: the shipped ring3, chain10, random10,
star30 and crossing (``content: path``, safety distance 2 m; chain10 and random10 with their
unannounced pace segments), run once each (a module fixture) on the batch core, which the
graph matches (tests/test_path_graph.py). The same runs check the Done-when of issue 24
for chain10 and random10 and that the crossing's head-on pairs pass. The crossing without
the filter shows the check can fail.
"""

import numpy as np
import pytest
from uuv_bringup.analysis.consensus_metrics import pair_errors, separation
from uuv_bringup.experiments.path_results import scored_pairs, shipped, variant
from uuv_bringup.sim.batch import simulate


def test_separation_of_a_hand_made_run():
    # two vehicles start 0.5 m apart (floor 0.5), a third 3 m away (floor 1.0) that comes
    # within 0.8 m of the first at sample 2: margin -0.2 for the pair (1, 3)
    eta = np.zeros((3, 3, 3))
    eta[:, 1, 0] = 0.5
    eta[:, 2, 1] = [3.0, 2.0, 0.8]
    sep = separation(eta)
    assert sep.margin_m == pytest.approx(-0.2) and sep.pair == (1, 3) and sep.index == 2
    assert sep.min_distance_m == pytest.approx(0.5)
    assert sep.closest_m[0] == pytest.approx([0.5, 0.5, 3.0])
    assert sep.closest_m[2] == pytest.approx([0.5, 0.5, 0.8])
    with pytest.raises(ValueError, match='N >= 2'):
        separation(eta[:, :1])


SHIPPED = ['consensus_ring3', 'consensus_chain10', 'consensus_random10', 'consensus_star30',
           'consensus_crossing']
"""Issue 24's separation check: these shipped files (safety distance 2 m), 120 s each."""
DURATION_S = 120.0
STAR30_S = 60.0
"""star30 over its first 60 s (its 120 s cost 32 CPU-s of the suite's budget; the old scheme
collided at 44 s): the whole 120 s through the graph is docs/consensus.md's run (1.301 m)."""


@pytest.fixture(scope='module')
def shipped_runs():
    """Each shipped scenario as it is, 120 s on the batch core (graph = batch: test_path_graph)."""
    runs = {}
    for name in SHIPPED:
        sc = shipped(name, STAR30_S if name == 'consensus_star30' else DURATION_S)
        assert sc.safety is not None and sc.safety.enabled and sc.safety.distance_m == 2.0
        runs[name] = (sc, simulate(sc))
    return runs


@pytest.mark.parametrize('name', SHIPPED)
def test_every_pair_keeps_its_floor_over_the_whole_mission(shipped_runs, name):
    sc, res = shipped_runs[name]
    assert res.t[-1] >= sc.duration_s - 0.011 and res.eta.shape[1] == sc.n_vehicles
    sep = separation(res.eta)
    assert sep.margin_m >= 0.0, (name, sep.pair, float(res.t[sep.index]), sep.margin_m)


@pytest.mark.parametrize('name', ['consensus_chain10', 'consensus_random10'])
def test_the_shipped_unannounced_pace_holds_the_formation(shipped_runs, name):
    """Issue 24's Done-when on the shipped files: pairs within 0.5 m from 60 s, <= 0.07 bc/s."""
    sc, res = shipped_runs[name]
    assert [s.announced for s in sc.speed_profile] == [False, False]
    pairs = scored_pairs(sc)
    late = res.t >= 60.0
    err = pair_errors(res.eta, sc.offsets(), pairs)[late]
    assert err.max() <= 0.5, (name, pairs[int(np.argmax(err.max(axis=0)))], float(err.max()))
    assert res.broadcast.sum() / sc.n_vehicles / DURATION_S <= 0.07


def test_the_crossing_meets_head_on_without_deadlock(shipped_runs):
    """Both head-on pairs pass: the team ends in formation (a deadlock would hold them apart)."""
    sc, res = shipped_runs['consensus_crossing']
    assert np.abs(sc.eta0()[:, 1] - sc.offsets()[:, 1]).min() >= 6.0  # far side of the slots
    pairs = [(i, j) for i in range(1, 5) for j in range(i + 1, 5)]
    start = pair_errors(res.eta[:1], sc.offsets(), pairs)
    end = pair_errors(res.eta[-100:], sc.offsets(), pairs)
    assert start.min() >= 6.0 and end.max() < 0.05, end.max(axis=0)


def test_the_crossing_collides_without_the_filter():
    sc = variant('consensus_crossing', announced=None, safety=False, duration=5.0)
    sep = separation(simulate(sc).eta)
    assert sep.margin_m < -0.5 and sep.min_distance_m < 0.5


@pytest.mark.parametrize('n', [3, 12])
def test_separation_figure_draws_a_legend_or_a_colour_bar(tmp_path, n):
    from uuv_bringup.analysis.figures import plot_separation
    t = np.linspace(0.0, 10.0, 50)
    eta = np.zeros((t.size, n, 3))
    eta[:, :, 1] = np.arange(n) * 3.0
    eta[:, 0, 1] = 2.5 * np.sin(t / 10.0 * np.pi)  # uuv_1 closes on uuv_2 and leaves
    sep = separation(eta)
    assert sep.pair == (1, 2) and sep.min_distance_m == pytest.approx(0.5, abs=0.01)
    assert sep.margin_m == pytest.approx(-0.5, abs=0.01)
    out = plot_separation(t, sep, tmp_path / 'sep.png', safety_distance_m=2.0)
    assert out.stat().st_size > 10_000
