"""
A full disk: the bag writer, the node life cycle, the launcher and repair_bag.py.

Without ROS: :class:`uuv_bringup.record.bag_io.BagWriter` over a file that runs out of room after a
given number of bytes (a short write, then ENOSPC, as a full disk does), at every size from
nothing to the whole bag; the node life cycle (``run_node``) in a child process whose report
and stderr hit ENOSPC (``/dev/full``).

With a graph, on a small tmpfs the test mounts (root only; skipped with the reason where
mounting is refused): a lockstep run whose bag fills the disk, one bag file and split; a run
whose disk another writer fills mid-mission (every node's report and the logs fail); a run
that starts on a full disk. Each run is a few simulated seconds.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
import re
import subprocess
import sys
import textwrap
import threading
import time

from conftest import mission_started, REPO, run, run_fleet_cmd, start_fleet, wait_for
import pytest
from rosbags.highlevel import AnyReader
from uuv_bringup.record import bag_io, writer
from uuv_msgs_py import cdr

ENOSPC_TEXT = os.strerror(errno.ENOSPC)
ODOM = '/uuv_1/odom'


# ----------------------------------------------------------------------------- no ROS


class _Room:
    """Bytes left on a pretend disk, shared by every file opened on it."""

    def __init__(self, n: int) -> None:
        self.left = n


class _FullFile:
    """A real file that takes at most ``room.left`` more bytes, then raises ENOSPC."""

    def __init__(self, path: Path, room: _Room) -> None:
        self._f = open(path, 'xb', buffering=0)
        self._room = room
        self.name = str(path)

    def write(self, data) -> int:
        n = min(len(data), self._room.left)
        if n == 0:
            raise OSError(errno.ENOSPC, ENOSPC_TEXT)
        self._room.left -= n
        return self._f.write(bytes(data[:n]))

    def truncate(self, size: int) -> int:
        self._room.left += max(0, os.fstat(self._f.fileno()).st_size - size)
        return self._f.truncate(size)

    def close(self) -> None:
        self._f.close()


def _opener(room: _Room):
    return lambda path: _FullFile(path, room)


def _fill(folder: Path, room: int | None, split: dict, n: int = 500):
    """
    Write ``n`` odometry samples (flushing every 37, as the recorder's period would).

    Returns (writer or None if it could not start, the BagWriteError or None, the bag times
    of the messages the writer took, the bag time of the last one it was given).
    """
    w, given, t_ns = None, [], None
    try:
        w = bag_io.BagWriter(folder, chunk_size=4096,
                             opener=None if room is None else _opener(_Room(room)), **split)
        odom = w.add_connection(ODOM, 'nav_msgs/msg/Odometry')
        pre = cdr.odometry_cdr_prefix(1)
        for k in range(n):
            t_ns = k * 10_000_000
            w.write(odom, t_ns, cdr.odometry_cdr(pre, k * 0.01, [float(k), 0.0, 0.0], [0.0] * 3))
            given.append(t_ns)
            if k % 37 == 36:
                w.flush()
        w.close()
    except bag_io.BagWriteError as err:
        return w, err, given, t_ns
    return w, None, given, t_ns


def _ends_at_a_record(blob: bytes) -> bool:
    """Return True if an MCAP file is whole records (after its magic, before a closing one)."""
    if len(blob) > 16 and blob.endswith(bag_io.MCAP_MAGIC):
        blob = blob[:-len(bag_io.MCAP_MAGIC)]
    pos = len(bag_io.MCAP_MAGIC)
    while pos < len(blob):
        if pos + 9 > len(blob):
            return False
        pos += 9 + int.from_bytes(blob[pos + 1:pos + 9], 'little')
    return pos == len(blob)


SPLITS = [{}, {'max_duration_ns': 1_000_000_000}]


@pytest.fixture(scope='module', params=SPLITS, ids=['one_file', 'split'])
def full_size(request, tmp_path_factory):
    """Return the split option and the size on disk of the whole bag (no full disk)."""
    folder = tmp_path_factory.mktemp('whole') / 'bag'
    _w, err, _, _ = _fill(folder, None, request.param)
    assert err is None
    return request.param, sum(p.stat().st_size for p in folder.glob('*.mcap'))


def test_writer_on_a_full_disk_keeps_exactly_what_it_reports(full_size, tmp_path):
    """
    At every disk size, what the writer reports kept is what is on disk, readable and repaired.

    The error says when (the latest bag time handed over) and how far the bag is kept; the
    files end at a complete record (the cut one is removed), there is no metadata.yaml, and
    nothing more is written after the failure.
    """
    split, whole = full_size
    failures = 0
    for room in sorted({0, 8, 40, 100, *range(200, whole + 2000, max(1, whole // 60))}):
        folder = tmp_path / f'bag_{room}'
        w, err, given, last = _fill(folder, room, split)
        if err is None:  # room enough (the close needs a little more than the data)
            assert room >= whole and (folder / 'metadata.yaml').is_file()
            continue
        failures += 1
        assert err.disk_full and err.strerror == ENOSPC_TEXT and '\n' not in str(err)
        assert err.failed_ns in ({given[-1], last} if given else {None, last})
        assert not (folder / 'metadata.yaml').exists() and not list(folder.glob('*.tmp'))
        for p in folder.glob('*.mcap'):  # whole records only: the cut one is gone
            assert _ends_at_a_record(p.read_bytes()), (room, p.name)
        if w is not None:
            assert w.failure is err
            with pytest.raises(bag_io.BagWriteError):  # nothing more is written
                w.write(1, 10**12, b'\0' * 8)
            w.close()  # a no-op now
            assert not (folder / 'metadata.yaml').exists()
        if err.kept_ns is None:
            assert err.kept_messages == 0 and 'nothing of the bag kept' in str(err)
            assert not list(folder.glob('*.mcap'))  # a file without a chunk is removed
            continue
        assert f'bag kept up to t = {err.kept_ns * 1e-9:.3f} s ({err.kept_messages} ' in str(err)
        raw = bag_io.read_bag(folder)
        times = raw.times[ODOM]
        assert len(times) == err.kept_messages and times[-1] == err.kept_ns, room
        # A prefix of what was offered (the message whose write failed may be in it, when its
        # chunk reached the disk and the index after it did not): nothing missing before.
        offered = given + ([last] if last is not None and given[-1:] != [last] else [])
        assert times == offered[:len(times)]
        if err.path.exists() and not err.closing:  # a file without its footer: partial
            assert raw.partial_reasons, room
    assert failures > 20


def test_failure_while_closing_keeps_every_message(tmp_path):
    """Room for the data, not for the summary or metadata.yaml: every message is kept."""
    whole = tmp_path / 'whole'
    _fill(whole, None, {})
    size = (whole / 'whole.mcap').stat().st_size
    folder = tmp_path / 'bag'
    w, err, given, _ = _fill(folder, size - 200, {})
    assert err is not None and err.closing and '(closing the bag)' in str(err)
    assert err.kept_messages == len(given) == 500 and err.kept_ns == given[-1]
    assert bag_io.read_bag(folder).times[ODOM] == given


def test_repair_of_a_full_disk_bag_and_onto_a_full_disk(tmp_path, monkeypatch, capsys):
    """repair_bag.py rewrites the kept part complete; onto a full disk: exit 5, one line."""
    from uuv_bringup.tools import repair_bag
    from uuv_node_runtime.status import ExitCode

    folder = tmp_path / 'bag'
    _w, err, given, _ = _fill(folder, 20_000, SPLITS[1])
    assert err is not None and err.kept_messages > 50
    assert repair_bag.main([str(folder), '--out', str(tmp_path / 'fixed')]) == 0
    with AnyReader([tmp_path / 'fixed']) as r:
        assert [t for _, t, _ in r.messages()] == given[:err.kept_messages]
    assert repair_bag.DISK_FULL == ExitCode.DISK_FULL == 5
    capsys.readouterr()
    room = _Room(3000)
    monkeypatch.setattr(writer, '_open_new', lambda path: _FullFile(path, room))
    assert repair_bag.main([str(folder), '--out', str(tmp_path / 'again')]) == 5
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('repair_bag: cannot write ')
    assert ENOSPC_TEXT in lines[0] and '--out on a disk with free space' in lines[0]
    assert not (tmp_path / 'again').exists()


_NODE = textwrap.dedent("""
    import errno, os, sys
    from rclpy.node import Node
    from uuv_node_runtime.lifecycle import run_node

    class Report(Node):
        def __init__(self, path):
            super().__init__('n' + str(len(path)))
            self.report_path = path

    def finish(r, code):
        if r.report_path.endswith('a.json'):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        open(sys.argv[1], 'w').write('second finish ran')

    def work(nodes, ex):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), '/x/bag.mcap')

    run_node(lambda: [Report('/x/a.json'), Report('/x/bb.json')], 'fake', (), finish,
             run=lambda nodes, ex: work(nodes, ex))
