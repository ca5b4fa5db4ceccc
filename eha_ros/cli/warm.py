"""Compile every numba kernel into its cache: ``python -m eha_ros.cli.warm``.

``make install`` ends with it, so that the first run after an install loads the kernels
instead of compiling them, and no real-time loop pays a compile. It runs a short offline
run recorded to MCAP and replays it, which calls every kernel of the model (compiled at
import), of the encoders (``recording.output_messages``) and of the readers and replay
(``recording``), and prints how long that took.
"""

import contextlib
import io
import os
import sys
import tempfile
import time

__all__ = ['kernels_compiled', 'main', 'warm']


def kernels_compiled() -> int:
    """Return how many kernels of the loaded eha_ros modules numba compiled (cache misses).

    A kernel loaded from numba's cache is not counted; one compiled because the cache
    had no entry for it (the first run after an install without ``make install``'s warm
    step, or an edited source) is.
    """
    from numba.core.registry import CPUDispatcher
    compiled = 0
    for name, module in list(sys.modules.items()):
        if name.startswith('eha_ros.') and module is not None:
            for value in vars(module).values():
                if isinstance(value, CPUDispatcher) and value._cache is not None:
                    compiled += sum(value.stats.cache_misses.values())
    return compiled


def warm() -> float:
    """Compile (or load) every kernel; return the seconds it took.

    :raises RuntimeError: if the short run or its replay fails (the message says which).
    """
    began = time.monotonic()
    from . import replay, sim
    with tempfile.TemporaryDirectory(prefix='eha_warm_') as directory:
        path = os.path.join(directory, 'warm.mcap')
        output = io.StringIO()
        with contextlib.redirect_stdout(output):
            for name, run in (('eha_sim', lambda: sim.main(
                    ['--duration', '0.05', '--load', 'sine:5,20', '--mcap', path])),
                    ('eha_replay', lambda: replay.main([path]))):
                status = run()
                if status:
                    raise RuntimeError(f'{name} exited {status}: {output.getvalue()}')
    return time.monotonic() - began


def main() -> int:
    """Warm the caches; print the time taken; return 0 (1 with the reason on failure)."""
    try:
        seconds = warm()
    except RuntimeError as error:
        print(f'eha_ros kernels: {error}', file=sys.stderr)
        return 1
    print(f"eha_ros kernels compiled or loaded into numba's cache in {seconds:.1f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
