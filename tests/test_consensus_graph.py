"""
Integration: consensus over the acoustic channel node, through the real graph.

A lossy 4-vehicle network (random access, 20 % loss, collisions, half duplex, frames
0.3 s long, i.e. 30 samples) is run once through the graph and once by the batch core.
The old scheme (the predictors) on the shipped ring runs as
consensus_results.predictor_variant (the shipped files select ``content: path``); the
shipped ring itself runs once with the controllers composed.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
import json
import signal
import sys

from conftest import (domain_for, env_with_domain, graph_and_batch, mission_started, REPO, run,
                      run_fleet_cmd, start_fleet, wait_for)
import numpy as np
import pytest
from uuv_bringup.analysis import bag_analysis
from uuv_bringup.experiments.consensus_results import predictor_variant
from uuv_bringup.sim.batch import simulate
from uuv_ft_controller.scenario import load_scenario
from uuv_ft_controller.slice import SLICE_KEYS

LOSSY = """name: consensus_lossy4
sample_period_s: 0.01
vehicles:
  - {eta0: [-3.0, 6.0, 0.1], offset: [0.0, 6.0, 0.0]}
  - {eta0: [-4.0, 2.5, -0.2], offset: [0.0, 2.0, 0.0]}
  - {eta0: [-3.5, -1.0, 0.0], offset: [0.0, -2.0, 0.0]}
  - {eta0: [-5.0, -7.0, 0.2], offset: [0.0, -6.0, 0.0]}
communication:
  edges: [[1, 2], [2, 3], [3, 4], [1, 4]]
  pinned: {1: 1.0}
  broadcast: {rule: event, content: state, c0_m: 0.02, max_silence_s: 2.0}
  channel: {preset: modem_aloha, base_loss: 0.2, seed: 4}
gains: {trigger: robust, k1_reading: gain, k0: [6.0, 6.0, 6.0], k2: [5.0, 5.0, 5.0],
        law_form: consistent}
