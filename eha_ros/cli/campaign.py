"""``eha_campaign``: Monte Carlo tolerance and fault campaigns on Dask, and their report.

Usage::

    eha_campaign run FILE [--samples N] [--workers N] [--scheduler ADDR] [--out DIR]
                          [--chunk-size N] [--resume]
    eha_campaign report DIR [--plots DIR]

``run`` runs a campaign file (a path, or a name in config/campaigns) on a Dask
LocalCluster of ``--workers`` processes (default: one per core), or on the cluster of
the scheduler at ``--scheduler tcp://HOST:PORT``, and stores one row per sample in DIR
(default ``campaign_results/<campaign name>``) as each chunk finishes; ``--resume``
runs only the samples DIR does not hold yet. A sample that fails records its error and
the campaign goes on. ``report`` prints the summary of DIR and writes its plots (default
``DIR/plots``). Exit status 0 when the command did its work, 1 when the cluster could
not run a chunk or a file could not be written, 2 on bad input (one line
``eha_campaign: error: ...``) or when interrupted (finished chunks are kept).
"""

import math
import os
import sys
import time
from typing import Optional, Sequence

from .arguments import ArgumentParser, print_error, UsageError
from .stop_signals import StopRequest

__all__ = ['main']

PROG = 'eha_campaign'


def _count(text):
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f'{text!r} is not an integer') from None
    if value < 1:
        raise UsageError(f'must be an integer >= 1 (got {value})')
    return value


def _parser():
    parser = ArgumentParser(
        prog=PROG, description=__doc__.split('\n')[0],
        epilog='Exit status: 0 done; 1 a chunk the cluster could not run, a file not '
               'written; 2 a bad campaign file, option or results directory, an unreachable '
               'scheduler, or interrupted (the finished chunks are kept: --resume runs the '
               'rest). docs/campaigns.md has the file format.')
    commands = parser.add_subparsers(dest='command', metavar='{run,report}')
    commands.required = True
    run = commands.add_parser('run', help='run a campaign file')
    run.add_argument('file', metavar='FILE',
                     help='a campaign file, or the name of one in config/campaigns')
    run.add_argument('--samples', type=_count, metavar='N',
                     help='the number of samples (with a grid: per grid point); overrides '
                          "the file's")
    run.add_argument('--workers', type=_count, metavar='N',
                     help='worker processes of the LocalCluster (default: one per core); '
                          'with --scheduler, wait for that many')
    run.add_argument('--scheduler', metavar='ADDR',
                     help='run on the Dask cluster of this scheduler (tcp://HOST:PORT) '
                          'instead of a LocalCluster')
    run.add_argument('--out', metavar='DIR',
                     help='the results directory (default campaign_results/<campaign>)')
    run.add_argument('--chunk-size', type=_count, metavar='N',
                     help="samples per task, one fleet run (overrides the file's; "
                          'default 16)')
    run.add_argument('--resume', action='store_true',
                     help='run only the samples DIR does not hold yet')
    report = commands.add_parser('report', help="print a campaign's report, write its plots")
    report.add_argument('directory', metavar='DIR', help='a results directory')
    report.add_argument('--plots', metavar='DIR', help='where the plots go (default DIR/plots)')
    # Subparsers are ArgumentParser instances too: their errors are usage errors.
    return parser


class _ProgressLine:
    """Samples done, rate and time left, on stderr: one updated line on a terminal."""

    def __init__(self, stream):
        self.stream = stream
        self.terminal = stream.isatty()
        self.last = -math.inf

    def __call__(self, progress):
        now = time.monotonic()
        final = progress.done == progress.total
        if not self.terminal and not final and now - self.last < 5.0:
            return
        self.last = now
        left = progress.remaining_s
        share = progress.done / progress.total
        bar = '#' * int(round(30 * share))
        text = (f'[{bar:<30}] {progress.done}/{progress.total} samples, '
                f'{progress.rate:.2f} samples/s, '
                + ('-' if left is None else f'{left:.0f} s left'))
        if self.terminal:
            self.stream.write('\r' + text + ('\n' if final else ''))
        else:
            self.stream.write(text + '\n')
        self.stream.flush()


def _run(options):
    from ..campaign.campaign_file import load_campaign
    from ..campaign.execution import run_campaign
    campaign = load_campaign(options.file, options.samples)
    if options.chunk_size is not None:
        campaign.chunk_size = options.chunk_size
    out = options.out or os.path.join('campaign_results', campaign.name)
    print(f'{PROG}: {campaign.name} ({campaign.run}): {campaign.total} samples in '
          f'{len(campaign.chunks())} chunks of {campaign.chunk_size}, seed {campaign.seed}; '
          f'results in {out}', flush=True)

    def started(address, workers, dashboard):
        where = f'scheduler {address}' if options.scheduler else f'LocalCluster {address}'
        print(f'{PROG}: {where}, {workers} workers; dashboard '
              + (dashboard or 'off (install bokeh to have it)'), flush=True)

    result = run_campaign(campaign, out, options.workers, options.scheduler, options.resume,
                          _ProgressLine(sys.stderr), started, StopRequest())
    if not result.ran:
        print(f'{PROG}: nothing to run: {out} holds every sample')
        print(f'{PROG}: the report: {PROG} report {out}')
        return 0
    print(f'{PROG}: ran {result.ran} samples in {result.elapsed_s:.1f} s '
          f'({result.rate:.2f} samples/s on {result.workers} workers)'
          + (f', {result.done_before} done before' if result.done_before else '')
          + (f'; {result.errors} failed to run (their error is in the store)'
             if result.errors else ''))
    print(f'{PROG}: the report: {PROG} report {out}')
    return 0


def _report(options):
    from ..campaign.report import format_summary, load_report, write_plots
    report = load_report(options.directory)
    print(format_summary(report))
    for path in write_plots(report, options.plots or os.path.join(options.directory, 'plots')):
        print(f'wrote {path}')
    return 0


class _Failed(Exception):
    """A campaign that could not go on (exit status 1); the message says why."""


def _command(options):
    """Run the subcommand; its errors as ``UsageError`` (bad input) or ``_Failed``."""
    from ..campaign.campaign_file import CampaignError
    from ..campaign.execution import ChunkError, SchedulerError
    from ..campaign.store import StoreError
    try:
        return (_run if options.command == 'run' else _report)(options)
    except (CampaignError, SchedulerError, StoreError) as error:
        raise UsageError(str(error)) from None
    except (ChunkError, OSError) as error:
        raise _Failed(str(error)) from None


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console-script entry point: 0 done, 1 a chunk or file failed, 2 bad input or interrupted."""
    try:
        return _command(_parser().parse_args(argv))
    except _Failed as error:
        print_error(PROG, error)
        return 1
    except UsageError as error:
        print_error(PROG, error)
        return 2
    except KeyboardInterrupt:
        print_error(PROG, 'interrupted (the finished chunks are kept: --resume runs the rest)')
        return 2


if __name__ == '__main__':
    sys.exit(main())
