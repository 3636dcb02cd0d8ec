"""
Gains as ROS parameters: changed while the fleet runs, recorded, marked by the analysis.

* A synthetic bag (no ROS): the analysis reads /parameter_events, lists each change, notes it
  and draws it in the trigger figure; the declarations of a node's start are not changes.
* The recorder's filter (bytes from rosbags, read by rclpy): it writes the events that change
  or delete a parameter and drops the declarations (they race with its subscription, so bags
  would differ run to run).
* The graph (test_raising_L_mid_run_...): run_fleet.py on the paper scenario, then
  ``scripts/set_param.py /uuv_1/controller gains.L 100`` while it runs, with refused values
  and an absent node around it; the effect on the event rate, the threshold_L of the trigger
  events, the bag's record of the change and the analysis of it.

The factor asserted, measured first (``python scripts/retune_rate.py --duration 100 --at 10 20
30 40 50``: the batch core's sample sequence with one ScalarStep per vehicle, as the nodes
step; the paper scenario over 100 s, uuv_1 raised from L = 1 to L = 100 at T): over
[T, 100 s] uuv_2 and uuv_3, which keep L = 1, fire 1.16-1.27 times as often as uuv_1 (T = 10,
20, 30, 40, 50 s: 1.191, 1.198, 1.164, 1.271, 1.157; uuv_1 5.4-6.0 events per second against
6.9-7.1). Without the change the same ratio is 1.01-1.03 (1.011-1.025), so the vehicles that
keep L = 1 are the counterfactual; uuv_1 against itself before and after is not one, the rate
varies along the S-path by about as much as the effect. Raising L a hundredfold cuts the rate
only about 1.2-fold: a larger L lets the held wrench drift further, the error grows and the
command moves faster (docs/triggers.md, "Changing L while running"). Asserted: ratio >= 1.10,
below every value measured with the change and above every one without it; the graph's runs
here gave 1.18-1.38.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from conftest import node_pid, REPO, run_fleet_cmd
import matplotlib.axes
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from uuv_bringup import record
from uuv_bringup.analysis import bag_analysis
from uuv_bringup.analysis import figures
from uuv_bringup.record.recorder_node import parameter_event_is_change
from uuv_msgs_py import cdr

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = 1_000_000_000
FACTOR = 1.10
"""uuv_2 and uuv_3 (L = 1) fire at least this many times as often as uuv_1 (L = 100)."""


# --------------------------------------------------------------------------- synthetic bag


def _value(v) -> object:
    kinds = {bool: (1, 'bool_value'), int: (2, 'integer_value'), float: (3, 'double_value'),
             str: (4, 'string_value'), bytes: (5, 'byte_array_value')}
    arrays = {bool: (6, 'bool_array_value', bool), int: (7, 'integer_array_value', np.int64),
              float: (8, 'double_array_value', np.float64), str: (9, 'string_array_value', None)}
    if isinstance(v, list):  # an array parameter (one element type; empty: an integer array)
        kind, field, dtype = arrays[type(v[0]) if v else int]
        v = list(v) if dtype is None else np.array(v, dtype)
    elif isinstance(v, bytes):
        kind, field = kinds[bytes]
        v = np.frombuffer(v, np.uint8)
    else:
        kind, field = kinds[type(v)]
    kw = {'type': kind, 'bool_value': False, 'integer_value': 0, 'double_value': 0.0,
          'string_value': '', 'byte_array_value': np.zeros(0, np.uint8),
          'bool_array_value': np.zeros(0, bool), 'integer_array_value': np.zeros(0, np.int64),
          'double_array_value': np.zeros(0, np.float64), 'string_array_value': []}
    kw[field] = v
    return T['rcl_interfaces/msg/ParameterValue'](**kw)


def _event(node: str, new=(), changed=(), deleted=(), wall_s: int = 1_797_000_000):
    P = T['rcl_interfaces/msg/Parameter']
    msg = T['rcl_interfaces/msg/ParameterEvent'](
        stamp=T['builtin_interfaces/msg/Time'](sec=wall_s, nanosec=0), node=node,
        new_parameters=[P(name=n, value=_value(v)) for n, v in new],
        changed_parameters=[P(name=n, value=_value(v)) for n, v in changed],
        deleted_parameters=[P(name=n, value=_value(v)) for n, v in deleted])
    return TS.serialize_cdr(msg, 'rcl_interfaces/msg/ParameterEvent')


def _synthetic_bag(path: Path) -> Path:
    """One vehicle, 2 s at 0.1 s; gains.L 1 -> 100 at t = 0.5 s, trigger -> robust at 1.2 s."""
    cfg = {'name': 'synthetic', 'vehicles': [{'eta0': [0.0, 0.0, 0.0]}],
           'sample_period_s': 0.1, 'duration_s': 2.0}
    w = record.BagWriter(path)
    c_cfg = w.add_connection('/mission/config', 'std_msgs/msg/String')
    c_odom = w.add_connection('/uuv_1/odom', 'nav_msgs/msg/Odometry')
    c_wrench = w.add_connection('/uuv_1/wrench', 'geometry_msgs/msg/WrenchStamped')
    c_ev = w.add_connection(bag_analysis.PARAMETER_EVENTS, 'rcl_interfaces/msg/ParameterEvent')
    w.write(c_cfg, 0, TS.serialize_cdr(T['std_msgs/msg/String'](data=json.dumps(cfg)),
                                       'std_msgs/msg/String'))
    w.write(c_ev, 0, _event('/uuv_1/controller', new=[('gains.L', 1.0), ('gains.m', 5)]))
    prefix, wrench_prefix = cdr.odometry_cdr_prefix(1), cdr.stamped_cdr_prefix('uuv_1/base_link')
    for k in range(21):
        w.write(c_odom, k * NS // 10, cdr.odometry_cdr(prefix, k * 0.1, [0.1 * k, 0.0, 0.0],
                                                       [1.0, 0.0, 0.0]))
        if k in (0, 3, 8, 15):
            w.write(c_wrench, k * NS // 10, cdr.wrench_cdr(wrench_prefix, k * 0.1, [k, 0.0, 0.0]))
        if k == 5:
            w.write(c_ev, k * NS // 10, _event('/uuv_1/controller', changed=[('gains.L', 100.0)]))
        if k == 12:
            w.write(c_ev, k * NS // 10, _event('/uuv_2/controller',
                                               changed=[('gains.trigger', 'robust')]))
    w.close()
    return path


def test_the_analysis_lists_notes_and_draws_each_parameter_change(tmp_path, monkeypatch):
    a = bag_analysis.analyze_bag(_synthetic_bag(tmp_path / 'bag'))
    want = [{'t_s': 0.5, 'node': '/uuv_1/controller', 'name': 'gains.L', 'value': 100.0},
            {'t_s': 1.2, 'node': '/uuv_2/controller', 'name': 'gains.trigger',
             'value': 'robust'}]
    assert a.parameter_changes == want  # the declarations (new_parameters) are not changes
    assert a.metrics['fleet']['parameter_changes'] == want
    assert set(bag_analysis.FLEET_KEYS) == set(a.metrics['fleet'])
    notes = [n for n in a.notes if n.startswith('parameter change')]
    assert notes == [
        'parameter change at t = 0.500 s (bag time): /uuv_1/controller gains.L = 100.0',
        'parameter change at t = 1.200 s (bag time): /uuv_2/controller gains.trigger = robust']
    drawn = []
    real = matplotlib.axes.Axes.axvline

    def spy(self, x=0, *args, **kw):
        drawn.append((x, kw.get('label')))
        return real(self, x, *args, **kw)

    monkeypatch.setattr(matplotlib.axes.Axes, 'axvline', spy)
    assert figures.plot_triggers(a, tmp_path / 'triggers.png').is_file()
    assert sorted(drawn, key=lambda d: (d[0], d[1] is None)) == [
        (0.5, 't = 0.50 s: /uuv_1/controller gains.L = 100.0'), (0.5, None),
        (1.2, 't = 1.20 s: /uuv_2/controller gains.trigger = robust'), (1.2, None)]


# A node's start: every kind of value, arrays empty and not (the CDR alignment of each).
_DECLARED = [('gains.L', 1.0), ('gains.m', 5), ('gains.trigger', 'event'), ('use_sim_time', False),
             ('blob', b'\x01\x02\x03'), ('flags', [True, False]), ('ids', [1, 2, 3]),
             ('none', []), ('weights', [0.5, 1.5]), ('names', ['uuv_1', 'uuv_22', '']),
             ('', '')]


@pytest.mark.parametrize('new, changed, deleted, kept', [
    (_DECLARED, (), (), False),  # declarations only: dropped
    (_DECLARED[:1], (), (), False),
    ((), (), (), False),  # an empty event changes nothing either
    ((), [('gains.L', 100.0)], (), True),  # what scripts/set_param.py makes
    (_DECLARED, [('gains.trigger', 'robust')], (), True),
    ((), (), [('ids', [1, 2, 3])], True),  # a deletion
    (_DECLARED[3:], _DECLARED[:3], _DECLARED[5:], True),
])
def test_the_recorder_keeps_only_parameter_changes_and_deletions(new, changed, deleted, kept):
    """
    The recorder's filter (recorder_node.parameter_event_is_change), on the CDR bytes.

    The bytes are rosbags' serialization, an implementation independent of the rclpy that
    reads them; cut short, they are kept (the analysis names what it cannot read).
    """
    data = _event('/uuv_1/controller', new=new, changed=changed, deleted=deleted)
    assert parameter_event_is_change(data) is kept
    for cut in (4, len(data) // 2, len(data) - 12):
        assert parameter_event_is_change(data[:cut]) is True


def test_a_bag_without_parameter_events_has_no_changes(tmp_path):
    w = record.BagWriter(tmp_path / 'bag')
    c = w.add_connection('/uuv_1/odom', 'nav_msgs/msg/Odometry')
    prefix = cdr.odometry_cdr_prefix(1)
    for k in range(3):
        w.write(c, k * NS // 10, cdr.odometry_cdr(prefix, k * 0.1, [0.0] * 3, [0.0] * 3))
    w.close()
    a = bag_analysis.analyze_bag(tmp_path / 'bag')
    assert a.parameter_changes == [] and a.metrics['fleet']['parameter_changes'] == []
    assert not any(n.startswith('parameter change') for n in a.notes)


# --------------------------------------------------------------------------- the graph

DURATION_S = 100.0
"""The mission (lockstep); the change lands some 1-5 s after CHANGE_AFTER_S."""
CHANGE_AFTER_S = 10.0
"""The change is asked for once the launcher reports this much simulated time. The plant is
paused (SIGSTOP) while the five set_param runs go on (each starts rclpy and discovers the node:
2-3 s of wall clock), so a fast graph cannot end the mission first: at RTF 10-25 a 100 s and
then a 150 s mission did (sessions 9 and 10) while the mission ran on meanwhile."""


def _set_params(env, *calls: tuple[str, ...]) -> list[subprocess.CompletedProcess]:
    """Run ``scripts/set_param.py`` once per argument tuple, all at once (the run goes on)."""
    procs = [subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'set_param.py'), *args],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env, cwd=REPO) for args in calls]
    out = []
    for args, proc in zip(calls, procs):
        stdout, stderr = proc.communicate(timeout=60)
        out.append(subprocess.CompletedProcess(args, proc.returncode, stdout, stderr))
    return out


def _wait_progress(proc, t_s: float, timeout: float) -> list[str]:
    """Read the launcher's stdout until a progress line reports >= t_s; return the lines."""
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        m = re.search(r'progress t=([0-9.]+) of', line)
        if m and float(m.group(1)) >= t_s:
            return lines
    raise AssertionError(f'no progress to t = {t_s} s: {"".join(lines)[-2000:]}')


