"""
Shared test helpers.

Every test that starts nodes gets its own ROS_DOMAIN_ID and stays on loopback, and runs with the
test settings of :data:`TEST_SETTINGS` unless it asks for the production ones. The suite runs on
pytest-xdist workers (pytest.ini); a test marked ``exclusive`` runs with no other test beside it
(docs/faults.md, "Test settings").
"""

from __future__ import annotations

import contextlib
from dataclasses import replace
import fcntl
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import pytest

REPO = Path(__file__).resolve().parent

TEST_SETTINGS = {'UUV_GRAPH_WATCH_S': '0.5', 'UUV_DDS_HEARTBEAT_S': '0.1'}
"""Test settings where they are not what a test is about (docs/faults.md, "Test settings"):
the plant's graph watch (3.5 s in production) and the DDS writers' heartbeat (3 s: the end of
a run waits about 2.7 s for the last acknowledgements). Production defaults are unchanged; the
isolation tests, whose subject is the watch, run with them."""
for _k, _v in TEST_SETTINGS.items():
    os.environ.setdefault(_k, _v)


def env_with_domain(domain: int, production: bool = False) -> dict:
    """
    Return the environment for child processes: LOCALHOST discovery, domain ``domain``.

    ``production``: without the test settings (:data:`TEST_SETTINGS`).
    """
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    if production:
        for k in TEST_SETTINGS:
            env.pop(k, None)
    return env


def domain_for(salt: int) -> int:
    """
    Return a free domain ID in 1..101, starting from one derived from this process and ``salt``.

    Free = no run on this machine holds its lock now (uuv_bringup.launch.rosenv); the launcher
    claims it when the test's run starts, so a clash with another suite's run is refused
    (exit 2) rather than mixed.
    """
    from uuv_bringup.launch.rosenv import domain_is_free

    worker, workers = _worker()
    start = (os.getpid() * 13 + salt * 7) % 101
    for k in range(101):
        d = 1 + (start + k) % 101
        if (d - 1) % workers == worker and domain_is_free(d):
            return d
    return 1 + start


def _worker() -> tuple[int, int]:
    """Return (this xdist worker's index, the number of workers); (0, 1) without xdist."""
    name = os.environ.get('PYTEST_XDIST_WORKER', '')
    if not name.startswith('gw'):
        return 0, 1
    return int(name[2:]), int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))


def pytest_xdist_auto_num_workers(config):
    """
    Return the workers of ``--numprocesses=auto``: one per core and one more.

    The graph tests wait (DDS discovery, a paused node, a real-time run) as much as they compute;
    a third worker on two cores fills those waits (docs/faults.md, "Test settings").
    """
    return (os.cpu_count() or 1) + 1


_HELD: list = []
"""The machine lock this worker still holds alone after an exclusive test whose next test is
exclusive too (one drain of the other workers for a run of them, not one each)."""


