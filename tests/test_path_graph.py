"""
Integration: coordinated path following (``content: path``) through the real graph.

Four vehicles start on the far side of their slots (courses cross), on a ring over a lossy
TDMA modem channel, the safety filter on (the range-and-bearing sensor runs in the plant's
process, with the channel), and an unannounced slowdown of the leader that only the pinned
vehicle knows: run once through the graph and once by the batch core (issue 24).
"""

from __future__ import annotations

import json

from conftest import graph_and_batch, REPO, run
import numpy as np
import pytest
from uuv_bringup.analysis import bag_analysis, consensus_metrics
from uuv_ft_controller.slice import SLICE_KEYS

CROSSING4 = """name: consensus_path_crossing4
disturbance_delta: 5.0
sample_period_s: 0.01
path:
  line_m: 30.0
  radius_m: 15.0
  speed_mps: 1.0
  start: [0.0, 0.0]
  speed_profile:
    - {from_s: 2.0, to_s: 6.0, scale: 0.8, announced: false}
vehicles:
  - {eta0: [0.0, -6.0, 0.0], offset: [0, 6, 0.0]}
  - {eta0: [0.0, -2.0, 0.0], offset: [0, 2, 0.0]}
  - {eta0: [0.0, 2.0, 0.0], offset: [0, -2, 0.0]}
  - {eta0: [0.0, 6.0, 0.0], offset: [0, -6, 0.0]}
communication:
  edges: [[1, 2], [2, 3], [3, 4], [4, 1]]
  pinned: {1: 1.0}
  broadcast: {content: path}
  channel: {preset: modem, base_loss: 0.2, seed: 3}
coordination: {pace_lead_s: 2.0, max_silence_s: 4.0}
safety: {enabled: true}
gains: {trigger: robust, k1_reading: gain, k0: [6.0, 6.0, 6.0], k2: [5.0, 5.0, 5.0],
        law_form: consistent}
"""
DURATION = 12.0


@pytest.fixture(scope='module')
def path_run(tmp_path_factory):
    return graph_and_batch(tmp_path_factory.mktemp('path_consensus'), 'crossing4', CROSSING4,
                           DURATION, 1241)


def _report(out, name):
    return json.loads((out / 'reports' / f'{name}.json').read_text())


def test_graph_and_batch_agree_event_for_event(path_run):
    out, sc, res = path_run
    plant = _report(out, 'plant')
    assert np.abs(np.array(plant['final_eta']) - res.eta[-1]).max() < 1e-9
    st = res.coordination_stats
    causes: dict[str, int] = {}
    for i in range(1, 5):
        ctrl = _report(out, f'uuv_{i}_controller')
        assert ctrl['events'] == int(res.event[:, i - 1].sum())
        assert ctrl['broadcasts'] == int(res.broadcast[:, i - 1].sum())
        graph_stats = plant['channel']['vehicles'][f'uuv_{i}']
        assert {k: graph_stats[k] for k in res.channel_stats[i]} == res.channel_stats[i]
        assert ctrl['inbox_taken'] == graph_stats['delivered'] == graph_stats['inbox_sent']
        p = ctrl['path']
        # The same gamma and the same samples where the safety filter acted: graph and
        # batch differ in the last bits (the node's fused float step, scalar.py), and the
        # filter's decisions tolerate that (safety.py: 'acted' only if u moved beyond
        # 1e-9 m/s, the cap within a relative 1e-9; before, 3 of 1201 flags differed here).
        assert abs(p['gamma'] - st['gamma'][i - 1]) < 1e-9
        assert p['safety_samples'] == sc.n_samples
        assert p['safety_acted'] == round(st['safety_acted_share'][i - 1] * sc.n_samples)
        # One scan every 1 / 5 Hz, each taken (the last sample's scan serves no step).
        assert p['contacts_taken'] == graph_stats['contacts_sent'] == (sc.n_samples - 2) // 20 + 1
        for c, m in p['causes'].items():
            causes[c] = causes.get(c, 0) + m
    assert causes == st['causes']
    # What makes the comparison worth something: pace news, losses, the filter acting.
    assert causes['pace'] >= 2 and causes['silence'] >= 1
    assert res.channel_stats[2]['lost'] + res.channel_stats[3]['lost'] >= 1
    assert all(0 < s < 1 for s in st['safety_acted_share'][1:])
    # Sample for sample: states, wrench events and their wrenches, broadcast events.
    a = bag_analysis.analyze_bag(out)
    stamps = np.round(res.t * 1e9).astype(np.int64)
    for i in range(1, 5):
        v = a.vehicles[f'uuv_{i}']
        assert np.abs(v.eta[:, :2] - res.eta[:, i - 1, :2]).max() < 1e-9
        ev = res.event[:, i - 1]
        assert np.array_equal(np.isin(stamps, v.event_t_ns), ev)
        assert np.abs(v.tau - res.tau_c[ev, i - 1]).max() < 1e-6
        sent = np.round(a.consensus.broadcasts[i] * 1e9).astype(np.int64)
        assert np.array_equal(np.isin(stamps, sent), res.broadcast[:, i - 1])
    logged = [(o['sender'], o['receiver'], o['seq'], o['outcome']) for o in a.consensus.outcomes]
    assert logged == [(o.sender, o.receiver, o.seq, o.outcome) for o in res.channel_outcomes]


