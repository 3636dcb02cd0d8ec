"""
The launch plan (uuv_bringup.launch.plan): what each role starts, built without starting it.

Pure: no process, no file. The launch facts come from the mission's ``run.launch`` alone.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from conftest import REPO
import pytest
from uuv_bringup.cli import UsageError
from uuv_bringup.launch import plan as P
from uuv_bringup.launch.launcher import options_of, parse_args, settings_of
from uuv_ft_controller.scenario import load_scenario
from uuv_ft_controller.slice import slice_for
from uuv_msgs_py.mission import RunInfo

PAPER = load_scenario(REPO / 'scenarios' / 'paper.yaml')
RING = load_scenario(REPO / 'scenarios' / 'consensus_ring3.yaml')
WORK = Path('/nowhere/.run.x')
ENV = {'ROS_DOMAIN_ID': '7'}


def _fleet(argv: list[str], sc=PAPER):
    """Return (mission with its run, plan) as the launcher builds them for ``argv``."""
    ns = parse_args(argv)
    sc = replace(sc, run=RunInfo('r1', launch=settings_of(ns).to_dict()))
    return sc, P.fleet_plan(sc, options_of(ns, WORK, Path('/nowhere/run'), ENV))


def test_the_whole_graph_in_start_order():
    sc, plan = _fleet(['--separate'])
    assert [n.name for n in plan.nodes] == ['recorder', 'reference', 'uuv_1/controller',
                                            'uuv_2/controller', 'uuv_3/controller', 'plant']
    assert [n.role for n in plan.nodes] == ['recorder', 'reference', 'controller', 'controller',
                                            'controller', 'plant']
    c2 = plan.nodes[3]
    assert (c2.module, c2.namespace, c2.args) == ('uuv_ft_controller.controller_node', '/uuv_2',
                                                  ())
    assert c2.params == {'lockstep': True, 'record': True, 'acknowledge_samples': False,
                         'slice': '/nowhere/.run.x/slices/uuv_2_slice.json', 'vehicle_index': 2,
                         'report': '/nowhere/.run.x/reports/uuv_2_controller.json'}
    assert plan.node('plant').params == {
        'scenario': '/nowhere/.run.x/scenario.json', 'lockstep': True, 'record': True,
        'rate_factor': 1.0, 'ack_timeout_s': 5.0, 'ready_timeout_s': 120.0,
        'recorder_timeout_s': 60.0,
        'report': '/nowhere/.run.x/reports/plant.json'}
    assert plan.node('recorder').params['bag'] == '/nowhere/run'
    assert all(n.env == ENV for n in plan.nodes)
    assert plan.folders == ('logs', 'reports', 'slices')
    assert list(plan.files) == ['scenario.json',
                                *(f'slices/uuv_{i}_slice.json' for i in (1, 2, 3))]
    assert plan.files['scenario.json'] == sc.to_dict()
    assert plan.files['slices/uuv_3_slice.json'] == slice_for(sc, 3).to_dict()


def test_the_launch_facts_travel_once_in_run_launch():
    """Every node parameter that says a launch fact is the mission's run.launch value."""
    argv = ['--real-time', '--measure-response', '--ack-timeout', '2', '--ready-timeout', '30',
            '--no-record']
    sc, plan = _fleet(argv)
    assert dict(sc.run.launch) == {'lockstep': False, 'record': False,
                                   'acknowledge_samples': True, 'ack_timeout_s': 2.0,
                                   'ready_timeout_s': 30.0}
    assert P.LaunchSettings.of(sc).to_dict() == dict(sc.run.launch)
    assert plan.node('recorder') is None
    plant = plan.node('plant').params
    assert (plant['lockstep'], plant['record'], plant['ack_timeout_s'],
            plant['ready_timeout_s']) == (False, False, 2.0, 30.0)
    for c in plan.of_role('controller'):
        assert (c.params['lockstep'], c.params['record'],
                c.params['acknowledge_samples']) == (False, False, True)
    # A controllers' host reads the same section of /mission/config: the same facts.
    joined = P.joined_plan(sc, (2,), False, WORK, ENV).nodes[0].params
    assert (joined['lockstep'], joined['record'], joined['acknowledge_samples']) == (
        False, False, True)
    assert joined['start_timeout_s'] == 30.0 + P.START_MARGIN_S
    assert joined['idle_exit_s'] == 2 * 2.0 + P.IDLE_MARGIN_S


def test_an_older_run_without_launch_settings_gets_the_defaults():
    sc = replace(PAPER, run=RunInfo('r1'))
    assert P.LaunchSettings.of(sc) == P.LaunchSettings()
    assert P.LaunchSettings.of(PAPER) == P.LaunchSettings()  # no run at all


def test_compose_starts_one_process_for_every_controller():
    _, plan = _fleet(['--compose'])
    (c,) = plan.of_role('controller')
    assert (c.name, c.args, c.namespace) == ('controllers', ('--composed',), None)
    assert c.params['vehicles'] == 3 and 'only' not in c.params
    assert c.params['slice_dir'] == '/nowhere/.run.x/slices'