@contextlib.contextmanager
def _machine_share(config, exclusive: bool, keep: bool = False):
    """
    Hold the machine shared with the other workers, or alone if ``exclusive``.

    Two file locks of this test session (a gate and the machine): a test takes the machine
    shared; an exclusive one first closes the gate (no new test starts) and then waits until the
    running ones end. ``keep``: an exclusive test followed by another keeps the machine for it.
    Without xdist: nothing to share.
    """
    info = getattr(config, 'workerinput', None)
    if info is None:
        yield
        return
    if _HELD and exclusive:  # the previous exclusive test kept it for this one
        machine = _HELD.pop()
    else:
        folder = Path(tempfile.gettempdir()) / f'uuv-pytest-{info["testrunuid"]}'
        folder.mkdir(exist_ok=True)
        machine = open(folder / 'machine', 'a')
        with open(folder / 'gate', 'a') as gate:
            fcntl.flock(gate, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
            fcntl.flock(machine, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
            fcntl.flock(gate, fcntl.LOCK_UN)
    try:
        yield
    finally:
        if exclusive and keep:
            _HELD.append(machine)
        else:
            fcntl.flock(machine, fcntl.LOCK_UN)
            machine.close()


def _exclusive(item) -> bool:
    return item is not None and item.get_closest_marker('exclusive') is not None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Run each test (set-up, call, tear-down) holding the machine: alone if marked exclusive."""
    with _machine_share(item.config, _exclusive(item), keep=_exclusive(nextitem)):
        yield


HEAVY_FIRST = (
    'tests/test_stalls.py', 'tests/test_tools.py', 'tests/test_faults.py', 'tests/test_modes.py',
    'tests/test_bench.py', 'ros2_ws/src/uuv_bringup/test/test_path_separation.py',
    'ros2_ws/src/uuv_bringup/test/test_closed_loop.py', 'tests/test_multihost.py',
    'tests/test_viewer.py', 'tests/test_isolation.py', 'tests/test_consensus_graph.py',
    'ros2_ws/src/uuv_ft_controller/test/test_scalar.py',
    'ros2_ws/src/uuv_bringup/test/test_lint.py', 'tests/test_path_graph.py',
)
"""The modules that take longest (wall s on 2 cores, session 9's suite; docs/faults.md, "Test
settings"), longest first. The workers take whole modules in collection order (pytest.ini:
``--dist=loadscope --no-loadscope-reorder``), so these start first and the short ones fill the
end: an ordering only; no test's result depends on it."""


def pytest_collection_modifyitems(config, items):
    """Put the modules of :data:`HEAVY_FIRST` first, in its order; the rest keep theirs."""
    rank = {name: k for k, name in enumerate(HEAVY_FIRST)}

    def key(item):
        path = Path(str(item.fspath)).resolve()
        try:
            rel = path.relative_to(REPO).as_posix()
        except ValueError:
            rel = ''
        return rank.get(rel, len(rank))

    items.sort(key=key)  # stable: the order inside a module, and of the rest, is kept


def run(cmd: list[str], env: dict | None = None,
        timeout: float = 240) -> subprocess.CompletedProcess:
    """Run a command from the checkout, capturing its output as text."""
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, cwd=REPO)


@pytest.fixture
def ros_env(worker_domain):
    """Environment for child processes: LOCALHOST discovery and a domain of this test's own."""
    return env_with_domain(worker_domain)


_counter = {'n': 0}


@pytest.fixture
def worker_domain():
    """Return a domain ID per test: derived from the process id and a counter, in 1..101."""
    _counter['n'] += 1
    return domain_for(_counter['n'])


def run_fleet_cmd(*args: str) -> list[str]:
    return [sys.executable, str(REPO / 'scripts' / 'run_fleet.py'), *args]


def graph_and_batch(folder: Path, name: str, text: str, duration: float, salt: int):
    """
    Run the scenario ``text`` (written to ``folder/name.yaml``) through the graph and the batch.

    Return (bag folder, the scenario cut to ``duration``, the batch core's result); the graph
    run must exit 0.
    """
    from uuv_bringup.sim.batch import simulate
    from uuv_ft_controller.scenario import load_scenario

    path = folder / f'{name}.yaml'
    path.write_text(text)
    out = folder / 'bag'
    proc = run(run_fleet_cmd('--scenario', str(path), '--duration', str(duration), '--out',
                             str(out), '--quiet'), env_with_domain(domain_for(salt)))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    scenario = replace(load_scenario(path), duration_s=duration)
    return out, scenario, simulate(scenario)


# Missions run once per session and shared (the fixture shared_run) by the tests that need that
# very mission and only read what it leaves: each graph run costs some 5 s of wall clock
# however short, as the plant watches the DDS graph for runguard.GRAPH_WATCH_S from its start.
LOCKSTEP_RUN = ('--duration', '4')
"""The paper scenario, default mode (the 3 controllers composed, lockstep, recording on):
test_graph.py, test_modes.py (the default mode), test_faults.py (one of two identical runs)."""
SEPARATE_RUN = ('--duration', '3', '--separate')
"""The paper scenario, one process per controller, recording on: test_modes.py (the separate mode),
test_isolation.py (the run alone that two runs in one domain are compared with)."""
NO_RECORD_RUN = ('--duration', '2', '--no-record')
"""The paper scenario, default mode, recording off: test_modes.py (the no-record mode, and the
default observer's accel subscriptions beside the odometry observer's)."""


def samples_of(args: tuple[str, ...]) -> int:
    """Return the samples of a paper-scenario mission run with ``args`` (t = 0, ..., duration)."""
    return round(float(args[args.index('--duration') + 1]) / 0.01) + 1


@pytest.fixture(scope='session')
def shared_run(tmp_path_factory):
    """
    Return ``get(*args) -> (CompletedProcess, out)``: run_fleet.py with ``args``, run once.

    The first test asking for a mission runs it (a domain of its own, output in a session
    temporary folder); every later one gets the same result. A test using it must not change
    ``out``.
    """
    cache: dict[tuple[str, ...], tuple[subprocess.CompletedProcess, Path]] = {}

    def get(*args: str) -> tuple[subprocess.CompletedProcess, Path]:
        if args not in cache:
            out = tmp_path_factory.mktemp('shared') / 'run'
            env = env_with_domain(domain_for(3000 + len(cache)))
            cache[args] = run(run_fleet_cmd(*args, '--out', str(out)), env), out
        return cache[args]

    return get


def start_fleet(args, env, out):
    return subprocess.Popen(
        run_fleet_cmd(*args, '--out', str(out)),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        start_new_session=True,
    )


def children_of(pid: int) -> list[int]:
    out = []
    for p in Path('/proc').iterdir():
        if p.name.isdigit():
            try:
                stat = (p / 'stat').read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(')', 1)[1].split()[1])
            if ppid == pid:
                out.append(int(p.name))
    return out


def node_pid(proc, needle: str) -> int:
    """Return the pid of run_fleet's child process whose command line holds ``needle``."""
    for k in children_of(proc.pid):
        try:
            cmd = Path(f'/proc/{k}/cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
        if needle in cmd:
            return k
    raise AssertionError(f'no process with {needle!r}')


def wait_for(pred, timeout, what, proc=None):
    """Poll ``pred`` every 0.1 s for ``timeout`` s; fail at once if ``proc`` has ended."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        if proc is not None and proc.poll() is not None:
            err = proc.stderr.read()[-2000:] if proc.stderr else ''
            raise AssertionError(f'run_fleet ended (exit {proc.returncode}) before {what}: {err}')
        time.sleep(0.1)
    raise AssertionError(f'timed out waiting for {what}')


def mission_started(proc_out: Path) -> bool:
    logs = list(proc_out.parent.glob(f'.{proc_out.name}.*/logs/plant.log'))
    return any('ready' in p.read_text() for p in logs)


def kill_controller(proc, vehicle: str) -> None:
    """SIGKILL the controller process of ``vehicle`` (e.g. 'uuv_2') among run_fleet's children."""
    import signal

    victim = None
    for k in children_of(proc.pid):
        cmd = Path(f'/proc/{k}/cmdline').read_bytes().replace(b'\0', b' ').decode()
        if f'__ns:=/{vehicle}' in cmd:
            victim = k
    assert victim is not None, f'no controller process for {vehicle}'
    os.kill(victim, signal.SIGKILL)
