"""Coordinated path following and the safety filter, pure core (issue 24)."""

import math
import struct

import numpy as np
import pytest
from uuv_ft_controller.path_consensus import (CoordinatedPathFollowing, FRAME_FORMAT,
                                              PaceKnowledge, PathBroadcastTrigger, PathFrame)
from uuv_ft_controller.safety import filter_velocity, hildreth, SafeReference
from uuv_msgs_py.comms import CHANNEL_PRESETS
from uuv_msgs_py.coordination import (CoordinationSpec, parse_safety, parse_speed_profile,
                                      SafetySpec, SpeedSegment)
from uuv_msgs_py.mission import Mission
from uuv_msgs_py.reference import SPath
from uuv_msgs_py.schema import MissionError


def test_frame_fits_the_modem_and_round_trips():
    assert struct.calcsize(FRAME_FORMAT) <= CHANNEL_PRESETS['modem'].frame_bytes
    assert struct.calcsize(FRAME_FORMAT) == 32
    f = PathFrame(3, 7, 12.34, 17.125, 0.8, 2, 48.0, 1.2, -4.5, 18.25, 1, 20.5, 0.8)
    g = PathFrame.unpack(f.pack())
    assert g.sender == 3 and g.seq == 7 and g.version == 2 and g.prev_version == 1
    assert abs(g.gamma - 17.125) < 1e-5 and abs(g.pace - 0.8) < 1e-4
    assert abs(g.t_apply_s - 48.0) < 1e-3 and abs(g.x + 4.5) < 1e-6
    assert abs(g.prev_t_apply_s - 20.5) < 1e-2 and abs(g.prev_pace - 0.8) < 1e-4
    # an older change beyond the int16 span is not sent
    far = PathFrame(3, 7, 400.0, 1.0, 1.0, 2, 48.0, 1.2, 0.0, 0.0, 1, 20.5, 0.8).quantised()
    assert far.prev_version == 0


def test_a_change_superseded_before_it_was_heard_rides_along():
    # the pinned vehicle learns two changes before the follower hears from it: the frame
    # carries both, and the follower's W is the pinned vehicle's
    pinned = PaceKnowledge((), (SpeedSegment(2.0, 3.0, 0.8),), lead_s=1.0)
    for t in np.arange(0.0, 3.5, 0.01):
        pinned.observe(float(t))
    assert pinned.version == 2
    src = _source(2, [(1, 1.0)], 0.0)
    src.receive(PathFrame(1, 1, 3.5, 3.3, 1.0, *pinned.latest(), 0.0, 0.0,
                          *pinned.previous()).quantised())
    assert src.pace.version == 2
    assert src.pace.integral(10.0) == pytest.approx(pinned.integral(10.0), abs=1e-3)


def test_pace_integral_and_causal_lead():
    seg = SpeedSegment(40.0, 60.0, 0.8)
    pinned = PaceKnowledge((), (seg,), lead_s=8.0)
    for t in np.arange(0.0, 100.0, 0.5):
        pinned.observe(float(t))
    # 0.8 from 48 to 68: W(100) = 100 - 0.2 * 20
    assert pinned.integral(100.0) == pytest.approx(96.0)
    assert pinned.pace(50.0) == pytest.approx(0.8) and pinned.pace(45.0) == 1.0
    follower = PaceKnowledge()
    for v, (ta, f) in sorted(pinned.changes.items()):
        assert follower.hear(v, ta, f)
    assert follower.integral(100.0) == pytest.approx(96.0)
    announced = PaceKnowledge((SpeedSegment(10.0, 20.0, 1.2, True),))
    assert announced.integral(30.0) == pytest.approx(32.0)


def _source(i, neighbours, b, pace=None, k=0.5):
    return CoordinatedPathFollowing(i, SPath(), (0.0, 0.0, 0.0), neighbours, b,
                                    pace or PaceKnowledge(), CoordinationSpec(k_gamma_per_s=k),
                                    0.01)


