"""Run a writer script in a child process and SIGKILL it once it has written a given tick.

The script is run as ``python -c SCRIPT TARGET PROGRESS T0_NS``; it publishes the last
tick it wrote as an int64 in the 8-byte file PROGRESS, which the parent maps and polls.
"""

import mmap
import os
import signal
import struct
import subprocess
import sys
import time

__all__ = ['run_and_kill', 'writer_env']

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def writer_env():
    """Return this environment with the repository first on PYTHONPATH."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [REPO] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))


def run_and_kill(script, target, progress_path, t0_ns, kill_tick):
    """Run ``script`` until it has written ``kill_tick``, SIGKILL it.

    Return ``(the last tick it wrote, its exit status)``.
    """
    progress_path.write_bytes(struct.pack('<q', -1))
    child = subprocess.Popen(
        [sys.executable, '-c', script, str(target), str(progress_path), str(t0_ns)],
        env=writer_env())
    with open(progress_path, 'r+b') as f:
        progress = mmap.mmap(f.fileno(), 8)
    try:
        deadline = time.monotonic() + 60
        while struct.unpack('<q', progress[:8])[0] < kill_tick:
            assert child.poll() is None, 'the writer exited early'
            assert time.monotonic() < deadline, 'the writer is not progressing'
            time.sleep(0.001)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
        last_written = struct.unpack('<q', progress[:8])[0]
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        progress.close()
    return last_written, child.returncode
