"""Samples per second of an acceptance campaign: 1 and 2 Dask workers, and without Dask.

And of the shipped flight campaign on 2 workers.

Usage: ``python bench/campaign.py [--quick] [--samples N] [--json]``

The campaign is the shipped ``aircraft_tolerances`` (the acceptance test of the seven
actuators of config/aircraft.yaml within their tolerances, chunks of 20 samples), its
sample count set for each part; all parts run in this one process, one after the other:

- **sequential loop**: the campaign's first chunks run one after the other in this
  process (``execute_chunk``, the very function a worker runs), no Dask: the baseline
  of the overhead Dask adds;
- **scalar loop**: the same first samples, each on its own one-actuator model
  (``ModelTarget``, as ``eha_characterize`` runs), one after the other: the baseline of
  what running a chunk as one fleet saves;
- **1 worker** and **2 workers**: ``run_campaign`` on a LocalCluster of that many worker
  processes, results streamed to a Parquet store in a temporary directory; the rate is
  counted from the cluster's start to the last chunk stored (the cluster's start-up
  on its own line); the 2-worker run is the long one (``--samples``, default 10 000:
  the campaign of the performance page), and the driver's resident memory is sampled
  after every chunk it stores (its growth from the first chunk to the last);
- **flight campaign, 2 workers**: ``run_campaign`` of the shipped ``flight_faults``
  (128 closed-loop offline flights of 12 s, JSBSim and the seven actuators, chunks of 8
  flown one after the other; with ``--quick`` its first onset only, 16 flights),
  counted from the cluster's start.

BLAS runs single-threaded here as Dask runs it in its workers (its nanny's
``OMP_NUM_THREADS=1`` and friends), so the loops and the workers do the same work.
``--quick`` runs a few chunks of each; ``--json`` also prints the figures as one JSON
object on the last line (``bench/figures.py``).
"""

import os

for _name in ('OMP_NUM_THREADS', 'MKL_NUM_THREADS', 'OPENBLAS_NUM_THREADS'):
    os.environ[_name] = '1'  # before numpy loads: as in a Dask worker

import argparse  # noqa: E402, I100 (after the threads are set)
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

from figures import emit, figure  # noqa: E402, I100 (bench/figures.py)

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
CAMPAIGN = 'aircraft_tolerances'
FLIGHT_CAMPAIGN = 'flight_faults'
QUICK_FLIGHT_ONSETS = 1
LOOP_SAMPLES, QUICK_LOOP_SAMPLES = 200, 40
ONE_WORKER_SAMPLES, QUICK_ONE_WORKER_SAMPLES = 400, 60
TWO_WORKER_SAMPLES, QUICK_TWO_WORKER_SAMPLES = 10_000, 120


def _campaign(total):
    """Return the campaign with about ``total`` samples (a multiple of its grid)."""
    from eha_ros.campaign.campaign_file import load_campaign
    probe = load_campaign(CAMPAIGN, samples=1)
    return load_campaign(CAMPAIGN, samples=max(1, math.ceil(total / probe.grid_points)))


def _first_samples(campaign, count):
    """Return the chunks ``(start, end)`` that hold the first ``count`` samples."""
    return [chunk for chunk in campaign.chunks() if chunk[0] < count]


def sequential_loop(count):
    """Run the first chunks of about ``count`` samples in this process; return (n, s)."""
    from eha_ros.campaign.execution import execute_chunk
    campaign = _campaign(count)
    chunks = _first_samples(campaign, count)
    execute_chunk(campaign, *chunks[0])  # loads the kernels: not counted
    began = time.perf_counter()
    done = sum(len(execute_chunk(campaign, start, end)) for start, end in chunks)
    return done, time.perf_counter() - began


def scalar_loop(count):
    """Run about ``count`` samples each on a one-actuator model; return (n, s)."""
    from eha_ros.campaign.run_kinds import ACTUATOR
    from eha_ros.campaign.sampling import samples
    from eha_ros.model.parameters import PARAMETER_INFO, ParameterError
    from eha_ros.sim.characterization import run_sequence
    from eha_ros.sim.characterization_target import ModelTarget
    campaign = _campaign(count)
    settings = campaign.settings
    began = time.perf_counter()
    done = 0
    for values in samples(campaign, 0, min(count, campaign.total)):
        actuator = values[ACTUATOR]
        base = settings.params[actuator]
        physical = {name: value * getattr(base, name) for name, value in values.items()
                    if name in PARAMETER_INFO}  # the shipped tolerances are relative
        try:
            target = ModelTarget(settings.model, base.replace(**physical), settings.dt)
            target.model.faults = settings.faults[actuator].replace(
                leakage_m3_per_s_pa=values['fault.leakage_m3_per_s_pa'])
        except ParameterError:
            continue
        run_sequence(target, settings.spec.sequence)
        done += 1
    return done, time.perf_counter() - began


