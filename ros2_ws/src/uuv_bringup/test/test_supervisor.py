"""
The one supervisor (uuv_bringup.launch.supervisor) with stand-in nodes, no ROS.

Each node is fake_node.py (a process that runs, prints, exits as its parameters say), so the
supervision itself is what is tested: the end of a plan, the stop order, signals, early deaths,
the work folder moved into the run folder.
"""

from __future__ import annotations

from dataclasses import replace
import os
from pathlib import Path
import signal
import threading

import pytest
from uuv_bringup.launch.plan import LaunchPlan, NodeSpec, RUN_FOLDERS
from uuv_bringup.launch.runfolder import write_plan
from uuv_bringup.launch.supervisor import Supervisor

HERE = Path(__file__).resolve().parent
STOPPED = (130, -signal.SIGINT)
"""A stopped stand-in: its handler's 130, or killed by SIGINT while it was still starting."""


def _stopped(child, out: Path) -> bool:
    """
    Return whether a stand-in ended by the supervisor's SIGINT.

    A SIGINT before the stand-in's handler is set (a loaded machine: Python still starting)
    ends it with status 1 and a KeyboardInterrupt traceback in its log.
    """
    code = child.proc.returncode
    log = out / 'logs' / child.log_path.name  # the work folder has moved into the run folder
    return code in STOPPED or (code == 1 and 'KeyboardInterrupt' in log.read_text())


ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(
    filter(None, (str(HERE), os.environ.get('PYTHONPATH', '')))))


def _node(name: str, role: str, run_s: float = -1.0, code: int = 0, event: str = '') -> NodeSpec:
    params = {'run_s': run_s, 'code': code, **({'event': event} if event else {})}
    return NodeSpec(name, 'fake_node', role, params, ENV)


def _run(tmp_path, nodes, during=None):
    work, out = tmp_path / '.work', tmp_path / 'run'
    work.mkdir()
    plan = LaunchPlan(tuple(nodes), {'scenario.json': {'name': 'x'}}, RUN_FOLDERS)
    write_plan(work, plan)
    said: list[str] = []
    with Supervisor(work, out, said.append) as sup:
        children = sup.start(plan)
        if during is not None:
            during(sup)
        end = sup.watch(children)
    return end, said, out


def test_a_plan_with_a_plant_ends_with_it_and_stops_the_rest(tmp_path):
    end, said, out = _run(tmp_path, [_node('recorder', 'recorder'),
                                     _node('reference', 'reference'),
                                     _node('uuv_1/controller', 'controller'),
                                     _node('plant', 'plant', run_s=1.0)])
    assert end.reason == 'done' and end.plant_code == 0 and end.died == {} and said == []
    codes = {c.name: c.proc.returncode for c in end.children}
    # The nodes got SIGINT at the end (not "ended badly"); the recorder was drained (SIGUSR1).
    assert codes['plant'] == 0 and codes['recorder'] in (0, -signal.SIGUSR1)
    assert all(_stopped(c, out) for c in end.children
               if c.name in ('reference', 'uuv_1/controller'))
    assert sorted(p.name for p in out.iterdir()) == ['logs', 'reports', 'scenario.json', 'slices']
    assert 'fake node ends with 0' in (out / 'logs' / 'plant.log').read_text()
    assert not (tmp_path / '.work').exists()


def test_a_plan_without_a_plant_ends_when_every_node_has_ended(tmp_path):
    end, said, _ = _run(tmp_path, [_node('uuv_1/controller', 'controller', run_s=0.2),
                                   _node('uuv_2/controller', 'controller', run_s=0.4, code=4)])
    assert end.reason == 'done' and end.plant_code is None
    assert end.first_failure() == 4 and said == []


def test_a_node_that_dies_before_the_plant_is_named(tmp_path):
    end, said, _ = _run(tmp_path, [_node('uuv_1/controller', 'controller', run_s=0.0, code=1),
                                   _node('plant', 'plant', run_s=1.0)])
    assert end.reason == 'done' and list(end.died) == ['uuv_1/controller']
    # Noted, not said: the run's summary gives each abnormal end one line (launch.summary).
    assert end.died == {'uuv_1/controller': 'status 1: fake node ends with 1'} and said == []


def test_a_full_disk_stops_every_node(tmp_path):
    end, said, out = _run(tmp_path, [_node('recorder', 'recorder', event='bag_failed'),
                                     _node('plant', 'plant')])
    plant = next(c for c in end.children if c.name == 'plant')
    assert end.reason == 'failed' and _stopped(plant, out)
    assert said == ['run_fleet: a write failed (see below), stopping every node']


@pytest.mark.parametrize('sig, status', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_every_node_and_gives_its_status(tmp_path, sig, status):
    def later(_sup):
        threading.Timer(1.0, os.kill, (os.getpid(), sig)).start()

    handler = signal.getsignal(sig)
    end, said, out = _run(tmp_path, [_node('recorder', 'recorder'), _node('viewer', 'viewer'),
                                     _node('plant', 'plant')], later)
    assert end.reason == 'signal' and end.signal_status == status
    assert said == [f'run_fleet: {signal.Signals(sig).name} received, stopping every node']
    assert all(_stopped(c, out) for c in end.children)  # the viewer at the very end
    assert signal.getsignal(sig) is handler  # the launcher's own handler is back


def test_a_node_gets_the_niceness_its_spec_asks_for(tmp_path):
    """Every thread of the process (it asks before exec); nothing said when granted."""
    if os.geteuid() != 0:
        pytest.skip('raising a priority needs root or CAP_SYS_NICE')
    seen = {}

    def look(sup):
        (c,) = sup.children
        seen['nice'] = os.getpriority(os.PRIO_PROCESS, c.proc.pid)
        seen['refused'] = c.nice_refused

    spec = replace(_node('plant', 'plant', run_s=0.5), nice=-4)
    end, said, _ = _run(tmp_path, [spec], during=look)
    assert seen == {'nice': -4, 'refused': False} and end.plant_code == 0
    assert not any('priority' in s for s in said)


def test_a_niceness_refused_is_said_and_the_run_goes_on(tmp_path, monkeypatch):
    """Without CAP_SYS_NICE os.nice raises in the child: it runs at 0, the run says so."""
    def refuse(_inc):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'nice', refuse)  # the forked child runs the patched os.nice
    spec = replace(_node('plant', 'plant', run_s=0.5), nice=-10)
    end, said, _ = _run(tmp_path, [spec])
    assert end.plant_code == 0
    assert said == ['run_fleet: note: plant at normal priority (raising it needs root or '
                    'CAP_SYS_NICE): real time may lag under load'], said
