"""The child processes a program starts (the nodes of eha_demo and eha_flight): stopping one."""

import signal
import subprocess

__all__ = ['stop_child']


def stop_child(process: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """Stop ``process`` with SIGINT (SIGKILL after ``timeout_s``); return its exit status."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()
