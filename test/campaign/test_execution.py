"""Campaigns on Dask: the same results whatever the workers, the chunking or the cluster."""

import json
import os
import signal
import subprocess
import sys

from campaign_cases import (ACCEPTANCE, campaign_env, eha_campaign, rows_of, SCENARIO,
                            wait_for, write_campaign)
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.execution import run_campaign
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.store import read_results
import pyarrow as pa
import pytest


def test_the_results_are_the_same_whatever_the_workers_and_the_chunking(tmp_path):
    path = write_campaign(tmp_path, ACCEPTANCE, samples=8, chunk_size=3)
    results, seen = [], []
    for workers, chunk_size in ((1, 3), (2, 2)):
        campaign = load_campaign(path)
        campaign.chunk_size = chunk_size
        out = str(tmp_path / f'out_{workers}_{chunk_size}')
        run = run_campaign(campaign, out, workers=workers, progress=seen.append)
        assert (run.ran, run.done_before, run.workers) == (8, 0, workers)
        assert len(os.listdir(os.path.join(out, 'chunks'))) == len(campaign.chunks())
        results.append(rows_of(read_results(out)))
    assert [row['sample'] for row in results[0]] == list(range(8))
    assert results[0] == results[1]
    assert any(row['status'] == 'ok' for row in results[0])
    assert seen[-1].done == seen[-1].total == 8


@pytest.fixture
def dask_cluster(tmp_path):
    """Start a ``dask scheduler`` and a ``dask worker`` process; yield the address."""
    dask = os.path.join(os.path.dirname(sys.executable), 'dask')
    scheduler_file = str(tmp_path / 'scheduler.json')
    env = campaign_env()
    started = []
    try:
        started.append(subprocess.Popen(
            [dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
             '--scheduler-file', scheduler_file], env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        wait_for(lambda: os.path.exists(scheduler_file), 60, 'the scheduler file')
        started.append(subprocess.Popen(
            [dask, 'worker', '--scheduler-file', scheduler_file, '--nworkers', '1',
             '--nthreads', '1', '--no-dashboard'], env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with open(scheduler_file, encoding='utf-8') as stream:
            yield json.load(stream)['address']
    finally:
        for process in reversed(started):
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()


def test_a_campaign_runs_on_a_dask_scheduler_and_worker_started_apart(tmp_path, dask_cluster):
    path = write_campaign(tmp_path, SCENARIO, samples=9, chunk_size=4)
    run = eha_campaign('run', path, '--scheduler', dask_cluster, '--workers', 1,
                       '--out', 'out', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert f'scheduler {dask_cluster}, 1 workers' in run.stdout
    assert 'ran 9 samples' in run.stdout
    campaign = load_campaign(path)
    expected = RUN_KINDS['scenario'].run_chunk(campaign, 0, 9)
    assert rows_of(read_results(str(tmp_path / 'out'))) == rows_of(
        pa.Table.from_pylist(expected))


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path):
    path = write_campaign(tmp_path, SCENARIO, samples=2, chunk_size=2)
    run = eha_campaign('run', path, '--scheduler', 'tcp://127.0.0.1:9', '--out', 'out',
                       cwd=tmp_path, timeout_s=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_campaign: error: --scheduler')
