"""dds_shm: a segment whose lock nobody holds is removed; a held one, and other files, stay."""

import fcntl
import subprocess
import sys

from uuv_node_runtime.dds_shm import remove_zombie_segments


def _segment(folder, name):
    (folder / name).write_bytes(b'\0' * 64)
    (folder / f'{name}_el').write_bytes(b'')
    return folder / name


def test_only_the_segments_nobody_holds_are_removed(tmp_path):
    dead = _segment(tmp_path, 'fastrtps_0123456789abcdef')
    live = _segment(tmp_path, 'fastrtps_fedcba9876543210')
    port = tmp_path / 'fastrtps_port7411'
    port.write_bytes(b'')
    other = _segment(tmp_path, 'mine_0123456789abcdef')
    with open(f'{live}_el', 'ab') as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert remove_zombie_segments(tmp_path) == 1
        assert remove_zombie_segments(tmp_path) == 0
    assert not dead.exists() and not (tmp_path / f'{dead.name}_el').exists()
    assert live.exists() and (tmp_path / f'{live.name}_el').exists()
    assert port.exists() and other.exists()


def test_a_lock_held_by_another_process_keeps_its_segment(tmp_path):
    live = _segment(tmp_path, 'fastrtps_00000000000000aa')
    holder = subprocess.Popen(
        [sys.executable, '-c', 'import fcntl, sys; f = open(sys.argv[1], "ab"); '
         'fcntl.flock(f, fcntl.LOCK_EX); print("held", flush=True); sys.stdin.read()',
         f'{live}_el'], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == 'held'
        assert remove_zombie_segments(tmp_path) == 0 and live.exists()
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    assert remove_zombie_segments(tmp_path) == 1 and not live.exists()


def test_a_missing_folder_removes_nothing(tmp_path):
    assert remove_zombie_segments(tmp_path / 'absent') == 0
