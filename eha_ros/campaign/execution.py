"""Running a campaign on Dask: a chunk of samples is one task, its rows stored as it ends.

By default a ``distributed.LocalCluster`` of one single-threaded worker process per
core is started for the campaign and stopped after it; with ``scheduler`` the campaign
runs on an existing cluster (``dask scheduler`` and ``dask worker`` processes, which
must be able to import eha_ros). The driver keeps a bounded number of chunks in flight
and writes each chunk's rows to the store as it completes, so its memory stays flat
whatever the number of samples, and an interrupted campaign keeps every finished chunk.
A worker lost with a chunk is Dask's to retry elsewhere.
"""

from dataclasses import dataclass
import logging
import os
import queue
import signal
import threading
import time
from typing import Callable, Optional

from .campaign_file import Campaign
from .run_kinds import RUN_KINDS
from .store import ResultStore

__all__ = ['CampaignRun', 'ChunkError', 'execute_chunk', 'POLL_S', 'Progress', 'run_campaign',
           'SchedulerError']

# The longest the driver waits for a chunk before it asks ``stop()`` again [s].
POLL_S = 0.2
# How long the driver tries to reach a scheduler given [s] (one answers within ms).
CONNECT_TIMEOUT_S = 5.0
# How long ``--workers`` waits for a scheduler's workers to join [s].
WORKERS_TIMEOUT_S = 60.0


class SchedulerError(RuntimeError):
    """The Dask scheduler given cannot be reached; the message says which and why."""


class ChunkError(RuntimeError):
    """A chunk that Dask could not run (its workers lost too often, an import failing)."""


@dataclass
class Progress:
    """Where a campaign is: samples done (of this run and before), the rate, the rest."""

    done: int
    total: int
    done_before: int
    elapsed_s: float

    @property
    def rate(self) -> float:
        """Samples per second of this run (0 before the first chunk)."""
        ran = self.done - self.done_before
        return ran / self.elapsed_s if self.elapsed_s > 0 and ran else 0.0

    @property
    def remaining_s(self) -> Optional[float]:
        """The estimated seconds left at this run's rate (None before the first chunk)."""
        return (self.total - self.done) / self.rate if self.rate else None


@dataclass
class CampaignRun:
    """What one run of a campaign did: samples run now and before, errors, time, where."""

    ran: int
    done_before: int
    errors: int
    elapsed_s: float
    workers: int
    address: str

    @property
    def rate(self) -> float:
        """Samples per second of this run."""
        return self.ran / self.elapsed_s if self.elapsed_s > 0 else 0.0


def execute_chunk(campaign: Campaign, start: int, end: int) -> list:
    """Run samples ``start`` to ``end`` (excluded) of ``campaign``: the Dask task."""
    return RUN_KINDS[campaign.run].run_chunk(campaign, start, end)


def _key(campaign: Campaign, start: int) -> str:
    """Return the task key of a chunk: the campaign's fingerprint and its first sample."""
    return f'eha-campaign-{campaign.fingerprint}-{start}'


def _dashboard_available() -> bool:
    try:
        import bokeh  # noqa: F401  (distributed serves its dashboard with bokeh)
    except ImportError:
        return False
    return True


