"""experiments/path_sensitivity: the batch core against itself under a last-bit perturbation."""

from uuv_bringup.experiments import path_sensitivity as ps
from uuv_bringup.experiments.path_results import variant


def test_a_kick_is_seen_and_the_filter_calls_are_logged():
    sc = variant('consensus_ring3', announced=None, safety=True, duration=1.5)
    la, lb = [], []
    clean = ps.perturbed_run(sc, log=la)
    kicked = ps.perturbed_run(sc, kick_m=5e-7, vehicle=2, log=lb)
    r = ps.compare(clean, kicked)
    assert len(la) == len(lb) == sc.n_samples * sc.n_vehicles
    # the kick at t = 1 s moves uuv_2 by 5e-7 m: seen above 1e-8, not above 1e-6
    assert 1e-7 < r['max_position_difference_m'] < 1e-6
    assert r['first_above_m']['1e-08'] is not None and r['first_above_m']['1e-06'] is None
    assert ps.compare(clean, ps.perturbed_run(sc))['max_position_difference_m'] == 0.0


def test_bad_arguments_are_refused(capsys):
    assert ps.main(['--cases', 'ring3']) == 2  # neither --kick nor --noise
    assert ps.main(['--cases', 'nope', '--kick', '1e-12']) == 2
    assert '--kick or --noise' in capsys.readouterr().out