"""
DURATION = 8.0


@pytest.fixture(scope='module')
def lossy_run(tmp_path_factory):
    out, _, res = graph_and_batch(tmp_path_factory.mktemp('consensus'), 'lossy4', LOSSY,
                                  DURATION, 1201)
    return out, res


def _report(out, name):
    return json.loads((out / 'reports' / f'{name}.json').read_text())


def test_graph_and_batch_agree_event_for_event_on_a_lossy_network(lossy_run):
    out, res = lossy_run
    plant = _report(out, 'plant')
    assert np.abs(np.array(plant['final_eta']) - res.eta[-1]).max() < 1e-9
    for i in range(1, 5):
        ctrl = _report(out, f'uuv_{i}_controller')
        assert ctrl['events'] == int(res.event[:, i - 1].sum())
        assert ctrl['broadcasts'] == int(res.broadcast[:, i - 1].sum())
        graph_stats = plant['channel']['vehicles'][f'uuv_{i}']
        batch_stats = res.channel_stats[i]
        assert {k: graph_stats[k] for k in batch_stats} == batch_stats
        assert ctrl['inbox_taken'] == graph_stats['delivered'] == graph_stats['inbox_sent']
    # What makes the comparison worth something: every kind of loss, and long frames.
    kinds = Counter(o.outcome for o in res.channel_outcomes)
    assert kinds['delivered'] and kinds['lost'] and kinds['collision'] and kinds['half_duplex']
    ages = [o.t_delivered_ns - o.t_send_ns for o in res.channel_outcomes
            if o.outcome == 'delivered']
    assert min(ages) > 10 * 10_000_000, 'deliveries come more than 10 samples late'
    # Sample for sample: states, wrench events and broadcast events.
    a = bag_analysis.analyze_bag(out)
    stamps = np.round(res.t * 1e9).astype(np.int64)
    for i in range(1, 5):
        v = a.vehicles[f'uuv_{i}']
        assert np.abs(v.eta[:, :2] - res.eta[:, i - 1, :2]).max() < 1e-9
        assert np.array_equal(np.isin(stamps, v.event_t_ns), res.event[:, i - 1])
        sent = np.round(a.consensus.broadcasts[i] * 1e9).astype(np.int64)
        assert np.array_equal(np.isin(stamps, sent), res.broadcast[:, i - 1])
    # The recorded channel log is the batch's, outcome for outcome.
    logged = [(o['sender'], o['receiver'], o['seq'], o['outcome']) for o in a.consensus.outcomes]
    assert logged == [(o.sender, o.receiver, o.seq, o.outcome) for o in res.channel_outcomes]


def test_controllers_hear_other_vehicles_only_through_their_inbox(lossy_run):
    """What each running controller subscribed, and what its configuration holds."""
    out, _ = lossy_run
    for i in range(1, 5):
        own = {f'/uuv_{i}/{leaf}' for leaf in ('odom', 'accel', 'wrench_applied', 'inbox')}
        allowed = own | {'/clock'}
        rep = _report(out, f'uuv_{i}_controller')
        assert rep['started_with']['scenario'] == '' and rep['started_with']['slice']
        subscribed = set(rep['subscribed'])
        assert f'/uuv_{i}/inbox' in subscribed and subscribed <= allowed, subscribed
        text = (out / 'slices' / f'uuv_{i}_slice.json').read_text()
        data = json.loads(text)
        assert set(data) == set(SLICE_KEYS) and data['vehicle'] == i
        assert '"eta0"' not in text and 'path' not in text and 'disturbance_delta' not in text
        assert sorted(n['vehicle'] for n in data['neighbours']) == {
            1: [2, 4], 2: [1, 3], 3: [2, 4], 4: [1, 3]}[i]


def test_the_bag_holds_the_network_and_analyze_bag_reports_it(lossy_run, tmp_path):
    out, res = lossy_run
    a = bag_analysis.analyze_bag(out)
    c = a.metrics['consensus']
    assert set(c['vehicles']) == {'uuv_1', 'uuv_2', 'uuv_3', 'uuv_4'}
    for i in range(1, 5):
        assert a.consensus.broadcasts[i].size == int(res.broadcast[:, i - 1].sum())
        v = c['vehicles'][f'uuv_{i}']
        assert v['delivered'] == res.channel_stats[i]['delivered']
    proc = run(['python', str(REPO / 'scripts' / 'analyze_bag.py'), str(out), '--plots',
                str(tmp_path / 'plots')])
    assert proc.returncode == 0, proc.stderr
    assert 'consensus over the acoustic network' in proc.stdout
    for name in ('topology.png', 'broadcast_timeline.png', 'formation_errors.png'):
        assert (tmp_path / 'plots' / name).stat().st_size > 10_000


RING3 = REPO / 'scenarios' / 'consensus_ring3.yaml'


def _predictor_ring(tmp_path, **broadcast):
    """Write the shipped ring with the old scheme (predictor_variant) and return its file."""
    f = tmp_path / 'ring3_predictors.json'
    f.write_text(json.dumps(predictor_variant(RING3, **broadcast).to_dict()))
    return f


@pytest.mark.parametrize('scheme, extra', [('predictors', []), ('predictors', ['--compose']),
                                           ('shipped', ['--compose'])])
def test_ring_runs_in_both_process_layouts(tmp_path, scheme, extra):
    out = tmp_path / 'ring'
    env = env_with_domain(domain_for(1210 + len(extra) + 2 * (scheme == 'shipped')))
    sc = RING3 if scheme == 'shipped' else _predictor_ring(tmp_path)
    proc = run(run_fleet_cmd('--scenario', str(sc), '--duration', '3', '--out', str(out),
                             '--quiet', *extra), env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = simulate(replace(load_scenario(sc), duration_s=3.0))
    assert (load_scenario(sc).communication.broadcast.content
            == ('path' if scheme == 'shipped' else 'target'))
    assert np.abs(np.array(_report(out, 'plant')['final_eta']) - res.eta[-1]).max() < 1e-9


@pytest.mark.parametrize('section, words', [
    ('{edges: [[1, 2]], pinned: [1]}', 'no path from a pinned vehicle to uuv_3'),
    ('{edges: [[1, 2], [2, 3]]}', 'no pinned vehicle'),
    ('{edges: [[1, 5]], pinned: [1]}', 'allowed a vehicle index 1..3'),
    ('{edges: [[1, 2, -2.0], [2, 3]], pinned: [1]}', 'allowed a weight > 0'),
    ('{edges: [[1, 2], [2, 3]], pinned: [1], channel: {preset: modem, sound_speed_mps: 3000}}',
     'sound_speed_mps'),
])
def test_a_bad_network_is_refused_before_anything_starts(tmp_path, section, words):
    sc = tmp_path / 'bad.yaml'
    sc.write_text(f'communication: {section}\n')
    out = tmp_path / 'never'
    proc = run(run_fleet_cmd('--scenario', str(sc), '--out', str(out)),
               env_with_domain(domain_for(1220)))
    assert proc.returncode == 2
    assert words in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert 'Traceback' not in proc.stderr and not out.exists()


def test_real_time_consensus_broadcasts_are_echoable(tmp_path):
    """Real-time mode with the channel node; `echo_topic` shows broadcast events live."""
    sc = _predictor_ring(tmp_path, content='state')
    env = env_with_domain(domain_for(1230))
    out = tmp_path / 'bag'
    proc = start_fleet(['--scenario', str(sc), '--real-time', '--duration', '30'], env, out)
    try:
        wait_for(lambda: mission_started(out), 120, 'the mission to start', proc)
        echo = run([sys.executable, str(REPO / 'scripts' / 'echo_topic.py'),
                    '/uuv_2/broadcast_trigger', '--domain-id', env['ROS_DOMAIN_ID'],
                    '--count', '2', '--wait', '20'], env, timeout=60)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout.count('threshold_m') == 2 and 'uuv_2/broadcast_trigger' in echo.stdout
    ctrl = json.loads((out / 'reports' / 'uuv_2_controller.json').read_text())
    assert ctrl['broadcasts'] >= 2 and ctrl['inbox_taken'] >= 1
