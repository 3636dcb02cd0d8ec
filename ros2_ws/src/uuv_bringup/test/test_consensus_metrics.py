"""
uuv_bringup.analysis.consensus_metrics against closed forms on synthetic runs (pure numpy; no ROS).

Its table (analysis.text.consensus_table) and figures (analysis.figures) are checked here too.

The reference turns on a circle of radius 50 m at 0.02 rad/s (heading psi_d = the path's
tangent), so a formation in the ``heading`` frame differs from one in the ``world`` frame.
The hand-written channel log has three vehicles on the ``modem`` preset (TDMA,
capacity 8 * 32 / 0.4 = 640 bit/s = 80 B/s for the team, 80 / 3 B/s fair share).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from uuv_bringup.analysis import consensus_metrics as C
from uuv_bringup.analysis.text import consensus_table
from uuv_msgs_py.comms import CHANNEL_PRESETS, parse_communication

OFFSETS = np.array([[0.0, 0.0, 0.0], [-10.0, 5.0, 0.0], [-10.0, -5.0, 0.0], [-20.0, 0.0, 0.0]])
N = OFFSETS.shape[0]


def _reference(k: int = 801, dt: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(k) * dt
    w, r = 0.02, 50.0
    eta_d = np.stack([r * np.sin(w * t), r * (1.0 - np.cos(w * t)), w * t], axis=1)
    return t, eta_d


def _formation(eta_d: np.ndarray, frame: str) -> np.ndarray:
    """Poses with every vehicle exactly at its slot (K, N, 3), written out without the module."""
    psi = eta_d[:, 2]
    eta = np.empty((eta_d.shape[0], N, 3))
    for i, (dx, dy, _) in enumerate(OFFSETS):
        if frame == 'heading':
            dx, dy = np.cos(psi) * dx - np.sin(psi) * dy, np.sin(psi) * dx + np.cos(psi) * dy
        eta[:, i, 0] = eta_d[:, 0] + dx
        eta[:, i, 1] = eta_d[:, 1] + dy
        eta[:, i, 2] = psi
    return eta


# ------------------------------------------------------------------ geometry


@pytest.mark.parametrize('frame', ['world', 'heading'])
def test_perfect_formation_has_zero_errors(frame):
    t, eta_d = _reference()
    eta = _formation(eta_d, frame)
    se = C.slot_error(t, eta, OFFSETS, eta_d, frame)
    assert se.shape == (t.size, N)
    np.testing.assert_allclose(se, 0.0, atol=1e-9)
    pe = C.pair_errors(eta, OFFSETS, C.all_pairs(N), eta_d, frame)
    assert pe.shape == (t.size, N * (N - 1) // 2)
    np.testing.assert_allclose(pe, 0.0, atol=1e-9)


def test_heading_formation_is_not_a_world_formation():
    # The same run analysed in the wrong frame: the slots turned by psi_d = 0.02 t, so the
    # error of slot d at the end (psi_d = 1.6 rad) is |R(1.6) d - d| = 2 |d| sin(0.8).
    t, eta_d = _reference()
    eta = _formation(eta_d, 'heading')
    se = C.slot_error(t, eta, OFFSETS, eta_d, 'world')
    expected = 2.0 * np.linalg.norm(OFFSETS[:, :2], axis=1) * math.sin(0.02 * t[-1] / 2.0)
    np.testing.assert_allclose(se[-1], expected, rtol=1e-9, atol=1e-9)
    assert se[-1, 3] > 10.0


def test_heading_rotation_direction():
    # Heading north (psi_d = pi/2): the slot 10 m behind (d = (-10, 0)) is 10 m south.
    eta_d = np.array([[5.0, 7.0, math.pi / 2]])
    offsets = np.array([[0.0, 0.0, 0.0], [-10.0, 0.0, 0.0]])
    south = np.array([[[5.0, 7.0, 0.0], [5.0, -3.0, 0.0]]])
    west = np.array([[[5.0, 7.0, 0.0], [-5.0, 7.0, 0.0]]])
    np.testing.assert_allclose(C.slot_error([0.0], south, offsets, eta_d, 'heading'), [[0, 0]],
                               atol=1e-12)
    np.testing.assert_allclose(C.slot_error([0.0], west, offsets, eta_d, 'heading')[0, 1],
                               math.sqrt(200.0))
    np.testing.assert_allclose(C.slot_error([0.0], west, offsets, eta_d, 'world')[0, 1], 0.0)


@pytest.mark.parametrize('frame', ['world', 'heading'])
def test_shift_of_one_vehicle_shows_on_its_pairs_only(frame):
    t, eta_d = _reference()
    eta = _formation(eta_d, frame)
    eta[:, 1, :2] += [3.0, 4.0]  # vehicle 2, 5 m off in the world
    se = C.slot_error(t, eta, OFFSETS, eta_d, frame)
    np.testing.assert_allclose(se[:, 1], 5.0, rtol=1e-12)
    np.testing.assert_allclose(se[:, [0, 2, 3]], 0.0, atol=1e-9)
    pairs = C.consecutive_pairs(N)
    pe = C.pair_errors(eta, OFFSETS, pairs, eta_d, frame)
    assert pairs == [(1, 2), (2, 3), (3, 4)]
    np.testing.assert_allclose(pe[:, :2], 5.0, rtol=1e-9)
    np.testing.assert_allclose(pe[:, 2], 0.0, atol=1e-9)
    # the order of a pair does not matter
    np.testing.assert_allclose(C.pair_errors(eta, OFFSETS, [(2, 1), (4, 1)], eta_d, frame),
                               np.column_stack([pe[:, 0], np.zeros(t.size)]), atol=1e-9)


def test_pair_errors_reject_bad_indices_and_frames():
    t, eta_d = _reference(5)
    eta = _formation(eta_d, 'world')
    with pytest.raises(ValueError, match='1..4'):
        C.pair_errors(eta, OFFSETS, [(0, 1)], eta_d)
    with pytest.raises(ValueError, match='world or heading'):
        C.slot_error(t, eta, OFFSETS, eta_d, 'body')
    with pytest.raises(ValueError, match='eta_d'):
        C.pair_errors(eta, OFFSETS, [(1, 2)], None, 'heading')
    # world frame needs no reference for pair errors
    np.testing.assert_allclose(C.pair_errors(eta, OFFSETS, [(1, 2)]), 0.0, atol=1e-9)


def test_pairs():
    assert C.consecutive_pairs(1) == []
    assert C.consecutive_pairs(3) == [(1, 2), (2, 3)]
    assert C.all_pairs(3) == [(1, 2), (1, 3), (2, 3)]
    directed = parse_communication(
        {'edges': [[1, 2], [2, 1], [2, 3, 0.5], [3, 2]], 'directed': True, 'pinned': [1]}, 3)
    assert C.edge_pairs(directed) == [(1, 2), (2, 3)]
    chain = parse_communication({'edges': [[1, 2], [2, 3], [3, 4]], 'pinned': [1]}, 4)
    assert C.edge_pairs(chain) == [(1, 2), (2, 3), (3, 4)]


def test_min_distance_of_vehicles_passing():
    # Vehicle 1 along y = 0 eastwards, vehicle 2 along y = 3 westwards: they pass 3 m apart
    # at t = 5 s; vehicle 3 sits at (0, 100), nearest to vehicle 2 at t = 5 s (97 m).
    t = np.linspace(0.0, 10.0, 101)
    eta = np.zeros((t.size, 3, 3))
    eta[:, 0, 0] = t - 5.0
    eta[:, 1, 0] = 5.0 - t
    eta[:, 1, 1] = 3.0
    eta[:, 2, 1] = 100.0
    eta[20, 0, :] = np.nan  # a missing sample is skipped
    md = C.min_distance(eta, t)
    np.testing.assert_allclose(md.distance_m, [3.0, 3.0, 97.0], atol=1e-12)
    np.testing.assert_allclose(md.t_s, [5.0, 5.0, 5.0], atol=1e-12)
    assert md.index.tolist() == [50, 50, 50]
    assert md.other.tolist() == [2, 1, 2]
    alone = C.min_distance(eta[:, :1])
    assert np.isnan(alone.distance_m[0]) and alone.index[0] == -1 and alone.other[0] == 0


# ------------------------------------------------------------------ channel


def _o(sender, receiver, seq, t_send, outcome, t_delivered=math.nan):
    airtime = CHANNEL_PRESETS['modem'].airtime_s
    return {'sender': sender, 'receiver': receiver, 'seq': seq, 't_send_s': t_send,
            't_end_s': t_send + airtime, 't_delivered_s': t_delivered, 'range_m': 100.0,
            'outcome': outcome}


BROADCASTS = {1: np.array([0.0, 1.2, 2.4, 3.6]), 2: np.array([0.4])}
OUTCOMES_LOG = [
    _o(1, 2, 0, 0.0, 'delivered', 0.35),
    _o(1, 3, 0, 0.0, 'lost'),
    _o(2, 1, 0, 0.4, 'delivered', 0.5),
    _o(1, 2, 1, 1.2, 'delivered', 1.6),
    _o(1, 3, 1, 1.2, 'collision'),
    _o(1, 2, 2, 2.4, 'half_duplex'),
    _o(1, 3, 2, 2.4, 'delivered', 2.8),
    _o(1, 2, 3, 3.6, 'delivered', 4.1),
    _o(1, 3, 3, 3.6, 'out_of_range'),
]
DURATION = 10.0


def test_channel_metrics_counts_rates_and_ages():
    ch = CHANNEL_PRESETS['modem']
    m = C.channel_metrics(OUTCOMES_LOG, BROADCASTS, DURATION, 3, ch)
    v1, v2, v3 = m['uuv_1'], m['uuv_2'], m['uuv_3']
    # as sender
    assert v1['broadcasts'] == 4 and v2['broadcasts'] == 1 and v3['broadcasts'] == 0
    assert v1['broadcasts_per_s'] == pytest.approx(0.4)
    assert v1['bytes_per_s'] == pytest.approx(12.8)
    assert v1['fair_share_bytes_per_s'] == pytest.approx(80.0 / 3)
    assert v1['share_of_fair'] == pytest.approx(12.8 / (80.0 / 3))
    assert v1['share_of_team'] == pytest.approx(12.8 / 80.0)
    assert v1['sent_delivered_share'] == pytest.approx(4 / 8)
    assert v3['sent_delivered_share'] is None and v3['bytes_per_s'] == 0.0
    # as receiver
    assert (v2['frames'], v2['delivered'], v2['half_duplex'], v2['lost']) == (4, 3, 1, 0)
    assert v2['delivered_share'] == pytest.approx(0.75)
    assert v2['age_at_delivery_mean_s'] == pytest.approx((0.35 + 0.4 + 0.5) / 3)
    assert v2['age_at_delivery_max_s'] == pytest.approx(0.5)
    assert [v3[k] for k in ('frames', 'delivered', 'lost', 'collision', 'out_of_range')] == [
        4, 1, 1, 1, 1]
    assert v3['delivered_share'] == pytest.approx(0.25)
    assert v3['age_at_delivery_mean_s'] == pytest.approx(0.4)
    assert v1['delivered_share'] == 1.0 and v1['age_at_delivery_max_s'] == pytest.approx(0.1)
    # age at receiver 2 of vehicle 1: the sawtooth t - t_send(newest), from 0.35 s to 10 s
    area = ((1.6 ** 2 - 0.35 ** 2) + (2.9 ** 2 - 0.4 ** 2) + (6.4 ** 2 - 0.5 ** 2)) / 2.0
    assert v2['age_at_receiver_mean_s'] == pytest.approx(area / 9.65)
    assert v2['age_at_receiver_by_neighbour_s'] == {'uuv_1': pytest.approx(area / 9.65)}
    # the same by brute force on a fine grid
    grid = np.linspace(0.35, DURATION, 200001)
    newest = np.select([grid >= 4.1, grid >= 1.6], [3.6, 1.2], 0.0)
    assert v2['age_at_receiver_mean_s'] == pytest.approx(np.mean(grid - newest), rel=1e-4)
    json.dumps(m, allow_nan=False)


def test_channel_metrics_with_the_graph_and_an_unlimited_channel():
    comm = parse_communication({'edges': [[1, 2], [1, 3], [2, 3]], 'pinned': [1]}, 3)
    m = C.channel_metrics(OUTCOMES_LOG, BROADCASTS, DURATION, 3, CHANNEL_PRESETS['ideal'], comm)
    assert m['uuv_1']['fair_share_bytes_per_s'] is None
    assert m['uuv_1']['share_of_team'] == 0.0
    # vehicle 3 hears 1 (one delivery at 2.8 s, sent at 2.4 s) and never 2
    by = m['uuv_3']['age_at_receiver_by_neighbour_s']
    assert by['uuv_2'] is None
    assert by['uuv_1'] == pytest.approx(((10.0 - 2.4) ** 2 - 0.4 ** 2) / 2.0 / (10.0 - 2.8))
    assert m['uuv_3']['age_at_receiver_max_s'] == pytest.approx(by['uuv_1'])


def test_age_keeps_the_newest_state():
    # A frame sent earlier but delivered later does not make the state older.
    a = C.time_average_age(np.array([5.0, 4.0]), np.array([6.0, 7.0]), 8.0)
    assert a == pytest.approx(((8.0 - 5.0) ** 2 - 1.0) / 2.0 / 2.0)
    assert C.time_average_age(np.array([]), np.array([]), 8.0) is None
    assert C.time_average_age(np.array([1.0]), np.array([9.0]), 8.0) is None  # after the end
    assert C.time_average_age(np.array([7.5]), np.array([8.0]), 8.0) == pytest.approx(0.5)


def test_unknown_outcome_is_refused():
    bad = [dict(OUTCOMES_LOG[0], outcome='dropped')]
    with pytest.raises(ValueError, match='allowed delivered'):
        C.channel_metrics(bad, BROADCASTS, DURATION, 3, CHANNEL_PRESETS['modem'])


# ------------------------------------------------------------------ summary and table


def test_consensus_summary_and_table():
    t, eta_d = _reference()  # 80 s
    eta = _formation(eta_d, 'world')
    eta[:, 1, :2] += [3.0, 4.0]  # vehicle 2 never settles
    eta[:, 3, 0] += 2.0 * np.exp(-t / 5.0)  # vehicle 4 converges: 2 e^(-t/5) < 0.5 from t > 6.93
    comm = parse_communication({'edges': [[1, 2], [1, 3], [2, 4], [3, 4]], 'pinned': [1],
                                'channel': 'modem'}, N)
    s = C.consensus_summary(t, eta, OFFSETS, comm, eta_d, BROADCASTS, OUTCOMES_LOG)
    json.dumps(s, allow_nan=False)
    v = s['vehicles']
    assert list(v) == ['uuv_1', 'uuv_2', 'uuv_3', 'uuv_4']
    assert v['uuv_1']['settling_time_s'] == 0.0
    assert v['uuv_2']['settling_time_s'] is None
    assert v['uuv_4']['settling_time_s'] == pytest.approx(7.0)  # first sample with 2e^-t/5<0.5
    assert v['uuv_2']['rms_slot_error_m'] == pytest.approx(5.0)
    assert v['uuv_2']['max_slot_error_m'] == pytest.approx(5.0)
    assert v['uuv_1']['max_slot_error_m'] == pytest.approx(0.0, abs=1e-9)
    # consecutive pairs (1, 2), (2, 3) have 5 m; (3, 4) the decaying 2 e^(-t/5), max at 60 s
    assert v['uuv_1']['max_pair_error_m'] == pytest.approx(5.0)
    assert v['uuv_4']['max_pair_error_m'] == pytest.approx(2.0 * math.exp(-12.0))
    f = s['fleet']
    assert f['settling_time_s'] is None
    assert f['max_pair_error_m'] == pytest.approx(5.0)
    assert f['rms_worst_pair_error_m'] == pytest.approx(5.0)
    assert f['max_pair_error_by_pair_m']['3-4'] == pytest.approx(2.0 * math.exp(-12.0))
    assert f['max_any_pair_error_m'] == pytest.approx(5.0)
    # closest: vehicles 3 at (-10, -5) and 4 at (-18, 0) (relative to p_d) at t = 0
    assert f['min_distance_m'] == pytest.approx(math.sqrt(89.0))
    assert (v['uuv_4']['min_distance_to'], v['uuv_4']['min_distance_t_s']) == ('uuv_3', 0.0)
    assert f['broadcasts'] == 5 and f['broadcasts_per_s'] == pytest.approx(5 / 80.0)
    assert (f['frames'], f['delivered']) == (9, 5)
    assert f['delivered_share'] == pytest.approx(5 / 9)
    assert f['age_at_delivery_max_s'] == pytest.approx(0.5)
    assert v['uuv_2']['delivered_share'] == pytest.approx(0.75)  # channel metrics merged in
    # the formation error (graph edges of this undirected graph): pairs 1-2 and 2-4 are 5 m
    assert f['formation_pairs'] == "the communication graph's edges"
    assert f['max_formation_error_m'] == pytest.approx(5.0)
    assert f['formation_worst_pair'] in ('1-2', '2-4') and f['formation_settling_time_s'] is None
    assert v['uuv_3']['max_formation_error_m'] == pytest.approx(2.0 * math.exp(-12.0))
    assert f['along_path_lag_final_m'] is None  # no reference given: no lag
    table = consensus_table(s)
    lines = table.splitlines()
    assert len(lines) == 2 + N + 4
    header = lines[1].split()
    assert header[:3] == ['vehicle', 'rms_form', 'max_form']  # the formation error first
    assert len({len(line) for line in lines[1:2 + N]}) == 1  # fixed width
    assert lines[3].split()[header.index('settle_nom')] == '-'  # uuv_2 never settles
    assert lines[3].split()[header.index('max_form')] == '5.000'
    assert lines[2 + N].startswith('fleet: formation error over')
    assert 'along-path lag' in lines[3 + N]


def test_summary_in_the_heading_frame_with_a_perfect_formation():
    t, eta_d = _reference()
    comm = parse_communication({'edges': [[1, 2], [2, 3], [3, 4]], 'pinned': {1: 2.0},
                                'formation_frame': 'heading'}, N)
    s = C.consensus_summary(t, _formation(eta_d, 'heading'), OFFSETS, comm, eta_d, {}, [],
                            tolerance=0.1, t_from=10.0)
    assert s['formation_frame'] == 'heading'
    assert all(v['settling_time_s'] == 0.0 for v in s['vehicles'].values())
    assert s['fleet']['max_any_pair_error_m'] == pytest.approx(0.0, abs=1e-9)
    assert s['fleet']['delivered_share'] is None and s['fleet']['frames'] == 0
    json.dumps(s, allow_nan=False)


# ------------------------------------------------------------------ figures


def _png(path):
    assert path.exists() and path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_figures_write_png(tmp_path):
    from uuv_bringup.analysis import figures as F  # selects the Agg backend

    directed = parse_communication(
        {'edges': [[1, 2], [2, 1], [1, 3, 0.5], [3, 4]], 'directed': True,
         'pinned': {1: 2.0, 3: 1.0}}, N)
    undirected = parse_communication({'edges': [[1, 2], [2, 3], [3, 4]], 'pinned': [2]}, N)
    _png(F.plot_topology(directed, OFFSETS, tmp_path / 'topology_directed.png'))
    _png(F.plot_topology(undirected, OFFSETS + [5.0, 0.0, 0.0], tmp_path / 'topology.png'))
    _png(F.plot_broadcast_timeline(BROADCASTS, OUTCOMES_LOG, 3, tmp_path / 'timeline.png'))
    _png(F.plot_broadcast_timeline(BROADCASTS, OUTCOMES_LOG, 3, tmp_path / 'zoom.png',
                                   t_range=(1.0, 3.0)))
    t, eta_d = _reference(201)
    eta = _formation(eta_d, 'world')
    pairs = C.consecutive_pairs(N)
    pe = C.pair_errors(eta, OFFSETS, pairs, eta_d)
    out = F.plot_formation_errors(t, pe, pairs, tmp_path / 'errors.png', tolerance=0.5)
    _png(out)
    assert out == tmp_path / 'errors.png'


# ------------------------------------------------------------------ pace: formation vs lag


def _paced_team(frame: str, scale: float = 0.8):
    """
    Every vehicle exactly at its slot of the leader's paced path: W(t) = int pace dt.

    The S-path (30 m line, 15 m arcs, 1 m/s), pace ``scale`` over [10, 20) s, so from 20 s
    the team runs (1 - scale) 10 s behind the nominal timing, on the line and then the arc.
    """
    from uuv_msgs_py.reference import PathReference, SPath
    ref = PathReference(SPath())
    t = np.arange(0.0, 60.0, 0.05)
    w = np.clip(t - 10.0, 0.0, 10.0) * (1.0 - scale)  # t - W(t) (s)
    paced = ref.evaluate(t - w)[0]
    return t, w, ref, _formation(paced, frame), ref.evaluate(t)[0], paced


@pytest.mark.parametrize('frame', ['world', 'heading'])
def test_a_pace_change_is_lag_not_formation_error(frame):
    t, w, ref, eta, eta_d, paced = _paced_team(frame)
    comm = parse_communication({'edges': [[1, 2], [2, 3], [3, 4]], 'directed': True,
                                'pinned': [1], 'formation_frame': frame}, N)
    lag = C.along_path_lag(t, eta, OFFSETS, ref, frame)
    # the lag is the leader's pace alone: (1 - 0.8) * 10 s = 2 m from 20 s, on the arc too
    np.testing.assert_allclose(lag.lag_s, w, atol=1e-6)
    np.testing.assert_allclose(lag.lag_m, w, atol=1e-3)  # path speed 1 m/s (Hermite grid)
    np.testing.assert_allclose(lag.vehicle_lag_s, np.repeat(w[:, None], N, 1), atol=1e-4)
    # against the nominal timing the slots are 2 m off; the formation error is zero
    se = C.slot_error(t, eta, OFFSETS, eta_d, frame)
    assert se[t >= 20.0].min() > 1.5
    s = C.consensus_summary(t, eta, OFFSETS, comm, eta_d, {}, [], reference=ref,
                            tolerance=0.5, t_from=20.0)
    f = s['fleet']
    assert f['formation_pairs'] == 'consecutive pairs (i, i+1)'
    # (heading frame: the slots turn with psi_d where the team is, not at the nominal time;
    # at the nominal time this is 1.49 m; 1e-6 m is the lag fit's accuracy)
    assert f['max_formation_error_m'] == pytest.approx(0.0, abs=1e-6)
    assert f['formation_settling_time_s'] == 0.0
    assert f['along_path_lag_final_m'] == pytest.approx(2.0, abs=1e-3)
    assert f['along_path_lag_final_s'] == pytest.approx(2.0, abs=1e-6)
    assert f['along_path_lag_max_m'] == pytest.approx(2.0, abs=1e-3)
    assert s['vehicles']['uuv_1']['max_slot_error_m'] > 1.5  # the nominal-time measure
    assert s['vehicles']['uuv_1']['max_formation_error_m'] == pytest.approx(0.0, abs=1e-6)
    json.dumps(s, allow_nan=False)


def test_one_vehicle_left_behind_is_a_formation_error_not_the_team_lag():
    t, w, ref, eta, eta_d, paced = _paced_team('world', scale=1.0)  # no pace change
    eta[:, 3, 0] -= np.minimum(t, 10.0)  # uuv_4 falls 10 m behind and stays there
    lag = C.along_path_lag(t, eta, OFFSETS, ref)
    assert abs(lag.lag_m[t <= 25.0]).max() < 1e-3  # the median ignores one of four
    k = int(np.searchsorted(t, 25.0))  # still on the first line: -x is along the path
    assert lag.vehicle_lag_m[k, 3] == pytest.approx(10.0, abs=1e-3)
    comm = parse_communication({'edges': [[1, 2], [2, 3], [3, 4]], 'directed': True,
                                'pinned': [1]}, N)
    f = C.consensus_summary(t, eta, OFFSETS, comm, eta_d, {}, [], reference=ref,
                            t_from=20.0)['fleet']
    assert f['max_formation_error_m'] == pytest.approx(10.0, abs=1e-6)
    assert f['formation_worst_pair'] == '3-4'


def test_formation_pairs_follow_the_graph():
    directed = parse_communication({'edges': [[1, 2], [1, 3], [1, 4]], 'directed': True,
                                    'pinned': [1]}, N)
    undirected = parse_communication({'edges': [[1, 3], [3, 2], [2, 4]], 'pinned': [1]}, N)
    assert C.formation_pairs(directed) == [(1, 2), (2, 3), (3, 4)]  # a star: neighbouring slots
    assert C.formation_pairs(undirected) == [(1, 3), (2, 3), (2, 4)]