def _trigger_events(bag: Path, topic: str) -> list[tuple[float, str]]:
    """(t_s, threshold_L) of each trigger event on ``topic``, in stamp order."""
    out = []
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic == topic]
        for c, _, raw in r.messages(connections=conns):
            kv = {v.key: v.value for v in r.deserialize(raw, c.msgtype).status[0].values}
            out.append((float(kv['t_s']), kv['threshold_L']))
    return sorted(out)


def test_raising_L_mid_run_is_validated_recorded_and_cuts_the_event_rate(tmp_path, ros_env):
    out = tmp_path / 'bag'
    # --ack-timeout 60: the plant, paused below, does not count the pause against them.
    proc = subprocess.Popen(run_fleet_cmd('--duration', str(DURATION_S), '--ack-timeout', '60',
                                          '--out', str(out)),
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=REPO, start_new_session=True)
    try:
        head = _wait_progress(proc, CHANGE_AFTER_S, 180)
        assert f'ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}' in head[0]  # what a user reads
        plant = node_pid(proc, 'uuv_plant.plant_node')
        os.kill(plant, signal.SIGSTOP)  # the mission waits; the controllers answer meanwhile
        try:
            (ok,) = _set_params(ros_env, ('/uuv_1/controller', 'gains.L', '100'))
            # Then four refused ones at once, each with its reason on one line.
            low, fixed, word, absent = _set_params(
                ros_env, ('/uuv_1/controller', 'gains.L', '-1'),
                ('/uuv_2/controller', 'gains.alpha', '2'),
                ('/uuv_3/controller', 'gains.trigger', 'often'),
                ('/uuv_9/controller', 'gains.L', '5', '--timeout', '2'))
        finally:
            os.kill(plant, signal.SIGCONT)  # and the run goes on
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    assert (ok.returncode, ok.stdout, ok.stderr) == (
        0, 'set_param: /uuv_1/controller: gains.L = 100\n', '')
    assert (low.returncode, low.stderr) == (
        2, 'set_param: /uuv_1/controller refused gains.L = -1: Parameter gains.L out of range '
        'Min: 0.0, Max: inf, value: -1.0\n')
    assert (fixed.returncode, fixed.stderr) == (
        2, 'set_param: /uuv_2/controller refused gains.alpha = 2: Trying to set a read-only '
        'parameter: gains.alpha.\n')
    assert (word.returncode, word.stderr) == (
        2, 'set_param: /uuv_3/controller refused gains.trigger = often: gains.trigger = '
        "'often': allowed event, time, robust, dynamic\n")
    assert absent.returncode == 1 and absent.stderr.startswith(
        'set_param: /uuv_9/controller: not found within 2 s on ROS_DOMAIN_ID=')
    # The sample the change took effect at: the controller logs how many it had handled
    # (lockstep: every sample from t = 0, so the next one is at N dt).
    log = (out / 'logs' / 'controllers.log').read_text()  # composed: the default at 3
    handled = [int(n) for n in re.findall(r'gains\.L = 100\.0: from the next sample on '
                                          r'\((\d+) handled\)', log)]
    assert len(handled) == 1, log[-2000:]
    t_eff = handled[0] * 0.01
    assert CHANGE_AFTER_S <= t_eff <= 50.0, t_eff  # where the factor was measured
    # threshold_L: 1 at every event before that sample, 100 at the first one after and on.
    ev = _trigger_events(out, '/uuv_1/trigger')
    before = {L for t, L in ev if t < t_eff - 1e-6}
    after = [L for t, L in ev if t >= t_eff - 1e-6]
    assert before == {'1'} and after and set(after) == {'100'}, (t_eff, ev[:3])
    for other in ('/uuv_2/trigger', '/uuv_3/trigger'):  # the refused changes changed nothing
        assert {L for _, L in _trigger_events(out, other)} == {'1'}
    # The bag records the change once (refused ones publish nothing), in simulated time.
    a = bag_analysis.analyze_bag(out)
    changes = a.metrics['fleet']['parameter_changes']
    assert [(c['node'], c['name'], c['value']) for c in changes] == [
        ('/uuv_1/controller', 'gains.L', 100.0)]
    # Only the change: the nodes' declarations at start are not written, nor counted as written.
    assert len(record.read_bag(out).data[bag_analysis.PARAMETER_EVENTS]) == 1
    recorder = json.loads((out / 'reports' / 'recorder.json').read_text())
    assert recorder['written'][bag_analysis.PARAMETER_EVENTS] == 1
    t_bag = changes[0]['t_s']
    assert abs(t_bag - t_eff) <= 1.0, (t_bag, t_eff)  # the recorder's newest sample then
    assert any(n.startswith(f'parameter change at t = {t_bag:.3f} s') for n in a.notes)
    # The event rate over [t_eff, end]: uuv_1 (L = 100) against uuv_2, uuv_3 (L = 1).
    rate = {}
    for name, v in a.vehicles.items():
        n = int(np.sum(v.event_t >= t_eff - 1e-6))
        rate[name] = n / (v.t[-1] - t_eff)
    ratio = (rate['uuv_2'] + rate['uuv_3']) / 2 / rate['uuv_1']
    assert ratio >= FACTOR, (rate, t_eff)
    print(f'change effective at t = {t_eff:.2f} s (bag time {t_bag:.2f} s); events per second '
          f'after it: {rate}; ratio {ratio:.3f}')