def on_cluster(count, workers):
    """Run about ``count`` samples on a LocalCluster; return (n, s, start-up s, growth B)."""
    import psutil

    from eha_ros.campaign.execution import run_campaign
    campaign = _campaign(count)
    process = psutil.Process()
    memory = []
    began = time.perf_counter()
    up = []
    with tempfile.TemporaryDirectory() as directory:
        run = run_campaign(campaign, os.path.join(directory, 'out'), workers=workers,
                           started=lambda *_: up.append(time.perf_counter() - began),
                           progress=lambda _: memory.append(process.memory_info().rss))
    wall = time.perf_counter() - began
    growth = memory[-1] - memory[0] if memory else 0
    return run.ran, wall, up[0], growth


def flight_on_cluster(quick):
    """Run the flight campaign on a 2-worker LocalCluster; return (n, s)."""
    import yaml

    from eha_ros.campaign.campaign_file import campaign_path, load_campaign
    from eha_ros.campaign.execution import run_campaign
    with open(campaign_path(FLIGHT_CAMPAIGN), encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    if quick:
        data['grid']['fault.onset_s'] = data['grid']['fault.onset_s'][:QUICK_FLIGHT_ONSETS]
    with tempfile.TemporaryDirectory() as directory:
        path = os.path.join(directory, FLIGHT_CAMPAIGN + '.yaml')
        with open(path, 'w', encoding='utf-8') as stream:
            yaml.safe_dump(data, stream)
        began = time.perf_counter()
        run = run_campaign(load_campaign(path), os.path.join(directory, 'out'), workers=2)
    return run.ran, time.perf_counter() - began


def main():
    """Measure the four parts and print their rates (and the JSON figures)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='a few chunks of each part')
    parser.add_argument('--samples', type=int, default=None,
                        help='samples of the 2-worker run (default 10000; --quick 120)')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    options = parser.parse_args()
    quick = options.quick
    loop = QUICK_LOOP_SAMPLES if quick else LOOP_SAMPLES
    one = QUICK_ONE_WORKER_SAMPLES if quick else ONE_WORKER_SAMPLES
    two = options.samples or (QUICK_TWO_WORKER_SAMPLES if quick else TWO_WORKER_SAMPLES)
    n_seq, t_seq = sequential_loop(loop)
    print(f'sequential loop of chunks: {n_seq} samples in {t_seq:.1f} s = '
          f'{n_seq / t_seq:.2f} samples/s', flush=True)
    n_scalar, t_scalar = scalar_loop(max(7, loop // 4))
    print(f'scalar loop (one model per sample): {n_scalar} samples in {t_scalar:.1f} s = '
          f'{n_scalar / t_scalar:.2f} samples/s', flush=True)
    n_one, t_one, up_one, _ = on_cluster(one, 1)
    print(f'1 worker: {n_one} samples in {t_one:.1f} s = {n_one / t_one:.2f} samples/s '
          f'(cluster up after {up_one:.1f} s)', flush=True)
    n_two, t_two, up_two, growth = on_cluster(two, 2)
    print(f'2 workers: {n_two} samples in {t_two:.1f} s = {n_two / t_two:.2f} samples/s '
          f'(cluster up after {up_two:.1f} s); driver memory grew {growth / 1e6:.1f} MB '
          'from the first chunk stored to the last', flush=True)
    n_flight, t_flight = flight_on_cluster(quick)
    print(f'flight campaign, 2 workers: {n_flight} flights in {t_flight:.1f} s = '
          f'{n_flight / t_flight:.2f} samples/s', flush=True)
    if options.json:
        rate_seq, rate_scalar = n_seq / t_seq, n_scalar / t_scalar
        rate_one, rate_two = n_one / t_one, n_two / t_two
        emit('campaign', [
            figure('campaign', 'acceptance campaign, 2 workers: samples/s', rate_two,
                   'samples/s', baseline='1 worker', baseline_value=rate_one),
            figure('campaign', 'acceptance campaign, 1 worker: samples/s', rate_one,
                   'samples/s', baseline='sequential loop of the same chunks, no Dask',
                   baseline_value=rate_seq),
            figure('campaign', 'sequential loop of chunks (one fleet each): samples/s',
                   rate_seq, 'samples/s', baseline='one model per sample',
                   baseline_value=rate_scalar),
            figure('campaign', f'{n_two}-sample campaign on 2 workers: wall time', t_two,
                   's'),
            figure('campaign', 'LocalCluster start-up, 2 workers', up_two, 's'),
            figure('campaign', "driver's memory growth over the 2-worker run", growth / 1e6,
                   'MB'),
            figure('campaign', f'flight campaign ({n_flight} offline flights), 2 workers: '
                   'samples/s', n_flight / t_flight, 'samples/s'),
        ], [('campaign', 'The acceptance parts run the shipped aircraft_tolerances campaign, '
             'the flight part flight_faults; BLAS single-threaded as in a Dask worker; rates '
             'count the cluster start-up.')])


if __name__ == '__main__':
    main()