def _run_ring(delay_s, n=5, t_end=80.0, period_s=2.0):
    """Run a ring with cycles: frames every period_s, delivered delay_s late; gammas off."""
    srcs = [_source(i, [((i - 2) % n + 1, 1.0), (i % n + 1, 1.0)], 1.0 if i == 1 else 0.0,
                    k=2.0) for i in range(1, n + 1)]
    for s, g0 in zip(srcs, [0.0, 3.0, -2.0, 5.0, 1.0]):
        s.gamma = g0
        s.heard = {}  # gammas off the plan: the plan's frames (gamma 0 at 0) do not hold
    queue = []
    spread = []
    dt = 0.01
    for k in range(int(t_end / dt)):
        t = k * dt
        for s in srcs:
            s.errors(t, np.zeros((1, 3)))
        if k % int(period_s / dt) == 0:
            for s in srcs:
                fr = PathFrame(s.vehicle, k, t, s.gamma_t, 1.0, 0, 0.0, 1.0, 0.0, 0.0)
                queue.append((t + delay_s, fr))
        for item in [q for q in queue if q[0] <= t]:
            queue.remove(item)
            for s in srcs:
                s.receive(item[1])
        spread.append(max(abs(s.gamma - t) for s in srcs))
    return spread


@pytest.mark.parametrize('delay_s', [0.0, 1.5, 6.0])
def test_gamma_consensus_converges_on_a_ring_under_delays(delay_s):
    spread = _run_ring(delay_s)
    half = spread[len(spread) // 2]
    assert spread[-1] < 0.25 * spread[0] and spread[-1] < 0.6 * half  # geometric decay
    # the worst disagreement never grows (convex combination of past values)
    assert max(spread) <= spread[0] + 1e-9


def test_consensus_error_predicts_neighbours_with_the_pace():
    pace = PaceKnowledge((SpeedSegment(0.0, 100.0, 0.5, True),))
    s = _source(2, [(1, 1.0)], 0.0, pace)
    s.receive(PathFrame(1, 1, 10.0, 5.0, 0.5, 0, 0.0, 1.0, 0.0, 0.0))
    s.gamma = 10.0  # the neighbour at t = 30: 5 + 0.5 * 20 = 15
    assert s.consensus_error(30.0) == pytest.approx(-5.0)


def _trigger_run(listeners, heard_version=None, samples=1000):
    ch = CHANNEL_PRESETS['ideal']
    spec = CoordinationSpec(max_silence_s=5.0)
    pace = PaceKnowledge((), (SpeedSegment(2.0, 3.0, 0.8),), lead_s=1.0)
    src = _source(1, [(2, 1.0)], 1.0, pace, k=0.5)
    trig = PathBroadcastTrigger(spec, ch, 1, 2, 0.01, 1.0, listeners)
    fired = []
    for k in range(samples):
        t = k * 0.01
        before = src.pace.version
        src.errors(t, np.zeros((1, 3)))
        if heard_version is not None:  # the listener's frame, carrying the version it knows
            v = heard_version(before, src.pace.version)
            src.receive(PathFrame(2, k + 1, t, src.gamma_t, 1.0, v, 0.0, 1.0, 0.0, 0.0))
        if trig.speak(k, src, np.zeros(3)) is not None:
            fired.append(k)
    return trig, fired


def test_trigger_speaks_on_news_repeats_it_and_keeps_alive():
    # The plan is the first frame: nothing at k = 0. A change at 2 s and at 3 s (the pinned
    # vehicle learns both), each told and repeated at the next opportunity (ideal channel:
    # every sample), then silent until max_silence_s (5 s) after the last frame.
    trig, fired = _trigger_run(None)
    assert fired == [200, 201, 300, 301, 801]
    assert trig.causes == {'pace': 2, 'repeat': 2, 'silence': 1}
    # a listener that carries the change shows it: no repeat
    trig, fired = _trigger_run((2,), heard_version=lambda before, now: before)
    assert fired == [200, 300, 800] and 'repeat' not in trig.causes
    # a listener that learnt it elsewhere as soon as the pinned vehicle did: not even told
    trig, fired = _trigger_run((2,), heard_version=lambda before, now: now)
    assert fired == [500] and trig.causes == {'silence': 1}
    # nobody listens: never speaks
    assert _trigger_run(())[1] == []


def test_hildreth_matches_a_projection():
    u = hildreth(np.array([1.0, 0.0]), np.array([[1.0, 0.0]]), np.array([0.25]))
    assert u == pytest.approx([0.25, 0.0])
    u = hildreth(np.array([1.0, 1.0]), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.0, 0.5]))
    assert u == pytest.approx([0.0, 0.5])


