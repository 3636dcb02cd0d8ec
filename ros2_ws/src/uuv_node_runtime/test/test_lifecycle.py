"""The node runtime's reading of errors raised while a signal stops a node."""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import rclpy
from uuv_node_runtime.lifecycle import stopped_by_shutdown
bare = RuntimeError("Unable to convert call argument '0'")
rclpy.init()
running = stopped_by_shutdown(bare)
rclpy.shutdown()
print(running, stopped_by_shutdown(bare), stopped_by_shutdown(ValueError('bad value')))
"""


def test_a_bare_runtime_error_is_the_signal_only_once_the_context_is_shut_down():
    # In a process of its own: rclpy's default context is the process's.
    out = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['False', 'True', 'False']
