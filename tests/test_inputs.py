"""Bad input is refused before anything starts: one line, exit status 2, nothing written."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO, run_fleet_cmd
import pytest
from uuv_ft_controller.gains import ControllerGains, GainsError
from uuv_ft_controller.scenario import load_scenario, Scenario, ScenarioError

PAPER = REPO / 'scenarios' / 'paper.yaml'


@pytest.mark.parametrize(
    'name',
    sorted(p.stem for p in (REPO / 'scenarios').glob('paper*.yaml')),
)
def test_paper_scenarios_load(name):
    sc = load_scenario(REPO / 'scenarios' / f'{name}.yaml')
    assert sc.name == name and sc.n_vehicles == 3
    # The printed k0_psi = 500 only in the 1 kHz scenario (k0_psi dt = 0.5 < 2).
    k0_psi = 500.0 if name == 'paper_printed_gains_1khz' else 6.0
    assert sc.gains.k1_reading == 'gain' and sc.gains.trigger == 'event'
    assert (
        sc.gains.k0 == (6.0, 6.0, k0_psi)
        and sc.gains.k0[2] * sc.sample_period_s < 2
        and sc.gains.alpha == 0.1
        and sc.gains.m == 5
        and sc.gains.n == 7
    )


TEAM = {'consensus_ring3': 3, 'consensus_chain10': 10, 'consensus_random10': 10,
        'consensus_star30': 30, 'consensus_crossing': 4}
"""The shipped consensus scenarios and their teams (a new file must be added here)."""


@pytest.mark.parametrize(
    'name',
    sorted(p.stem for p in (REPO / 'scenarios').glob('consensus_*.yaml')),
)
def test_consensus_scenarios_load(name):
    """The paper's gains with the no-lockout trigger, and a network that reaches every vehicle."""
    sc = load_scenario(REPO / 'scenarios' / f'{name}.yaml')
    assert sc.name == name and sc.communication is not None
    assert sc.gains.trigger == 'robust' and sc.gains.k0 == (6.0, 6.0, 6.0)
    assert sc.n_vehicles == TEAM[name]
    assert list(sc.communication.pinned) == [1]


def test_gain_defaults_are_the_papers():
    g = ControllerGains()
    assert (g.l1, g.l2, g.l3, g.l4, g.c2) == (0.01, 0.5, (1.0,) * 3, (1.0,) * 3, 0.5)
    assert (g.alpha, g.beta, g.m, g.n, g.a0, g.b0) == (0.1, 0.2, 5, 7, 0.2, 1.2)
    assert g.k0 == (6.0, 6.0, 500.0) and g.k1 == (5.0, 5.0, 10.0)


@pytest.mark.parametrize(
    'gains, text',
    [
        ({'m': 7, 'n': 5}, 'allowed m < n'),
        ({'m': 4}, 'gains.m = 4: allowed a positive odd integer'),
        ({'a0': 1.0}, 'gains.a0 = 1.0: allowed in (0, 1)'),
        ({'b0': 1.0}, 'gains.b0 = 1.0: allowed > 1'),
        ({'c2': 0.0}, 'gains.c2 = 0.0: allowed in (0, 1)'),
        ({'L': -1}, 'gains.L = -1.0: allowed >= 0'),
        ({'alpha': 0}, 'gains.alpha = 0.0: allowed > 0'),
        ({'k2': [1, -1, 1]}, 'gains.k2[1] = -1: allowed > 0'),
        ({'k0': [1, 2]}, 'gains.k0 = [1, 2]: allowed 3 finite numbers > 0'),
        ({'beta': float('nan')}, 'gains.beta = nan: allowed a finite number'),
        ({'bogus': 1}, 'gains.bogus: unknown key'),
        ({'trigger': 'sometimes'},
         "gains.trigger = 'sometimes': allowed event, time, robust, dynamic"),
        ({'k1_reading': 'multiplier'}, "gains.k1_reading = 'multiplier': allowed divisor, gain"),
        ({'law_form': 'LITERAL'}, "gains.law_form = 'LITERAL': allowed consistent, literal"),
    ],
)
def test_bad_gains_name_field_value_and_range(gains, text):
    with pytest.raises(GainsError) as err:
        ControllerGains.from_mapping(gains)
    assert text in str(err.value)


