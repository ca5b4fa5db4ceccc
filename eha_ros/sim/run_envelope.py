"""The rows of a long run that a line plot of it needs, kept in bounded memory.

A run of hours at 1 kHz is millions of steps; its plot is about a thousand pixels wide.
:class:`RunEnvelope` takes a run a part at a time (``eha_replay --plot`` a window at a
time) and keeps, per bucket of consecutive steps, the bucket's first and last row and,
for each array, the rows of its smallest and largest value: the M4 aggregation of Jugel
et al. (VLDB 2014), whose line chart, drawn with a bucket per pixel column or narrower,
is the chart of every row (in a column, the lines through its rows cover the values
between its extremes, whatever rows lie between; the first and last rows join it to its
neighbours). The buckets start one step wide (a short run is kept whole); when there are
more than ``max_buckets`` of them their width doubles, pairs merging exactly (a pair's
extremes are among its halves' extremes).
"""

from typing import Dict

import numpy as np

from .figures import WIDTH_PX
from .simulation import SimulationResult

__all__ = ['RunEnvelope']

# Twice the plot's width in pixels: every bucket narrower than a pixel.
MAX_BUCKETS = 2 * WIDTH_PX


def _kept(steps, width, arrays):
    """Return the positions (increasing) of the M4 rows of buckets ``width`` steps wide.

    ``steps`` is increasing; ``arrays`` are the values per position.
    """
    buckets = steps // width
    starts = np.flatnonzero(np.diff(buckets, prepend=-1))
    ends = np.append(starts[1:], len(steps)) - 1
    kept = [starts, ends]
    counts = ends - starts + 1
    for values in arrays:
        for extreme in (np.minimum, np.maximum):
            at = values == np.repeat(extreme.reduceat(values, starts), counts)
            candidates = np.flatnonzero(at)
            # The first position of each bucket that holds its extreme (ties: the first).
            kept.append(candidates[np.diff(buckets[candidates], prepend=-1) != 0])
    return np.unique(np.concatenate(kept))


class RunEnvelope:
    """A run's M4 rows: bounded memory whatever its length (see the module docstring)."""

    def __init__(self, max_buckets: int = MAX_BUCKETS) -> None:
        """Start empty; keep at most ``max_buckets`` buckets (2 + 4 rows per array each)."""
        self.max_buckets = max_buckets
        self.width = 1  # steps per bucket
        self._steps = np.zeros(0, dtype=np.int64)
        self._arrays: Dict[str, np.ndarray] = {}
        self._last = None

    def add(self, result: SimulationResult, first_step: int) -> None:
        """Add ``result``, the run's steps ``first_step + 1`` on, after those added so far."""
        steps = first_step + np.arange(len(result.t), dtype=np.int64)
        if len(self._steps) and len(steps) and steps[0] <= self._steps[-1]:
            raise ValueError(f'step {steps[0] + 1} comes after step {self._steps[-1] + 1}')
        self._last = result
        if not len(steps):
            return
        while steps[-1] // self.width >= self.max_buckets:
            self.width *= 2
        self._steps = np.concatenate([self._steps, steps])
        arrays = {name: np.concatenate([self._arrays[name], values]) if self._arrays
                  else values for name, values in result.arrays().items()}
        kept = _kept(self._steps, self.width, [values for name, values in arrays.items()
                                               if name != 't'])
        self._steps = self._steps[kept]
        self._arrays = {name: values[kept] for name, values in arrays.items()}

    @property
    def rows(self) -> int:
        """Return the number of rows kept."""
        return len(self._steps)

    def result(self) -> SimulationResult:
        """Return the rows kept as a ``SimulationResult`` (run facts: the last part's)."""
        if self._last is None:
            raise ValueError('nothing was added')
        last = self._last
        return SimulationResult(model=last.model, dt=last.dt, substeps=last.substeps,
                                wall_time_s=last.wall_time_s, **self._arrays)