class _Cluster:
    """A Dask client: on a LocalCluster started here, or on the scheduler given."""

    def __init__(self, workers: Optional[int], scheduler: Optional[str]) -> None:
        from distributed import Client, LocalCluster
        self.cluster = None
        dashboard = _dashboard_available()
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as error:
                raise SchedulerError(f'--scheduler {scheduler}: cannot connect: '
                                     f'{" ".join(str(error).split())}') from None
            if workers:
                try:
                    self.client.wait_for_workers(workers, timeout=WORKERS_TIMEOUT_S)
                except TimeoutError:
                    count = len(self.client.scheduler_info(n_workers=-1)['workers'])
                    self.client.close()
                    raise SchedulerError(f'--scheduler {scheduler}: {count} workers after '
                                         f'{WORKERS_TIMEOUT_S:g} s, not the {workers} of '
                                         '--workers') from None
        else:
            # The worker processes start with SIGINT ignored (a disposition a new process
            # inherits, where Python then installs no KeyboardInterrupt): a Ctrl-C on the
            # terminal reaches the whole process group, and only the driver is to act on
            # it, stopping the workers itself.
            main = threading.current_thread() is threading.main_thread()
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
            try:
                self.cluster = LocalCluster(
                    n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                    processes=True, dashboard_address=':0' if dashboard else None,
                    silence_logs=logging.ERROR)
            finally:
                if main:
                    signal.signal(signal.SIGINT, previous)
            self.client = Client(self.cluster, set_as_default=False)
        self.dashboard = self.client.dashboard_link if dashboard else None

    def worker_count(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1)['workers'])

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def run_campaign(campaign: Campaign, out: str, workers: Optional[int] = None,
                 scheduler: Optional[str] = None, resume: bool = False,
                 progress: Optional[Callable[[Progress], None]] = None,
                 started: Optional[Callable[[str, int, Optional[str]], None]] = None,
                 stop: Callable[[], bool] = lambda: False) -> CampaignRun:
    """Run the chunks of ``campaign`` that ``out`` does not hold yet; return what ran.

    ``progress(Progress)`` is called after each chunk is stored; ``started(address,
    workers, dashboard link or None)`` once the cluster is up. ``stop()`` is asked
    between chunks and at least every ``POLL_S`` while waiting: once it is True the
    chunks under way are cancelled (the stored ones stay) and ``KeyboardInterrupt`` is
    raised.

    :raises StoreError: ``out`` cannot take these results (``ResultStore``).
    :raises SchedulerError: ``scheduler`` cannot be reached.
    :raises ChunkError: Dask could not run a chunk (the stored ones stay).
    """
    kind = RUN_KINDS[campaign.run]
    store = ResultStore(out, campaign, kind.metrics(campaign), resume)
    todo = [chunk for chunk in campaign.chunks() if chunk[0] not in store.done]
    before = campaign.total - sum(end - start for start, end in todo)
    if not todo:  # a finished campaign resumed: no cluster to start
        return CampaignRun(0, before, 0, 0.0, 0, '')
    cluster = _Cluster(workers, scheduler)
    finished: 'queue.Queue' = queue.Queue()
    running = set()
    try:
        count = cluster.worker_count()
        if started is not None:
            started(cluster.client.scheduler.address, count, cluster.dashboard)
        began = time.perf_counter()
        pending = iter(todo)

        def submit():
            chunk = next(pending, None)
            if chunk is not None:
                future = cluster.client.submit(execute_chunk, campaign, *chunk, pure=False,
                                               key=_key(campaign, chunk[0]))
                running.add(future)
                future.add_done_callback(finished.put)

        for _ in range(max(2, 2 * count)):
            submit()
        done, errors = before, 0
        while running:
            if stop():
                raise KeyboardInterrupt
            try:
                future = finished.get(timeout=POLL_S)
            except queue.Empty:
                continue
            running.discard(future)
            if future.status != 'finished':
                error = future.exception()
                raise ChunkError(f'a chunk failed on the cluster ({future.key}): '
                                 f'{type(error).__name__}: {error}')
            rows = future.result()
            future.release()
            store.write_chunk(rows[0]['sample'], rows)
            done += len(rows)
            errors += sum(row['status'] != 'ok' for row in rows)
            submit()
            if progress is not None:
                progress(Progress(done, campaign.total, before, time.perf_counter() - began))
        elapsed = time.perf_counter() - began
        return CampaignRun(done - before, before, errors, elapsed, count,
                           cluster.client.scheduler.address)
    finally:
        if running:
            cluster.client.cancel(list(running))
        cluster.close()
