"""bench/run_all.py writes the performance page: its structure, never its speeds."""

import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The cheapest script: one short synthetic run plotted twice, no ROS, no subprocesses.
CHEAPEST = 'plot_envelope'
COLUMNS = ('figure', 'ratio to its baseline', 'target', 'met?', 'value', 'baseline value')


# The run warms the checkout's kernels first (seconds when cached, a minute when not).
@pytest.mark.timeout(600)
def test_a_quick_run_of_one_script_writes_the_page(tmp_path):
    page_path = tmp_path / 'performance.md'
    done = subprocess.run(
        [sys.executable, os.path.join(ROOT, 'bench', 'run_all.py'), '--quick', '--only',
         CHEAPEST, '--out', str(page_path)], cwd=ROOT, capture_output=True, text=True,
        timeout=540)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    page = page_path.read_text()
    lines = page.splitlines()
    # One header line: the machine (CPU model, cores), the date in UTC, the commit.
    header = next(line for line in lines if line.startswith('Measured on '))
    assert re.search(r'Measured on .+, \d+ cores, \d{4}-\d\d-\d\d \d\d:\d\d UTC, commit '
                     r'[0-9a-f]{7,}(\+dirty)?', header), header
    assert '--quick' in header
    # It says which command wrote it, and how to read it.
    assert 'bench/run_all.py --quick --only plot_envelope' in page
    assert '## How to read these figures' in page
    # One table: the columns in order, ratios first; a row per figure with its baseline.
    table_header = next(i for i, line in enumerate(lines) if line.startswith('| figure |'))
    assert [c.strip() for c in lines[table_header].strip('|').split('|')] == list(COLUMNS)
    rows = []
    for line in lines[table_header + 2:]:
        if not line.startswith('|'):
            break
        rows.append([c.strip() for c in line.strip('|').split('|')])
    assert len(rows) >= 2
    assert all(len(row) == len(COLUMNS) for row in rows)
    with_baseline = [row for row in rows if row[5] != '-']
    assert with_baseline, rows
    for row in with_baseline:
        assert re.fullmatch(r'[0-9.e+-]+x', row[1]), row  # the ratio, computed
        assert '(' in row[5], row  # the baseline's value and what it is
    for row in rows:
        assert row[3] in ('yes', '**no**', '-', 'not judged'), row
        assert row[2] != '-' or row[3] == '-', row  # judged only against a target
    # The script that ran is listed; no history on the page.
    assert f'`bench/{CHEAPEST}.py`' in page
    assert not re.search(r'\bwas\b|\bprevious run\b', page)
