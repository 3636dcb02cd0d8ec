"""
Faults: signals, dead nodes, a killed recorder, a lossy link, determinism.

Real graphs, loopback only.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from conftest import children_of as _children
from conftest import LOCKSTEP_RUN, REPO, run, run_fleet_cmd
from conftest import mission_started as _mission_started
from conftest import node_pid
from conftest import start_fleet as _start
from conftest import wait_for as _wait_for
import pytest
from rosbags.highlevel import AnyReader
from uuv_bringup.analysis import bag_analysis
from uuv_bringup.record import read_bag

HERE = Path(__file__).resolve().parent


def _wrenches(bag: Path):
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic.endswith('/wrench')]
        return [(c.topic, ts, bytes(raw)) for c, ts, raw in r.messages(connections=conns)]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_child_and_leaves_a_readable_bag(sig, tmp_path, ros_env):
    out = tmp_path / 'bag'
    proc = _start(['--duration', '60'], ros_env, out)
    _wait_for(lambda: _mission_started(out), 120, 'the mission to start')
    time.sleep(1.0)
    kids = _children(proc.pid)
    assert len(kids) >= 4  # recorder, reference, the composed controllers, plant
    t0 = time.monotonic()
    proc.send_signal(sig)
    proc.wait(timeout=10)
    assert time.monotonic() - t0 < 5.0
    assert proc.returncode == (130 if sig == signal.SIGINT else 143)
    for k in kids:
        assert (
            not Path(f'/proc/{k}').exists()
            or 'Z' in Path(f'/proc/{k}/stat').read_text().split()[2]
        )
    a = bag_analysis.analyze_bag(out)
    assert a.metrics['vehicles']['uuv_1']['samples'] > 10
    assert (out / 'metadata.yaml').is_file() and (out / 'logs' / 'plant.log').is_file()


KILLS = {
    # kind: (what its cmdline holds, exit status, the line's head)
    'plant': ('uuv_plant.plant_node', 1, 'run_fleet: /plant killed by SIGKILL at t = '),
    'reference': ('reference_node', 1, 'run_fleet: /reference killed by SIGKILL while the '
                  'mission ran on to t = '),
    'recorder': ('recorder_node', 3, 'run_fleet: /recorder killed by SIGKILL at t = '),
    'controller': ('__ns:=/uuv_2', 3, 'run_fleet: dead controller(s): /uuv_2/controller '
                   'killed by SIGKILL, declared dead by the plant at t = '),
    # the default layout at 3 vehicles: one process for the three controllers (the first
    # declared dead first: any of them)
    'controllers': ('--composed', 3, 'run_fleet: dead controller(s): /uuv_'),
}


@pytest.mark.parametrize('kind', list(KILLS))
def test_a_killed_node_of_each_kind_gives_one_complete_line(kind, tmp_path, ros_env):
    """
    SIGKILL one node 0.5 s into the mission: one line says which, the signal, when, the bag.

    Said on stderr, the only line of the run's output (--quiet): nothing before it. The
    mission must still run 0.5 s of wall in: 60 s where the kill ends the run (plant,
    recorder), 30 s where the mission runs on to its end (10 s missions ran over within 0.5 s
    from fresh clones: RTF over 20).
    """
    needle, status, head = KILLS[kind]
    out = tmp_path / 'run'
    layout = ['--separate'] if kind == 'controller' else []  # one controller's own process
    end_s = 60.0 if kind in ('plant', 'recorder') else 30.0
    proc = _start(['--duration', f'{end_s:g}', '--ack-timeout', '3', '--quiet', *layout], ros_env,
                  out)
    _wait_for(lambda: _mission_started(out), 120, 'the mission to start')
    time.sleep(0.5)
    os.kill(node_pid(proc, needle), signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == status, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(head), stderr
    line = lines[0]
    if kind == 'controllers':  # all three, each declared, the mission ran on without them
        rep = json.loads((out / 'reports' / 'plant.json').read_text())
        assert sorted(rep['dead_controllers']) == [f'/uuv_{i}/controller' for i in (1, 2, 3)]
        for node in rep['dead_controllers']:  # in the order the plant declared them
            assert (f'{node} killed by SIGKILL (its process /controllers), declared dead by the '
                    'plant at t = ') in line, line
        assert f'the mission ran on to t = {end_s:.3f} s' in line and line.endswith('bag complete')
        return
    t = float(line[len(head):].split()[0])
    odom = read_bag(out, lambda topic: topic.endswith('/odom')).times.values()
    last_odom = max(max(ts) for ts in odom if ts)  # of any vehicle, as the line's
    if kind == 'recorder':  # the bag is partial: the repair command is on the line
        assert line.endswith(f'bag partial, repairable: python scripts/repair_bag.py {out}; '
                             'the mission was stopped'), line
        assert t == round(last_odom * 1e-9, 3)
        return
    assert line.endswith('bag complete'), line
    if kind == 'controller':  # declared at the sample it stopped answering, mid-mission
        rep = json.loads((out / 'reports' / 'plant.json').read_text())
        assert rep['dead_controllers'] == ['/uuv_2/controller']
        assert 0 < t < end_s and 'its last message in the bag at t = ' in line, line
        assert f'the mission ran on to t = {end_s:.3f} s' in line, line
        a = bag_analysis.analyze_bag(out)
        samples = round(end_s * 100) + 1
        assert a.metrics['vehicles']['uuv_2']['samples'] == samples  # it ran to its end
    else:  # the plant: the bag's end is its death; the reference: the mission ran to its end
        assert t == round(last_odom * 1e-9, 3)
        assert (t < end_s) if kind == 'plant' else (t == end_s), line


def test_recorder_sigkill_loses_at_most_a_second_and_repairs(tmp_path, ros_env):
    """
    Freeze the plant, SIGKILL the recorder: the bag still opens, partial, then repaired.

    What is missing is under one second of the run (the recorder flushes a chunk every 0.5 s).
    """
    out = tmp_path / 'bag'
    proc = _start(['--duration', '60'], ros_env, out)
    _wait_for(lambda: _mission_started(out), 120, 'the mission to start')
    time.sleep(3.0)
    kids = {k: Path(f'/proc/{k}/cmdline').read_bytes() for k in _children(proc.pid)}
    rec = next(k for k, c in kids.items() if b'recorder_node' in c)
    plant = next(k for k, c in kids.items() if b'plant_node' in c)
    os.kill(plant, signal.SIGSTOP)  # nothing new is published from here on
    time.sleep(0.5)
    os.kill(rec, signal.SIGKILL)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.2)
    os.kill(plant, signal.SIGCONT)
    proc.communicate(timeout=30)
    assert not (out / 'metadata.yaml').exists()
    a = bag_analysis.analyze_bag(out)
    assert a.partial
    n = a.metrics['vehicles']['uuv_1']['samples']
    plant_rep = json.loads((out / 'reports' / 'plant.json').read_text())
    published = plant_rep['published']['/uuv_1/odom']
    rtf = plant_rep['real_time_factor']
    lost_wall_s = (published - n) * 0.01 / rtf
    assert n > 100 and lost_wall_s <= 1.0, (published, n, rtf)
    repaired = tmp_path / 'repaired'
    proc2 = subprocess.run(
        ['python', str(REPO / 'scripts' / 'repair_bag.py'), str(out), '--out', str(repaired)],
        capture_output=True,
        text=True,
        env=ros_env,
    )
    assert proc2.returncode == 0, proc2.stderr
    with AnyReader([repaired]) as r:
        m = sum(1 for c, _, _ in r.messages() if c.topic == '/uuv_1/odom')
    assert m == n
    # Complete and indexed now: the only remark left is that the run stopped before its duration.
    reasons = bag_analysis.analyze_bag(repaired).partial_reasons
    assert all('samples the scenario' in r for r in reasons)


def test_lossy_link_is_seeded_and_reported(tmp_path, ros_env):
    sc = tmp_path / 'lossy.yaml'
    base = (REPO / 'scenarios' / 'paper.yaml').read_text()
    sc.write_text(
        base.replace('name: paper', 'name: lossy')
        + 'link: {drop_probability: 0.3, delay_s: 0.05, seed: 7}\n'
    )
    reps = []
    for k in range(2):
        out = tmp_path / f'bag{k}'
        proc = run(run_fleet_cmd('--scenario', str(sc), '--duration', '4', '--out', str(out),
                                 '--quiet'), ros_env)
        assert proc.returncode == 0, proc.stderr
        reps.append(json.loads((out / 'reports' / 'plant.json').read_text())['link'])
    assert reps[0] == reps[1]  # same seed, same drops
    received = sum(r['received'] for r in reps[0])
    dropped = sum(r['dropped'] for r in reps[0])
    assert received >= 10 and 0 < dropped < received
    # The batch core models the same channel: same events, same final states.
    from dataclasses import replace

    from uuv_bringup.sim.batch import simulate
    from uuv_ft_controller.scenario import load_scenario

    res = simulate(replace(load_scenario(sc), duration_s=4.0))
    final = json.loads((tmp_path / 'bag0' / 'reports' / 'plant.json').read_text())['final_eta']
    assert abs(res.eta[-1] - final).max() < 1e-9
    assert [int(x) for x in res.event.sum(axis=0)] == [r['received'] for r in reps[0]]


def test_measurement_noise_is_seeded_and_the_batch_core_agrees(tmp_path, ros_env):
    """Noise on every output, a varying current, odometry-only observer: graph = batch core."""
    from dataclasses import replace

    from uuv_bringup.sim.batch import simulate
    from uuv_ft_controller.scenario import load_scenario

    sc = tmp_path / 'noisy.yaml'
    base = (REPO / 'scenarios' / 'paper.yaml').read_text()
    sc.write_text(base.replace('name: paper', 'name: noisy').replace(
        '  trigger: event', '  trigger: robust\n  observer: odometry')
        + 'noise: {position_m: 0.02, heading_rad: 0.005, velocity_mps: 0.02, '
        'yaw_rate_radps: 0.005, acceleration_mps2: 0.05, yaw_acceleration_radps2: 0.02, '
        'seed: 3}\n'
        + 'current: {speed_mps: 0.3, direction_rad: 1.2, variation: 0.3, period_s: 20.0}\n')
    out = tmp_path / 'bag'
    proc = run(run_fleet_cmd('--scenario', str(sc), '--duration', '3', '--out', str(out),
                             '--quiet'), ros_env)
    assert proc.returncode == 0, proc.stderr
    scenario = replace(load_scenario(sc), duration_s=3.0)
    assert scenario.noise.active and scenario.current.active
    assert scenario.gains.observer == 'odometry'
    res = simulate(scenario)
    final = json.loads((out / 'reports' / 'plant.json').read_text())['final_eta']
    assert abs(res.eta[-1] - final).max() < 1e-9
    events = [json.loads((out / 'reports' / f'uuv_{i}_controller.json').read_text())['events']
              for i in (1, 2, 3)]
    assert [int(x) for x in res.event.sum(axis=0)] == events
    # The recorded odometry is the noisy measurement; the analysis tracks the truth, which the
    # plant publishes beside it (/uuv_i/pose_gt).
    a = bag_analysis.analyze_bag(out)
    v = a.vehicles['uuv_1']
    assert v.state_topic == 'pose_gt' and abs(v.eta[-1] - res.eta[-1, 0]).max() < 1e-9
    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == '/uuv_1/odom']
        *_, (_, _, raw) = reader.messages(connections=conns)
        recorded = reader.deserialize(raw, conns[0].msgtype).pose.pose.position
    assert 1e-6 < abs(recorded.x - res.eta[-1, 0, 0]) < 0.2


def test_two_lockstep_runs_give_identical_wrench_sequences(tmp_path, ros_env, shared_run):
    # The first is the session's run of this mission (conftest.LOCKSTEP_RUN, test_graph.py's),
    # the second one of its own.
    first, first_out = shared_run(*LOCKSTEP_RUN)
    assert first.returncode == 0, first.stderr
    seqs = [sorted(_wrenches(first_out))]
    out = tmp_path / 'bag1'
    proc = run(run_fleet_cmd(*LOCKSTEP_RUN, '--out', str(out)), ros_env)
    assert proc.returncode == 0, proc.stderr
    seqs.append(sorted(_wrenches(out)))
    assert len(seqs[0]) > 10
    assert seqs[0] == seqs[1]


def test_corrupt_messages_are_rejected_counted_and_never_used(tmp_path, ros_env):
    """
    A NaN and a 1e9 N wrench reach the plant, an infinite odometry the controller of uuv_2.

    Injected from outside the production nodes: faulty_fleet.py edits the launch plan so that
    every controller is started as faulty_controller (a ControllerNode whose odometry callback
    first applies ``UUV_TEST_FAULTS``): the controller of uuv_1 publishes the two corrupt
    wrenches itself, on the wire (so the bag holds them and the analysis must skip them), and
    the controller of uuv_2 receives one sample's odometry with x = inf. Until issue 14 a
    second process published them; a second publisher on a stream now aborts the run
    (test_isolation.py).
    """
    out = tmp_path / 'bag'
    env = dict(ros_env, UUV_TEST_FAULTS='uuv_1:wrench_nan@1.0,uuv_1:wrench_huge@1.5,'
               'uuv_2:odom_inf@2.0')
    proc = run([sys.executable, str(HERE / 'faulty_fleet.py'), '--duration', '4', '--out',
                str(out), '--quiet', '--separate'], env)  # faulty_controller: one per process
    assert proc.returncode == 0, proc.stderr
    plant = json.loads((out / 'reports' / 'plant.json').read_text())
    assert plant['rejected_wrenches'] == 2  # NaN and 1e9 N
    assert all(abs(x) < 1e4 for row in plant['final_eta'] for x in row)
    ctrl2 = json.loads((out / 'reports' / 'uuv_2_controller.json').read_text())
    assert ctrl2['rejected_measurements'] == 1
    logs = (out / 'logs' / 'plant.log').read_text() + (
        out / 'logs' / 'uuv_2_controller.log'
    ).read_text()
    assert 'rejected wrench from uuv_1 at t=1.000 s' in logs
    assert 'rejected wrench from uuv_1 at t=1.500 s' in logs
    assert 'rejected odometry at t=2.000 s' in logs
    a = bag_analysis.analyze_bag(
        out
    )  # the bag holds them (they were on the wire); the analysis skips the NaN
    v1 = a.metrics['vehicles']['uuv_1']
    assert math.isfinite(v1['control_effort']) and v1['max_force_n'] <= 800.0
    assert any('2 non-finite or absurd wrench messages ignored' in n for n in a.notes)
