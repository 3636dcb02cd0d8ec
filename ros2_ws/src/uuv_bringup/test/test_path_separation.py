"""
Separation on the batch core: coordinated path following with the safety filter (issue 24).

Every pair of vehicles, on their true positions, stays at least min(1 m, initial distance)
apart at every sample: ring3, chain10, random10 and star30 (the shipped scenarios with
``content: path``, the acceptance pace, safety on) over their start-up, when they close on
their slots from a bunched start, and the crossing start (four vehicles swapping sides)
over its crossing. The crossing without the filter shows the check can fail.
"""

import numpy as np
import pytest
from uuv_bringup.analysis.consensus_metrics import separation
from uuv_bringup.experiments.path_results import variant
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


# (scenario, seconds): the closest approaches are in the start-up (ring3, chain10,
# random10, star30: at t = 0 in the 120 s runs of docs/consensus.md) and at 9.3 s (crossing)
CASES = [('consensus_ring3', 10.0), ('consensus_chain10', 10.0),
         ('consensus_random10', 10.0), ('consensus_star30', 10.0), ('crossing', 15.0)]


@pytest.mark.parametrize('name,duration', CASES, ids=[c[0] for c in CASES])
def test_every_pair_keeps_its_floor_with_the_safety_filter(name, duration):
    sc = variant(name, announced=False if name != 'crossing' else None, safety=True,
                 duration=duration)
    res = simulate(sc)
    sep = separation(res.eta)
    assert sep.margin_m >= 0.0, (name, sep.pair, float(res.t[sep.index]), sep.margin_m)


def test_the_crossing_collides_without_the_filter():
    sc = variant('crossing', announced=None, safety=False, duration=5.0)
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
