"""What ``eha_replay --plot``'s envelope costs and changes: a long run plotted both ways.

A synthetic run (random walks, flags in runs) of ``--steps`` steps is plotted whole and
from its ``RunEnvelope`` (added in windows of 65 536 steps, as ``eha_replay`` adds them);
the figures are the rows kept, the times, and the share of pixels that differ. The
baseline of each is the plot of every row, made in the same run. No target is set.

    PYTHONPATH=. .venv/bin/python bench/plot_envelope.py [--steps 300000 | --quick] [--json]

``--quick`` plots a run of ``QUICK_STEPS`` steps; ``--json`` also prints the figures as
one JSON object on the last line (``bench/figures.py``).
"""

import argparse
import dataclasses
import os
import tempfile
import time

from eha_ros.model.outputs import OUTPUTS
from eha_ros.sim.figures import plot_run
from eha_ros.sim.run_envelope import RunEnvelope
from eha_ros.sim.simulation import SimulationResult
from figures import emit, figure  # bench/figures.py
import matplotlib.image
import numpy as np

WINDOW_STEPS = 1 << 16
QUICK_STEPS = 60_000


def _run(steps, rng):
    arrays = {'command': np.cumsum(rng.normal(size=steps)),
              'load_torque': np.repeat(rng.normal(size=steps // 50 + 1), 50)[:steps]}
    for row in OUTPUTS:
        arrays[row.name] = (np.repeat(rng.random(steps // 37 + 1) < 0.3, 37)[:steps]
                            if row.is_bool else np.cumsum(rng.normal(size=steps)))
    return SimulationResult(model='first_order', dt=1e-3, substeps=1, wall_time_s=1.0,
                            t=(np.arange(steps) + 1.0) * 1e-3, **arrays)


def _window(result, start, stop):
    return dataclasses.replace(result, **{name: values[start:stop]
                                          for name, values in result.arrays().items()})


def main():
    """Plot the run both ways; print the figures (and their JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--steps', type=int, default=300_000)
    parser.add_argument('--quick', action='store_true', help=f'{QUICK_STEPS} steps')
    parser.add_argument('--json', action='store_true',
                        help='also print the figures as JSON on the last line')
    args = parser.parse_args()
    steps = QUICK_STEPS if args.quick else args.steps
    whole = _run(steps, np.random.default_rng(5))
    began = time.perf_counter()
    envelope = RunEnvelope()
    for start in range(0, steps, WINDOW_STEPS):
        envelope.add(_window(whole, start, start + WINDOW_STEPS), start)
    kept_s = time.perf_counter() - began
    with tempfile.TemporaryDirectory() as directory:
        paths = [os.path.join(directory, name) for name in ('whole.png', 'envelope.png')]
        times = []
        for result, path in zip((whole, envelope.result()), paths):
            began = time.perf_counter()
            plot_run(result, path)
            times.append(time.perf_counter() - began)
        a, b = (matplotlib.image.imread(path) for path in paths)
    difference = np.abs(a - b).max(axis=2)
    differing = 100 * np.mean(difference > 0.1)
    print(f'{steps} steps: the envelope keeps {envelope.rows} rows '
          f'(buckets of {envelope.width} steps), built in {kept_s:.2f} s')
    print(f'plot of every row {times[0]:.2f} s, of the envelope {times[1]:.2f} s')
    print(f'pixels that differ by more than 10 % of full scale: '
          f'{differing:.2f} % of {difference.size}')
    if args.json:
        run = f'a {steps}-step run'
        emit('plot_envelope', [
            figure('replay/plot', f'plot of {run} from its envelope', times[1], 's',
                   baseline='the plot of every row', baseline_value=times[0]),
            figure('replay/plot', f'rows the envelope keeps of {run}', envelope.rows, 'rows',
                   baseline='the steps of the run', baseline_value=steps,
                   baseline_unit='steps'),
            figure('replay/plot', f'envelope of {run} built, in windows of {WINDOW_STEPS} '
                   'steps', kept_s, 's'),
            figure('replay/plot', 'pixels of the envelope plot that differ by more than '
                   '10 % of full scale from the plot of every row', differing, '%'),
        ])


if __name__ == '__main__':
    main()