@pytest.mark.parametrize('n, argv, processes', [
    (P.COMPOSE_FROM_VEHICLES - 1, [], P.COMPOSE_FROM_VEHICLES - 1),
    (P.COMPOSE_FROM_VEHICLES, [], 1),
    (10, [], 1),
    (10, ['--separate'], 10),
    (2, ['--compose'], 1),
    (3, [], 1),
    (3, ['--separate'], 3),
    (1, [], 1),
])
def test_the_team_size_decides_composition_unless_told(n, argv, processes):
    _, plan = _fleet(argv, PAPER.with_vehicles(n))
    ctl = plan.of_role('controller')
    assert len(ctl) == processes
    if processes == 1 and n > 1:
        assert ctl[0].args == ('--composed',) and ctl[0].params['vehicles'] == n
    else:
        assert [c.params['vehicle_index'] for c in ctl] == list(range(1, n + 1))


def test_compose_and_separate_exclude_each_other():
    with pytest.raises(UsageError, match='--separate: not allowed with argument --compose'):
        parse_args(['--compose', '--separate'])


def test_role_plant_starts_no_controller_but_writes_every_slice():
    _, plan = _fleet(['--role', 'plant'])
    assert [n.role for n in plan.nodes] == ['recorder', 'reference', 'plant']
    assert len([f for f in plan.files if f.startswith('slices/')]) == 3


@pytest.mark.parametrize('name', ['paper_noisy', 'paper_sensors'])
def test_the_viewer_draws_the_truth_where_the_plant_publishes_it(name):
    _, plan = _fleet(['--view', '0'], load_scenario(REPO / 'scenarios' / f'{name}.yaml'))
    assert plan.node('viewer').params['truth'] is True  # a sensors run has no /uuv_i/odom


def test_the_viewer_and_the_bag_options():
    _, plan = _fleet(['--view', '0', '--view-rate', '5', '--max-bag-size', '2',
                      '--max-bag-duration', '10'])
    assert [n.role for n in plan.nodes][:3] == ['recorder', 'reference', 'viewer']
    assert plan.node('viewer').params == {'vehicles': 3, 'host': '127.0.0.1', 'port': 0,
                                          'rate_hz': 5.0,
                                          'report': '/nowhere/.run.x/reports/viewer.json',
                                          'truth': False}
    rec = plan.node('recorder').params
    assert (rec['max_bag_size_mb'], rec['max_bag_duration_s'], rec['consensus']) == (
        2.0, 10.0, False)


def test_a_consensus_mission_records_the_channel():
    _, plan = _fleet([], RING)
    assert plan.node('recorder').params['consensus'] is True


@pytest.mark.parametrize('compose', [False, True])
def test_a_controllers_host_starts_only_its_vehicles(compose):
    sc = replace(PAPER, duration_s=2.0, run=RunInfo('r1', launch=P.LaunchSettings().to_dict()))
    plan = P.joined_plan(sc, (1, 3), compose, WORK, ENV)
    assert list(plan.files) == ['scenario.json', 'slices/uuv_1_slice.json',
                                'slices/uuv_3_slice.json']
    assert plan.folders == ()  # made by the join plan
    params = [n.params for n in plan.nodes]
    if compose:
        assert len(params) == 1 and params[0]['only'] == '1,3' and params[0]['vehicles'] == 3
    else:
        assert [p['vehicle_index'] for p in params] == [1, 3]
    assert all(p['end_at_s'] == pytest.approx(2.0) for p in params)


def test_the_join_plan():
    plan = P.join_plan(WORK, ENV, None, 60)
    (join,) = plan.nodes
    assert (join.name, join.module, join.role) == ('run_fleet_join',
                                                   'uuv_bringup.launch.join_node', 'join')
    assert join.params == {'out': '/nowhere/.run.x/scenario.json', 'timeout_s': 60.0}
    assert P.join_plan(WORK, ENV, 'r1', 5).nodes[0].params['run_id'] == 'r1'
    assert plan.folders == P.RUN_FOLDERS and not plan.files


@pytest.mark.parametrize('argv', [[], ['--separate']])
def test_real_time_raises_the_plant_and_the_controllers_only(argv):
    _, lockstep = _fleet(argv)
    assert {n.nice for n in lockstep.nodes} == {0}
    _, rt = _fleet(['--real-time', *argv])
    nice = {n.role: n.nice for n in rt.nodes}
    assert nice == {'recorder': -5, 'reference': 0, 'controller': -5, 'plant': -10}
    assert nice == {r: P.nice_for(r, lockstep=False) for r in nice}


def test_the_measurement_setting_keeps_real_time_at_normal_priority(monkeypatch):
    monkeypatch.setitem(ENV, P.NICE_ENV, 'off')
    _, rt = _fleet(['--real-time'])
    assert {n.nice for n in rt.nodes} == {0}