""")


def _fake_node(tmp_path, stderr, env):
    marker = tmp_path / 'marker'
    script = tmp_path / 'node.py'
    script.write_text(_NODE)
    proc = subprocess.run([sys.executable, str(script), str(marker)], stderr=stderr,
                          stdout=subprocess.PIPE, text=True, timeout=60, env=env)
    return proc, marker


def test_run_node_survives_a_full_disk_under_its_reports_and_stderr(tmp_path, ros_env):
    """
    A full disk in the work and in the report: exit 5, one line each, no traceback.

    Every node's finish runs although the first one's fails; with stderr on a full device
    (/dev/full) the process still ends with status 5.
    """
    proc, marker = _fake_node(tmp_path, subprocess.PIPE, ros_env)
    assert proc.returncode == 5, proc.stderr
    assert 'Traceback' not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [
        f'fake: disk full: cannot write its report /x/a.json ({ENOSPC_TEXT})',
        f'fake: disk full: cannot write /x/bag.mcap ({ENOSPC_TEXT})',
    ]
    assert marker.read_text() == 'second finish ran'
    marker.unlink()
    with open('/dev/full', 'w') as full:
        proc, marker = _fake_node(tmp_path, full, ros_env)
    assert proc.returncode == 5 and marker.is_file()


# ----------------------------------------------------------------------------- on a tmpfs


@pytest.fixture
def small_disk(tmp_path):
    """Return mount(size): a tmpfs of ``size`` mounted on a fresh folder; unmounted after."""
    mounted = []

    def mount(size: str) -> Path:
        if os.geteuid() != 0:
            pytest.skip('mounting a tmpfs needs root')
        where = tmp_path / f'disk{len(mounted)}'
        where.mkdir()
        proc = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size},mode=0755',
                               'tmpfs', str(where)], capture_output=True, text=True)
        if proc.returncode != 0:
            pytest.skip(f'cannot mount a tmpfs here: {proc.stderr.strip() or proc.returncode}')
        mounted.append(where)
        return where

    try:
        yield mount
    finally:
        for where in mounted:
            if subprocess.run(['umount', str(where)], capture_output=True).returncode != 0:
                subprocess.run(['umount', '-l', str(where)], capture_output=True)


RECORDER_LINE = re.compile(
    r'^run_fleet: recorder: disk full at t = (\d+\.\d+) s(?: \(closing the bag\))?, '
    r'bag kept up to t = (\d+\.\d+) s \((\d+) messages\); '
    r'repair it: python scripts/repair_bag\.py (\S+) --out NEW')


def _no_traceback(proc, out: Path) -> None:
    assert 'Traceback' not in proc.stderr and 'Traceback' not in proc.stdout, proc.stderr
    for log in out.glob('logs/*.log'):
        assert 'Traceback' not in log.read_text(errors='replace'), log


@pytest.mark.parametrize('split', [[], ['--max-bag-duration', '1']], ids=['one_file', 'split'])
def test_bag_fills_a_small_disk(split, small_disk, tmp_path, ros_env):
    """
    128 KiB: the bag (about 35 KB per simulated second) fills it within about 4 s of a 10 s run.

    In real time: the recorder closes a chunk every 0.5 s of wall (flush_every_s), so a chunk
    holds 0.5 s of the mission whatever the machine's speed. In lockstep at RTF 10-20 one
    chunk held 5-10 s, more than the disk, and the bag kept nothing past t = 0 (session 10).

    Exit 5; the last line says when, how far the bag is kept, and how to repair it; no
    traceback; the bag on disk reads as partial with exactly the messages reported, up to
    the reported time and without a gap, and repair_bag.py makes it complete.
    """
    disk = small_disk('128k')
    out = disk / 'run'
    proc = run(run_fleet_cmd('--real-time', '--duration', '10', '--quiet', '--out', str(out),
                             *split), ros_env, timeout=120)
    assert proc.returncode == 5, proc.stdout + proc.stderr
    _no_traceback(proc, out)
    lines = proc.stderr.strip().splitlines()
    assert all(ln.startswith('run_fleet: ') for ln in lines), lines
    m = RECORDER_LINE.match(lines[-1])
    assert m, lines[-1]
    t_fail, t_kept, kept = float(m[1]), float(m[2]), int(m[3])
    assert m[4] == str(out) and 0 < t_kept <= t_fail < 9.0
    assert not (out / 'metadata.yaml').exists()
    if split:
        assert len(list(out.glob('*.mcap'))) >= 2
    raw = bag_io.read_bag(out)
    # One file: it has no footer. Split: the file the disk filled in may have been removed
    # (no chunk of it reached the disk), and the others are complete files.
    assert raw.partial_reasons or split
    assert sum(len(v) for v in raw.data.values()) == kept
    odom = raw.times[ODOM]
    assert odom == [k * 10_000_000 for k in range(len(odom))]  # every sample, no gap
    assert abs(max(max(v) for v in raw.times.values()) * 1e-9 - t_kept) < 5e-4
    fixed = tmp_path / 'fixed'
    rep = run([sys.executable, str(REPO / 'scripts' / 'repair_bag.py'), str(out),
               '--out', str(fixed)], ros_env, timeout=120)
    assert rep.returncode == 0, rep.stderr
    with AnyReader([fixed]) as r:
        stamps = [t for c, t, _ in r.messages() if c.topic == ODOM]
        total = sum(1 for _ in r.messages())
    assert stamps == odom and total == kept
    assert abs(stamps[-1] * 1e-9 - t_kept) < 0.011  # within one sample of the reported time


def test_disk_filled_by_another_writer_names_every_node(small_disk, tmp_path, ros_env):
    """
    Another writer fills the disk once the mission runs; nothing frees space after.

    The recorder stops the bag, every node that cannot write its report is named on a line
    of its own, the logs that lost lines on one; exit 5; no traceback anywhere.
    """
    disk = small_disk('1m')
    out = disk / 'run'
    proc = start_fleet(['--duration', '30', '--quiet'], ros_env, out)
    stop = threading.Event()
    filled = threading.Event()

    def fill() -> None:
        # Until the run ends, take every page that comes free (the recorder cutting back a
        # record it could only half write may free one), so nothing more fits after.
        with open(disk / 'ballast', 'wb', buffering=0) as f:
            while not stop.is_set():
                try:
                    f.write(b'\0' * 4096)
                except OSError as err:
                    assert err.errno == errno.ENOSPC
                    filled.set()
                    time.sleep(0.002)

    filler = threading.Thread(target=fill, daemon=True)
    try:
        wait_for(lambda: mission_started(out), 120, 'the mission to start', proc)
        bag = out / 'run.mcap'  # a first chunk on disk: the bag keeps something
        wait_for(lambda: bag.is_file() and bag.stat().st_size > 4096, 60, 'a first chunk')
        filler.start()
        assert filled.wait(30)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        stop.set()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        if filler.is_alive():
            filler.join(5)
    done = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    assert done.returncode == 5, stdout + stderr
    _no_traceback(done, out)
    lines = stderr.strip().splitlines()
    assert RECORDER_LINE.match(lines[-1]), lines
    for node in ('/plant', '/reference', '/controllers'):  # the default at 3: composed
        mine = [ln for ln in lines if ln.startswith(f'run_fleet: {node}: ')]
        assert len(mine) == 1 and 'disk full: cannot write its report' in mine[0], lines
        assert ENOSPC_TEXT in mine[0]
    assert any(ln.startswith('run_fleet: logs: ') and 'not written' in ln for ln in lines)
    assert float(RECORDER_LINE.match(lines[-1])[1]) < 29  # stopped, not run to the end


def test_a_full_disk_before_the_start_starts_nothing(small_disk, ros_env):
    """The launcher cannot write the scenario: one line, exit 5, nothing left in the folder."""
    disk = small_disk('16k')
    (disk / 'ballast').write_bytes(b'\0' * (12 << 10))
    out = disk / 'run'
    proc = run(run_fleet_cmd('--duration', '2', '--out', str(out)), ros_env, timeout=60)
    assert proc.returncode == 5, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('run_fleet: disk full: cannot write ')
    assert 'nothing started' in lines[0] and 'Traceback' not in proc.stderr
    assert sorted(p.name for p in disk.iterdir()) == ['ballast']