@pytest.mark.parametrize(
    'data, text',
    [
        ({'colour': 'red'}, 'colour: unknown key'),
        ({'duration_s': 0}, 'duration_s = 0: allowed in (0, 1e+09] s'),
        ({'duration_s': float('inf')}, 'duration_s = inf'),
        ({'vehicles': []}, 'vehicles = []: allowed a non-empty list'),
        (
            {'vehicles': [{'eta0': [0, 0]}]},
            'vehicles[0].eta0 = [0, 0]: allowed a list of 3 finite numbers',
        ),
        ({'vehicles': [{'eta0': [0, 0, 0], 'offset': [1, 2, 3, 4]}]}, 'vehicles[0].offset'),
        ({'mass_scale': -1}, 'mass_scale = -1: allowed in [0.1, 10]'),
        ({'disturbance_delta': 'big'}, "disturbance_delta = 'big'"),
        ({'link': {'drop_probability': 1.5}}, 'link.drop_probability = 1.5: allowed in [0, 1)'),
        ({'sample_period_s': 0.001, 'plant_substep_s': 0.0025}, 'plant_substep_s = 0.0025'),
        ({'noise': {'position_m': -1}}, 'noise.position_m = -1: allowed in [0, 1000] m'),
        ({'current': {'speed_mps': -0.1}}, 'current.speed_mps = -0.1: allowed in [0, 10] m/s'),
        ({'current': {'variation': 1.0}}, 'current.variation = 1.0: allowed in [0, 1)'),
        ({'noise': {'colour': 'pink'}}, 'noise.colour: unknown key'),
        ({'gains': {'observer': 'gps'}}, "gains.observer = 'gps': allowed acceleration, odometry"),
        (
            {'gains': {'sample_period_s': 0.01}},
            "gains.sample_period_s: the sample period is the mission's",
        ),
    ],
)
def test_bad_scenarios(data, text):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_mapping(data)
    assert text in str(err.value)


