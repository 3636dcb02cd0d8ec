"""
The controller's observer against the real plant model.

It needs both packages, so it lives here.
"""

from __future__ import annotations

from dataclasses import replace
import math

from conftest import REPO
import numpy as np
import pytest
from uuv_bringup.analysis.metrics import settling_index
from uuv_bringup.sim.batch import simulate
from uuv_ft_controller.fixed_time import Lemma1Gains
from uuv_ft_controller.gains import ControllerGains
from uuv_ft_controller.observer import FixedTimeObserver
from uuv_ft_controller.scenario import load_scenario
from uuv_msgs_py.mission import LinkSpec, VehicleSpec
from uuv_msgs_py.vehicle import rotation, VehicleParams
from uuv_plant.fleet import FleetPlant


def test_observer_recovers_known_disturbance_within_fixed_time():
    """
    Check w_hat -> w (eq. 8 lumped term).

    A vehicle under a constant wrench and tau_w = delta sin t cos t.
    """
    params = VehicleParams()
    dt = 0.01
    plant = FleetPlant(
        params,
        np.array([[0.0, 0.0, 0.3]]),
        np.array([[0.5, 0.1, 0.05]]),
        delta=10.0,
        substep_s=0.001,
    )
    tau = np.array([[150.0, 20.0, 5.0]])
    plant.set_tau(tau)
    obs = FixedTimeObserver(0.01, 0.5, Lemma1Gains(), np.asarray(params.m), dt)
    errs = []
    for k in range(1000):
        m = plant.measure()
        J = rotation(m.eta[:, 2])
        eta_dot = np.einsum('nij,nj->ni', J, m.nu)
        eta_ddot = np.einsum('nij,nj->ni', J, m.a_b)
        w_hat = obs.estimate(m.eta, eta_dot, eta_ddot, J, plant.tau)
        # True lumped term: w = eta_ddot + l1 eta_dot - J M^-1 tau.
        w = eta_ddot + 0.01 * eta_dot - np.einsum('nij,nj->ni', J, tau / np.asarray(params.m))
        errs.append(np.abs(w - w_hat).max())
        obs.propagate(J, plant.tau)
        plant.advance(dt)
    errs = np.array(errs)
    # w itself is of order 1 (m/s^2); after 2 s the estimate is within 1e-4 of it and stays there.
    assert np.abs(w).max() > 0.05
    assert errs[200:].max() < 1e-4


@pytest.mark.parametrize('trigger, settles',
                         [('event', False), ('robust', True), ('dynamic', True)])
def test_far_start_from_rest_locks_the_paper_trigger_out_but_not_the_robust_ones(trigger, settles):
    """
    Start 30 m behind the path start, at rest, heading the wrong way, default gains otherwise.

    The paper's chi subtracts k0 |eta_e|^2, so the first, saturated wrench is held for good
    (one event) and the vehicle never arrives; the robust and dynamic rules cap that term.
    """
    base = load_scenario(REPO / 'scenarios' / 'paper.yaml')
    sc = replace(base, vehicles=(VehicleSpec(eta0=(-30.0, 0.0, math.pi)),), duration_s=60.0,
                 gains=replace(ControllerGains(**base.gains.to_dict()), trigger=trigger))
    assert sc.gains.k1_reading == 'gain'  # the default reading
    res = simulate(sc)
    settle = settling_index(res.position_error[:, 0], 0.1)
    if settles:
        assert settle is not None and res.t[settle] < 40.0
        assert int(res.event.sum()) > 100
    else:
        assert settle is None and int(res.event.sum()) == 1
        assert res.position_error[-1, 0] > 20.0


@pytest.mark.parametrize('p', [0.1, 0.3])
def test_lossy_link_converges_with_the_applied_wrench_and_robust_trigger(p):
    """
    Drop each wrench message with probability p (no delay, no heartbeat), paper scenario.

    With the plant's echo of the applied wrench feeding the observer and e0 (the default), every
    vehicle settles about as fast as without losses; fed the commanded wrench instead, the
    vehicles whose first wrench was lost are late or lost (docs/triggers.md). The first 60 s of
    the 154 s mission: settled by 10 s and held for 50, or late (after 30 s) or never.
    """
    base = load_scenario(REPO / 'scenarios' / 'paper.yaml')
    lossy = replace(base, duration_s=60.0, link=LinkSpec(p, 0.0, 0),
                    gains=replace(base.gains, trigger='robust'))
    res = simulate(lossy)
    assert int(res.link_dropped.sum()) > 50  # the link did drop messages
    settle = [settling_index(res.position_error[:, i], 0.1) for i in range(3)]
    assert all(k is not None and res.t[k] < 10.0 for k in settle), settle
    old = simulate(replace(lossy, gains=replace(lossy.gains, observer_wrench='commanded')))
    late = [settling_index(old.position_error[:, i], 0.1) for i in range(3)]
    assert any(k is None or old.t[k] > 30.0 for k in late), late


def test_applied_wrench_feedback_changes_nothing_without_losses():
    """Over a perfect link the applied wrench is the held one: the runs agree bit for bit."""
    base = replace(load_scenario(REPO / 'scenarios' / 'paper.yaml'), duration_s=20.0)
    fed = simulate(base)
    paper = simulate(replace(base, gains=replace(base.gains, observer_wrench='commanded')))
    assert np.array_equal(fed.tau, paper.tau) and np.array_equal(fed.event, paper.event)
    assert np.array_equal(fed.eta, paper.eta)


def test_the_controller_rejects_a_slowly_varying_current():
    """0.3 m/s toward north, +-30 % over 60 s: the observer sees it as a disturbance."""
    from uuv_msgs_py.mission import CurrentSpec

    base = replace(load_scenario(REPO / 'scenarios' / 'paper.yaml'), duration_s=60.0)
    res = simulate(replace(base, current=CurrentSpec(0.3, math.pi / 2, 0.3, 60.0),
                           gains=replace(base.gains, trigger='robust')))
    settle = [settling_index(res.position_error[:, i], 0.1) for i in range(3)]
    assert all(k is not None and res.t[k] < 10.0 for k in settle), settle
    assert res.position_error[-1].max() < 0.02