def test_filter_keeps_nominal_when_far_and_brakes_when_close():
    spec = SafetySpec(starboard_gain=0.0)
    u, acted = filter_velocity([0, 0], [1.0, 0.0], [np.array([20.0, 0.0])], spec)
    assert not acted and u == pytest.approx([1.0, 0.0])
    u, acted = filter_velocity([0, 0], [1.0, 0.0], [np.array([2.1, 0.0])], spec)
    # -delta u <= gamma h / 4 : 2.1 u_x <= (2.1^2 - 4) / 4
    assert acted and u[0] <= (2.1 ** 2 - 4.0) / 4.0 / 2.1 + 1e-9


def test_formation_moving_along_its_line_of_centres_is_not_braked():
    # Slots 4 m apart (2 D_s), the team moving at 1 m/s towards the vehicle ahead: the
    # barrier split around the team velocity leaves u alone; split on the absolute
    # velocity it brakes (4 * 1 > gamma h / 4 = 3), which cost the formation 0.6 m.
    spec = SafetySpec()
    v0 = np.array([0.0, 1.0])
    u, acted = filter_velocity([0, 0], v0, [np.array([0.0, 4.0]), np.array([0.0, -4.0])],
                               spec, v_team=v0)
    assert not acted and u == pytest.approx(v0)
    u, acted = filter_velocity([0, 0], v0, [np.array([0.0, 4.0])], spec)
    assert acted and u[1] < 0.8
    # closing on it relative to the team: braked to the barrier's bound
    u, acted = filter_velocity([0, 0], v0 + [0.0, 1.0], [np.array([0.0, 2.5])],
                               SafetySpec(starboard_gain=0.0), v_team=v0)
    bound = (2.5 ** 2 - 4.0) / 4.0 / 2.5 - spec.team_velocity_margin_mps / 2.0
    assert acted and u[1] - v0[1] == pytest.approx(bound)


def _head_on(starboard_gain):
    """Two single integrators swap places along one line, each filtering its velocity."""
    spec = SafetySpec(starboard_gain=starboard_gain)
    p = [np.array([-10.0, 0.0]), np.array([10.0, 0.0])]
    goals = [np.array([10.0, 0.0]), np.array([-10.0, 0.0])]
    dt, dmin = 0.01, np.inf
    for _ in range(6000):
        u = []
        for i in range(2):
            nom = goals[i] - p[i]
            sp = np.hypot(*nom)
            nom = nom if sp <= 1.0 else nom / sp
            u.append(filter_velocity(p[i], nom, [p[1 - i]], spec)[0])
        p = [p[i] + dt * u[i] for i in range(2)]
        dmin = min(dmin, float(np.hypot(*(p[0] - p[1]))))
    return dmin, max(float(np.hypot(*(p[i] - goals[i]))) for i in range(2))


def test_head_on_passes_with_the_starboard_rule_and_deadlocks_without():
    dmin, miss = _head_on(0.5)
    assert dmin >= 2.0 - 1e-3 and miss < 0.1
    dmin0, miss0 = _head_on(0.0)
    assert dmin0 >= 2.0 - 1e-3 and miss0 > 5.0  # the deadlock the rule breaks


def test_safe_reference_starts_at_the_vehicle_and_respects_the_cap():
    ref = SafeReference(SafetySpec(max_speed_mps=2.0), 0.5, 0.01)
    p, u = ref.step(np.array([1.0, 2.0, 0.0]), np.array([100.0, 2.0]), np.zeros(2), [])
    assert p == pytest.approx([1.0, 2.0]) and math.hypot(*u) <= 2.0 + 1e-9


def test_schema_speed_profile_safety_and_refusals():
    m = Mission.from_mapping({'path': {'speed_profile': [
        {'from_s': 40, 'to_s': 60, 'scale': 0.8},
        {'from_s': 80, 'to_s': 100, 'scale': 1.2, 'announced': True}]},
        'safety': {'distance_m': 2.0}})
    assert m.speed_profile[1].announced and not m.speed_profile[0].announced
    assert m.safety.distance_m == 2.0
    again = Mission.from_mapping(m.to_dict())
    assert again.speed_profile == m.speed_profile and again.safety == m.safety
    with pytest.raises(MissionError, match='from_s'):
        parse_speed_profile([{'from_s': 5, 'to_s': 9, 'scale': 1},
                             {'from_s': 8, 'to_s': 10, 'scale': 1}])
    with pytest.raises(MissionError, match='sensing_range_m'):
        parse_safety({'distance_m': 5.0, 'sensing_range_m': 4.0})
    with pytest.raises(MissionError, match='speed_profile'):
        Mission.from_mapping({'speed_profile': []})