def test_malformed_and_missing_files(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gains: [1, 2\n')
    with pytest.raises(ScenarioError, match='not valid YAML at line'):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match='not found'):
        load_scenario(tmp_path / 'nope.yaml')


@pytest.mark.parametrize(
    'args, text',
    [
        (['--vehicles', '0'], '--vehicles: 0 is below 1'),
        (['--vehicles', 'two'], 'is not an integer'),
        (['--duration', '-3'], '--duration: -3 is not a finite number > 0'),
        (['--duration', 'nan'], 'not a finite number > 0'),
        (['--scenario', '/nonexistent/x.yaml'], 'not found'),
        (['--gain', 'a0=2'], 'gains.a0 = 2.0: allowed in (0, 1)'),
        (['--gain', 'trigger=sometimes'],
         "gains.trigger = 'sometimes': allowed event, time, robust, dynamic"),
        (['--rate-factor', '2'], '--rate-factor needs --real-time'),
        (['--frobnicate'], 'unrecognized arguments: --frobnicate'),
    ],
)
def test_run_fleet_refuses_bad_options(args, text, tmp_path, ros_env):
    out = tmp_path / 'bag'
    proc = subprocess.run(
        run_fleet_cmd(*args, '--out', str(out)),
        capture_output=True,
        text=True,
        env=ros_env,
        timeout=60,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('run_fleet: ') and text in lines[0], proc.stderr
    assert 'Traceback' not in proc.stderr and not out.exists()


def test_run_fleet_refuses_existing_bag(tmp_path, ros_env):
    out = tmp_path / 'bag'
    out.mkdir()
    (out / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    proc = subprocess.run(
        run_fleet_cmd('--out', str(out)), capture_output=True, text=True, env=ros_env, timeout=60
    )
    assert proc.returncode == 2 and 'holds a bag' in proc.stderr and '--overwrite' in proc.stderr
    assert (out / 'metadata.yaml').read_text() == 'rosbag2_bagfile_information: {}\n'


@pytest.mark.parametrize('content', [['notes.txt'], ['metadata.yaml', 'thesis.tex'], []])
def test_overwrite_replaces_only_a_run_folder(tmp_path, ros_env, content):
    """--overwrite of a folder that is not a run (``--out . --overwrite``) deletes nothing."""
    out = tmp_path / 'mine'
    out.mkdir()
    for name in content:
        (out / name).write_text('keep me\n')
    proc = subprocess.run(run_fleet_cmd('--out', str(out), '--overwrite'), capture_output=True,
                          text=True, env=ros_env, timeout=60)
    assert proc.returncode == 2 and 'replaces only a folder this launcher wrote' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == sorted(content)


def test_reproduce_paper_overwrite_replaces_only_its_own_folder(tmp_path):
    out = tmp_path / 'mine'
    out.mkdir()
    (out / 'notes.txt').write_text('keep me\n')
    proc = subprocess.run([sys.executable, str(REPO / 'scripts' / 'reproduce_paper.py'), '--out',
                           str(out), '--overwrite'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'replaces only a folder this tool wrote' in proc.stderr
    assert (out / 'notes.txt').read_text() == 'keep me\n'


# Out of a descriptor's range or of the wrong type, rclpy refuses the override at declare time;
# uuv_node_runtime.lifecycle.declare_parameters turns that into one line naming the parameter, the
# value and what is allowed (exit 2).
@pytest.mark.parametrize(
    'module, param, text',
    [
        (
            'uuv_plant.plant_node',
            'rate_factor:=-1.0',
            'plant: parameter rate_factor = -1.0: allowed in (0, 1000]',
        ),
        ('uuv_plant.plant_node', 'rate_factor:=5000.0',
         'parameter rate_factor = 5000.0: allowed in (0, 1000]'),
        (
            'uuv_plant.plant_node',
            'rate_factor:=2',
            "parameter 'rate_factor' to '2' of type 'INTEGER', expecting type 'DOUBLE'",
        ),
        (
            'uuv_plant.plant_node',
            'ready_timeout_s:=-5.0',
            'parameter ready_timeout_s = -5.0: allowed in (0, 86400] s',
        ),
        ('uuv_plant.plant_node', 'progress_every_s:=.nan',
         'parameter progress_every_s = nan: allowed in (0, 86400] s'),
        (
            'uuv_plant.plant_node',
            'ack_timeout_s:=0.0',
            'plant: parameter ack_timeout_s = 0.0: allowed',
        ),
        (
            'uuv_plant.plant_node',
            'lockstep:=maybe',
            "parameter 'lockstep' to 'maybe' of type 'STRING', expecting type 'BOOL'",
        ),
        (
            'uuv_plant.plant_node',
            'scenario:=/nonexistent.yaml',
            "plant: scenario file '/nonexistent.yaml': not found",
        ),
        (
            'uuv_bringup.record.recorder_node',
            'vehicles:=0',
            'recorder: parameter vehicles = 0: allowed >= 1',
        ),
        (
            'uuv_ft_controller.controller_node',
            'vehicle_index:=7',
            'controller: vehicle_index = 7: allowed 1..3',
        ),
        (
            'uuv_ft_controller.controller_node',
            'vehicle_index:=-1',
            'controller: parameter vehicle_index = -1: allowed 0..9999',
        ),
        ('uuv_ft_controller.controller_node', 'vehicle_index:=1.5', "expecting type 'INTEGER'"),
        (
            'uuv_ft_controller.controller_node --composed',
            'vehicles:=0',
            'controller: parameter vehicles = 0: allowed 1..9999',
        ),
        (
            'uuv_ft_controller.reference_node',
            'report:=3',
            'reference: parameter report: wrong type',
        ),
    ],
)
def test_nodes_refuse_bad_ros_parameters(module, param, text, ros_env, tmp_path):
    module, *extra = module.split()
    args = [sys.executable, '-m', module, *extra, '--ros-args', '-p', param]
    if 'recorder' in module:
        args += ['-p', f'bag:={tmp_path / "bag"}']
    proc = subprocess.run(args, capture_output=True, text=True, env=ros_env, timeout=60)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and text in lines[0], proc.stderr
    assert not (tmp_path / 'bag').exists()


def test_an_internal_error_is_one_line_and_exit_1_never_2(monkeypatch, capsys, tmp_path):
    """A defect (not bad input) in the launcher: exit 1, one line naming it, no traceback."""
    from uuv_bringup.launch import launcher

    def broken(ns):
        raise RuntimeError('a defect ' + 'x' * 500)

    monkeypatch.setattr(launcher, 'resolve', broken)
    monkeypatch.delenv('UUV_DEBUG', raising=False)
    code = launcher.main(['--duration', '1', '--out', str(tmp_path / 'run')])
    err = capsys.readouterr().err
    assert code == 1
    (line,) = err.strip().splitlines()
    assert line.startswith("run_fleet: internal error: RuntimeError: 'a defect xxx")
    assert 'test_inputs.py:' in line and 'UUV_DEBUG=1' in line and len(line) < 400
    assert not (tmp_path / 'run').exists()
    monkeypatch.setenv('UUV_DEBUG', '1')
    with pytest.raises(RuntimeError):
        launcher.main(['--duration', '1'])


def test_run_fleet_refuses_a_bad_priority_setting(tmp_path, ros_env):
    """UUV_REAL_TIME_NICE (launch.plan): off or unset, anything else one line and status 2."""
    out = tmp_path / 'bag'
    proc = subprocess.run(run_fleet_cmd('--real-time', '--out', str(out)), capture_output=True,
                          text=True, env=dict(ros_env, UUV_REAL_TIME_NICE='high'), timeout=60)
    assert proc.returncode == 2 and not out.exists()
    assert proc.stderr == ("run_fleet: UUV_REAL_TIME_NICE = 'high': allowed off (or unset: the "
                           'plant and the controllers raised in real time)\n')
