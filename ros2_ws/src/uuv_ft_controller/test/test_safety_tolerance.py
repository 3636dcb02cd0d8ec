"""The safety filter decides tolerantly: last-bit input changes move neither u nor the flag."""

import math

import numpy as np
import pytest
from uuv_ft_controller.safety import (ACT_TOL_MPS, filter_velocity, SafeReference,
                                      STARBOARD_FADE, STARBOARD_RANGE, starboard_weight)
from uuv_msgs_py.coordination import SafetySpec

SPEC = SafetySpec()


def _at_cap(n=400):
    """Velocities scaled to the 2 m/s cap as SafeReference scales them (u * cap / |u|)."""
    out = []
    for k in range(n):
        th = 2 * math.pi * k / n + 0.1234
        u = np.array([3.1 * math.cos(th), 3.1 * math.sin(th)])
        out.append(u * (SPEC.max_speed_mps / float(np.hypot(u[0], u[1]))))
    return out


def test_a_velocity_scaled_to_the_cap_is_not_acted_on():
    caps = _at_cap()
    cap2 = SPEC.max_speed_mps ** 2
    # what made the old exact comparison a coin toss: some land above cap^2 in the last bit
    assert any(float(u @ u) > cap2 for u in caps) and any(float(u @ u) <= cap2 for u in caps)
    for u_nom in caps:
        u, acted = filter_velocity([0.0, 0.0], u_nom, [], SPEC)
        assert not acted and np.array_equal(u, u_nom)
    # a contact far inside the sensing range but whose barrier is slack: still not acted on
    for u_nom in caps[:50]:
        u, acted = filter_velocity([0.0, 0.0], u_nom, [np.array([0.0, 9.0])], SPEC,
                                   v_team=u_nom)
        assert not acted and np.abs(u - u_nom).max() <= ACT_TOL_MPS


def test_safe_reference_counts_no_action_at_the_cap():
    ref = SafeReference(SPEC, 0.5, 0.01)
    for k in range(300):  # a slot far away: u_nom is capped on every sample
        ref.step(np.array([0.0, 0.0, 0.0]), np.array([100.0, 37.0 + k]), np.zeros(2), [])
    assert ref.samples == 300 and ref.acted == 0


def test_a_real_action_is_still_counted():
    u, acted = filter_velocity([0, 0], [1.0, 0.0], [np.array([2.1, 0.0])],
                               SafetySpec(starboard_gain=0.0))
    assert acted and u[0] < 1.0 - 1e-3
    # beyond the cap: scaled onto the octagon, counted
    u, acted = filter_velocity([0, 0], [3.0, 0.0], [], SPEC)
    assert acted and u[0] == pytest.approx(SPEC.max_speed_mps)


def test_starboard_weight_ramps_without_a_jump():
    ds = SPEC.distance_m
    assert starboard_weight(1.0, ds) == 1.0 and starboard_weight(STARBOARD_RANGE * ds, ds) == 1.0
    assert starboard_weight((STARBOARD_RANGE + STARBOARD_FADE) * ds, ds) == 0.0
    assert starboard_weight((STARBOARD_RANGE + STARBOARD_FADE / 2) * ds, ds) == pytest.approx(0.5)
    # the fade ends below the 2 D_s slot spacing: a formation in its slots is not pushed
    assert (STARBOARD_RANGE + STARBOARD_FADE) < 2.0


@pytest.mark.parametrize('where', ['closing speed at eps', 'distance at the fade start',
                                   'distance at the fade end', 'barrier just active'])
def test_the_filter_is_continuous_at_its_thresholds(where):
    """A 1e-12 change of the inputs at each threshold moves u by less than 1e-9 m/s."""
    ds, eps = SPEC.distance_m, SPEC.team_velocity_margin_mps
    v0 = np.zeros(2)
    if where == 'closing speed at eps':  # within the rule's range, closing at exactly eps
        p_j, u_nom = np.array([2.5, 0.0]), np.array([eps, 0.0])
        du = np.array([1e-12, 0.0])
    elif where == 'distance at the fade start':
        p_j, u_nom = np.array([STARBOARD_RANGE * ds, 0.0]), np.array([0.9, 0.0])
        du = np.zeros(2)
    elif where == 'distance at the fade end':
        p_j, u_nom = np.array([(STARBOARD_RANGE + STARBOARD_FADE) * ds, 0.0]), np.array([0.9, 0.0])
        du = np.zeros(2)
    else:  # u_nom exactly on the barrier's bound (starboard rule off)
        d = 3.0
        bound = SPEC.cbf_rate_per_s * (d * d - ds * ds) / 4.0 / d - eps / 2.0
        p_j, u_nom = np.array([d, 0.0]), np.array([bound, 0.0])
        du = np.array([1e-12, 0.0])
    spec = SafetySpec(starboard_gain=0.0) if where == 'barrier just active' else SPEC
    dp = np.array([1e-12, 0.0]) if du[0] == 0.0 else np.zeros(2)
    outs = [filter_velocity([0.0, 0.0], u_nom + s * du, [p_j + s * dp], spec, v0)[0]
            for s in (-1.0, 0.0, 1.0)]
    assert max(float(np.abs(a - outs[1]).max()) for a in outs) < 1e-9
