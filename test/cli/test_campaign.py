"""eha_campaign as a user runs it: run, interrupt, resume, report, and bad input."""

import os
import signal
import subprocess

from campaign_cases import (ACCEPTANCE, campaign_command, campaign_env, eha_campaign,
                            rows_of, SCENARIO, wait_for, write_campaign)
from eha_ros.campaign.store import read_results
import pytest

PNG = b'\x89PNG\r\n\x1a\n'


def _chunks(out):
    folder = os.path.join(out, 'chunks')
    return [n for n in os.listdir(folder) if n.endswith('.parquet')] \
        if os.path.isdir(folder) else []


def test_run_then_report_prints_the_summary_and_writes_the_plots(tmp_path):
    path = write_campaign(tmp_path, SCENARIO, samples=24, chunk_size=8)
    run = eha_campaign('run', path, '--workers', 1, '--out', 'out', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert 'ran 24 samples' in run.stdout and 'samples/s' in run.stdout
    assert '24/24 samples' in run.stderr  # the progress line
    report = eha_campaign('report', 'out', cwd=tmp_path)
    assert report.returncode == 0, report.stderr
    text = report.stdout
    table = read_results(str(tmp_path / 'out'))
    passed = sum(table.column('passed').to_pylist())
    assert f'pass rate: {passed}/24 = ' in text and '95 % CI' in text
    assert 'worst cases (smallest margin):\n  peak_error_rad:' in text
    # The supply factor decides the tracking error far more than the onset does.
    influence = text.split('most influential')[1]
    assert 'peak_error_rad: fault.supply_factor -' in influence
    for name in ('histograms.png', 'scatter.png', 'fault_map.png'):
        file = tmp_path / 'out' / 'plots' / name
        assert f'wrote {os.path.join("out", "plots", name)}' in text
        assert file.read_bytes()[:8] == PNG and file.stat().st_size > 10_000


def _start(tmp_path, path, *args):
    return subprocess.Popen(campaign_command('run', path, '--out', 'out', *args),
                            cwd=tmp_path, env=campaign_env(), start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_killed_then_interrupted_then_resumed_gives_the_uninterrupted_results(tmp_path):
    path = write_campaign(tmp_path, ACCEPTANCE, samples=10, chunk_size=1)
    out = str(tmp_path / 'out')
    # Killed outright (SIGKILL to it and its workers) once two samples are stored.
    process = _start(tmp_path, path, '--workers', 1)
    try:
        wait_for(lambda: len(_chunks(out)) >= 2 or process.poll() is not None, 120,
                 'two stored samples')
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
    killed = len(_chunks(out))
    assert 2 <= killed < 10
    # Resumed, then interrupted as a terminal's Ctrl-C does (SIGINT to the group).
    process = _start(tmp_path, path, '--workers', 1, '--resume')
    try:
        wait_for(lambda: len(_chunks(out)) >= killed + 2 or process.poll() is not None, 120,
                 'two more stored samples')
        os.killpg(process.pid, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    assert process.returncode == 2, stderr
    assert stderr.strip().splitlines()[-1].startswith('eha_campaign: error: interrupted')
    assert 'Traceback' not in stderr
    interrupted = len(_chunks(out))
    assert killed + 2 <= interrupted < 10
    # Resumed to the end: only the rest runs.
    run = eha_campaign('run', path, '--workers', 1, '--out', 'out', '--resume', cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert f'ran {10 - interrupted} samples' in run.stdout
    assert f'{interrupted} done before' in run.stdout
    # The same as one uninterrupted run (of another chunking and worker count).
    whole = eha_campaign('run', path, '--workers', 2, '--chunk-size', 5, '--out', 'whole',
                         cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    resumed = rows_of(read_results(out))
    assert [row['sample'] for row in resumed] == list(range(10))
    assert resumed == rows_of(read_results(str(tmp_path / 'whole')))


def test_resume_refuses_another_campaign_and_run_refuses_to_overwrite(tmp_path):
    path = write_campaign(tmp_path, SCENARIO, samples=4, chunk_size=2)
    assert eha_campaign('run', path, '--workers', 1, '--out', 'out',
                        cwd=tmp_path).returncode == 0
    again = eha_campaign('run', path, '--out', 'out', cwd=tmp_path)
    assert again.returncode == 2
    assert again.stderr.strip() == ('eha_campaign: error: out: holds results already; '
                                    '--resume finishes them, or choose another --out')
    other = eha_campaign('run', path, '--samples', 5, '--out', 'out', '--resume', cwd=tmp_path)
    assert other.returncode == 2 and 'another campaign' in other.stderr
    done = eha_campaign('run', path, '--workers', 1, '--out', 'out', '--resume', cwd=tmp_path)
    assert done.returncode == 0 and 'nothing to run: out holds every sample' in done.stdout


BAD = [
    ('vary:\n  static_frictoin_nm: {uniform: [1, 2]}\n',
     'vary.static_frictoin_nm: unknown name'),
    ('vary:\n  static_friction_nm: {uniform: [-0.5, 2]}\n',
     'parameter static_friction_nm: must be >= 0 (got -0.5)'),
    ('vary:\n  fault.supply_factor: {normal: [0.9, 0.1]}\n',
     'parameter fault.supply_factor: must be in [0, 1]'),
]


@pytest.mark.parametrize('vary, expected', BAD)
def test_bad_campaign_files_are_refused_before_any_work(tmp_path, vary, expected):
    text = ACCEPTANCE.format(samples=4, chunk_size=2).split('vary:')[0] + vary
    path = write_campaign(tmp_path, text)
    run = eha_campaign('run', path, '--out', 'out', cwd=tmp_path, timeout_s=60)
    assert run.returncode == 2
    assert run.stdout == ''
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_campaign: error: ')
    assert expected in lines[0]
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('args, expected', [
    (['run', 'campaign.yaml', '--samples', '0'], 'must be an integer >= 1 (got 0)'),
    (['run', 'nonesuch'], "campaign 'nonesuch': no such file"),
    (['run', 'campaign.yaml', '--workers', 'two'], "'two' is not an integer"),
    (['report', 'nowhere'], 'nowhere: not a campaign results directory'),
    (['jump'], 'invalid choice'),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, args, expected):
    write_campaign(tmp_path, SCENARIO, samples=2, chunk_size=2)
    run = eha_campaign(*args, cwd=tmp_path, timeout_s=60)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], run.stderr
    assert 'Traceback' not in run.stderr
