"""The end of a process (formation_common.executor): the bounded teardown."""

import subprocess
import sys
import time

HOLDS_THE_GIL = """
import ctypes
from formation_common.executor import exit_after
print(exit_after({seconds}, {status}), flush=True)
# libc's sleep called through PyDLL keeps the GIL, as a deadlock in rclpy does.
ctypes.PyDLL(None).sleep(60)
print('not reached', flush=True)
"""


def test_exit_after_ends_a_process_that_holds_the_gil_with_its_status():
    for seconds, status in ((1.0, 0), (0.5, 3)):
        started = time.monotonic()
        done = subprocess.run([sys.executable, '-c', HOLDS_THE_GIL.format(
            seconds=seconds, status=status)], capture_output=True, text=True, timeout=30)
        took = time.monotonic() - started
        assert done.stdout == 'True\n', done.stderr
        assert done.returncode == status
        print(f'\nexit_after({seconds}) ended a process holding the GIL after {took:.2f} s')
        assert took < 20.0