def test_each_controller_holds_the_plan_and_hears_only_its_inbox_and_sensor(path_run):
    out, _, _ = path_run
    for i in range(1, 5):
        rep = _report(out, f'uuv_{i}_controller')
        own = {f'/uuv_{i}/{leaf}' for leaf in ('odom', 'accel', 'wrench_applied', 'inbox',
                                               'contacts')}
        assert set(rep['subscribed']) == own
        data = json.loads((out / 'slices' / f'uuv_{i}_slice.json').read_text())
        assert set(data) == set(SLICE_KEYS) and data['reference']['line_m'] == 30.0
        assert '"eta0"' not in json.dumps(data)
        # The unannounced slowdown is the pinned vehicle's knowledge only.
        assert len(data['speed_profile']) == (1 if i == 1 else 0)
        assert sorted(data['listeners']) == {1: [2, 4], 2: [1, 3], 3: [2, 4], 4: [1, 3]}[i]


def test_the_bag_holds_the_frames_and_the_scans(path_run):
    out, sc, res = path_run
    counts = _report(out, 'recorder')['written']
    for i in range(1, 5):
        assert counts[f'/uuv_{i}/broadcast'] == int(res.broadcast[:, i - 1].sum())
        assert counts[f'/uuv_{i}/contacts'] == (sc.n_samples - 2) // 20 + 1


def test_analyze_bag_reports_the_coordination_and_the_separation(path_run, tmp_path):
    out, sc, res = path_run
    a = bag_analysis.analyze_bag(out)
    c = a.metrics['coordination']
    sep = consensus_metrics.separation(res.eta)
    assert abs(c['separation']['min_distance_m'] - sep.min_distance_m) < 1e-9
    assert abs(c['separation']['margin_m'] - sep.margin_m) < 1e-9 and sep.margin_m > 0
    assert c['safety_distance_m'] == 2.0
    assert c['fleet']['broadcast_causes'] == res.coordination_stats['causes']
    for i in range(1, 5):
        v = c['vehicles'][f'uuv_{i}']
        assert v['broadcast_causes'] == _report(out, f'uuv_{i}_controller')['path']['causes']
        assert abs(v['safety_acted_share'] - res.coordination_stats['safety_acted_share'][i - 1]) \
            < 1e-12
    proc = run(['python', str(REPO / 'scripts' / 'analyze_bag.py'), str(out)])
    assert proc.returncode == 0, proc.stderr
    assert 'coordinated path following' in proc.stdout and 'safety acted' in proc.stdout
