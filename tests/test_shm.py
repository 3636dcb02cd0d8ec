"""
A run leaves no Fast DDS shared memory behind.

The nodes end with os._exit, which leaves each participant's /dev/shm segment (about 0.5 MB) in
place; the launcher removes the segments no live process holds when the run ends
(uuv_node_runtime.dds_shm): a segment planted with no owner is gone after a run. (Which of the
machine's segments were this run's cannot be told apart from a concurrent run's.)
"""

from __future__ import annotations

import secrets

from conftest import run, run_fleet_cmd
from uuv_node_runtime.dds_shm import SHM_DIR


def test_a_run_removes_the_segments_no_process_holds(tmp_path, ros_env):
    planted = SHM_DIR / f'fastrtps_{secrets.token_hex(8)}'
    planted.write_bytes(b'\0' * 4096)
    (SHM_DIR / f'{planted.name}_el').write_bytes(b'')
    try:
        proc = run(run_fleet_cmd('--duration', '0.5', '--quiet', '--out', str(tmp_path / 'r')),
                   ros_env)
        assert proc.returncode == 0, proc.stderr
        assert not planted.exists() and not (SHM_DIR / f'{planted.name}_el').exists()
    finally:
        for p in (planted, SHM_DIR / f'{planted.name}_el'):
            p.unlink(missing_ok=True)
