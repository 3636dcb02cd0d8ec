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


SECOND_SIGNAL = """
import os, signal
from uuv_node_runtime.lifecycle import ignore_further_signals
calls = {'n': 0}
real = signal.signal


def once_interrupted(sig, handler):
    calls['n'] += 1
    if calls['n'] == 1:  # a SIGINT that arrives while the node stops
        raise KeyboardInterrupt
    return real(sig, handler)


signal.signal = once_interrupted
ignore_further_signals()
signal.signal = real
os.kill(os.getpid(), signal.SIGINT)  # ignored from now on
print(calls['n'], signal.getsignal(signal.SIGINT) is signal.SIG_IGN)
"""


def test_a_second_signal_while_stopping_does_not_cut_the_stop_short():
    out = subprocess.run([sys.executable, '-c', SECOND_SIGNAL], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['3', 'True']
