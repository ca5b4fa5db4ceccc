"""Run every benchmark of bench/, one after the other, and write the performance page.

Usage: ``python bench/run_all.py [--quick] [--only NAME[,NAME]] [--out docs/performance.md]``
(``make bench`` runs it with ``--out docs/performance.md``).

Each script of ``SCRIPTS`` runs in a subprocess of its own, never two at once, with
``--json``: it prints its human output as usual and, as its last stdout line, its figures
as one JSON object (``bench/figures.py``); its output is shown here as it runs. The
scripts run with the checkout importable (``PYTHONPATH``; those that time the console
scripts run them as installed, without it) in one ROS domain claimed for the whole run
with the test suite's lock files (``test/domain_claims.py``), so that no test session
shares it (``recording_cost`` claims one of its own through them). Before them the
checkout's numba kernels are compiled or loaded into their cache (``eha_ros.cli.warm``),
so that no figure includes a compilation.

The page (``--out``) has one header line (the machine, the date in UTC, the commit), says
which command wrote it and how to read it, then one table per subject (``SUBJECTS``)
with every figure beside its target and its baseline measured in the same run, ratios
first, and the list of the scripts run. A script that reports nothing (it failed) is
named on the page with its exit status and its last line of error output.

``--quick`` passes each script its ``--quick`` (shorter durations, rougher figures: for
development and the test of this script); ``--only`` runs only the named scripts.
"""

import argparse
import collections
import datetime
import json
import os
import shlex
import subprocess
import sys
import tempfile
import threading
import time

from figures import SUBJECTS  # bench/figures.py

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, 'test'))
from domain_claims import claim_domain_id  # noqa: E402, I100 (test/domain_claims.py)

# (name, its subjects, its arguments, its arguments with --quick): run in this order.
SCRIPTS = (
    ('model_cost', ('model',), ['--plot', '{tmp}/model_cost.png'],
     ['--quick', '--plot', '{tmp}/model_cost.png']),
    ('sim_vs_script', ('model',), [], ['--quick']),
    ('node_timing', ('node timing',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('tick_parts', ('node timing',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('input_bounds', ('node timing',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('recording_cost', ('recording', 'replay/plot'), [], ['--quick']),
    ('codec_cost', ('recording',), [], ['--quick']),
    ('record_topics', ('recording',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('plot_envelope', ('replay/plot',), [], ['--quick']),
    ('startup', ('start-up',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('demo_fresh', ('demo',), [], ['--quick']),
    ('flight', ('model', 'node timing'), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('campaign', ('campaign',), [], ['--quick']),
    ('identification', ('prognostics',), [], ['--quick']),
    ('live_view', ('live view',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
    ('monitor', ('prognostics',), ['--domain-id', '{domain}'],
     ['--quick', '--domain-id', '{domain}']),
)
SCRIPT_NAMES = tuple(name for name, *_ in SCRIPTS)
SCRIPT_TIMEOUT_S = 3600.0
HOW_TO_READ = (
    'Every figure below comes from one run of the scripts of `bench/`, one after the '
    'other, on a shared and noisy machine with {cores} cores where other work runs at '
    'the same time: a value can move by half from one run to the next. What to compare '
    'is the ratio of a figure to its baseline, which the same script measured in the '
    'same run, under the same load (so the ratio comes first). A target that ends in '
    '`x` is on the ratio, any other on the value. A missed target is a miss: it is '
    'marked **no** and stays on the page as measured. A figure without a target is '
    'measured for what it tells; one without a baseline has nothing measured alike '
    'beside it.')


def machine():
    """Return the CPU model (``/proc/cpuinfo``) and the number of cores it lists."""
    model, cores = 'unknown CPU', 0
    try:
        with open('/proc/cpuinfo') as cpuinfo:
            for line in cpuinfo:
                key, _, value = line.partition(':')
                if key.strip() == 'model name' and model == 'unknown CPU':
                    model = value.strip()
                elif key.strip() == 'processor':
                    cores += 1
    except OSError:
        pass
    return model, cores or os.cpu_count()


def commit(out):
    """Return ``git rev-parse --short HEAD``, with ``+dirty`` if the tree has changes.

    Untracked files count as changes; the page being written (``out``) does not.
    """
    def git(*args):
        return subprocess.run(['git', '-C', ROOT, *args], capture_output=True, text=True,
                              check=True).stdout
    inside = os.path.relpath(out, ROOT)
    pathspec = ['.'] if inside.startswith(os.pardir) else ['.', f':(exclude){inside}']
    try:
        head = git('rev-parse', '--short', 'HEAD').strip()
        changes = git('status', '--porcelain', '--', *pathspec).strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown commit'
    return head + ('+dirty' if changes else '')


def script_env(domain_id):
    """Return the scripts' environment: the checkout importable, the claimed domain."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (ROOT, env.get('PYTHONPATH')) if p)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _echo(stream, sink, keep):
    """Copy ``stream`` line by line to ``sink``, keeping every line in ``keep``."""
    for line in stream:
        sink.write(line)
        sink.flush()
        keep.append(line.rstrip('\n'))


def run_script(argv, env):
    """Run one script; return (its report or None, exit status, wall time, error tail)."""
    began = time.monotonic()
    process = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    out, err = [], collections.deque(maxlen=20)
    threads = [threading.Thread(target=_echo, args=(process.stdout, sys.stdout, out)),
               threading.Thread(target=_echo, args=(process.stderr, sys.stderr, err))]
    for thread in threads:
        thread.start()
    try:
        status = process.wait(SCRIPT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        status = process.wait()
        err.append(f'killed after {SCRIPT_TIMEOUT_S:g} s')
    for thread in threads:
        thread.join()
    wall_s = time.monotonic() - began
    report = None
    for line in reversed(out):
        if line.startswith('{'):
            try:
                report = json.loads(line)
            except ValueError:
                continue
            break
    tail = next((line for line in reversed(err) if line.strip()), '')
    return report, status, wall_s, tail


def _number(value):
    """Show a number with about three significant digits."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int) and abs(value) < 10 ** 7:
        return str(value)
    size = abs(value)
    if size == 0:
        return '0'
    if size >= 1e5 or size < 1e-3:
        mantissa, exponent = f'{value:.2e}'.split('e')
        return f'{mantissa.rstrip("0").rstrip(".")}e{int(exponent)}'
    if size >= 100:
        return f'{value:.0f}'
    return f'{value:.3g}'


def _quantity(value, unit):
    if value is None:
        return 'not measured'
    shown = _number(value)
    if not unit:
        return shown
    return shown + unit if unit == 'x' else f'{shown} {unit}'


def _cell(text):
    return str(text).replace('|', '\\|').replace('\n', ' ')


def figure_row(item):
    """Return the table row of one figure."""
    ratio = '-' if item.get('ratio') is None else _number(item['ratio']) + 'x'
    met = {True: 'yes', False: '**no**', None: '-'}[item.get('met')]
    if item.get('target') and item.get('met') is None:
        met = 'not judged'
    value = item.get('text') or _quantity(item.get('value'), item.get('unit', ''))
    base = item.get('baseline')
    baseline = '-' if not base else (
        f'{_quantity(base.get("value"), base.get("unit", ""))} ({base["name"]})')
    cells = (item['figure'], ratio, item.get('target') or '-', met, value, baseline)
    return '| ' + ' | '.join(_cell(c) for c in cells) + ' |'


def write_page(path, header, written_by, cores, runs):
    """Write the page from ``runs``: [(name, subjects, command, report, status, wall, tail)]."""
    lines = [
        '# Performance', '', header, '', written_by, '', '## How to read these figures', '',
        HOW_TO_READ.format(cores=cores), '']
    for subject in SUBJECTS:
        rows, notes, failed = [], [], []
        for name, subjects, _, report, status, _, tail in runs:
            if report is None:
                if subject in subjects:
                    failed.append(f'**`bench/{name}.py` reported no figures** (exit {status})'
                                  + (f': {tail}' if tail else ''))
                continue
            rows += [figure_row(item) for item in report['figures']
                     if item['subject'] == subject]
            notes += [text for where, text in report.get('notes', []) if where == subject]
        if not (rows or notes or failed):
            continue
        lines += [f'## {subject[0].upper()}{subject[1:]}', '']
        if rows:
            lines += ['| figure | ratio to its baseline | target | met? | value | '
                      'baseline value |', '|---|---|---|---|---|---|', *rows, '']
        lines += [f'- {text}' for text in notes + failed]
        if notes or failed:
            lines.append('')
    lines += ['## The scripts run', '', '| script | command | wall time | exit |',
              '|---|---|---|---|']
    for name, _, command, report, status, wall_s, _ in runs:
        if status != 0 and report is not None:
            status = f'{status} (its figures reported)'
        lines.append(f'| `bench/{name}.py` | `{command}` | {wall_s:.0f} s | {status} |')
    lines.append('')
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, 'w') as page:
        page.write('\n'.join(lines))


def main(argv=None):
    """Run the scripts, write the page; return 0 (1 if a script reported nothing)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=os.path.join('docs', 'performance.md'),
                        help='the page to write (default docs/performance.md)')
    parser.add_argument('--quick', action='store_true',
                        help="each script's --quick: shorter durations, rougher figures")
    parser.add_argument('--only', action='append', default=[], metavar='NAME',
                        help=f'run only these scripts (repeatable or comma-separated): '
                        f'{", ".join(SCRIPT_NAMES)}')
    options = parser.parse_args(argv)
    only = [name.strip() for value in options.only for name in value.split(',')
            if name.strip()]
    unknown = sorted(set(only) - set(SCRIPT_NAMES))
    if unknown:
        parser.error(f'unknown script {", ".join(unknown)}; the scripts are '
                     f'{", ".join(SCRIPT_NAMES)}')
    out = os.path.abspath(options.out)
    model, cores = machine()
    began = datetime.datetime.now(datetime.timezone.utc)
    header = (f'Measured on {model}, {cores} cores, {began:%Y-%m-%d %H:%M} UTC, commit '
              f'{commit(out)}'
              + (' (a `--quick` run: shorter durations, rougher figures).' if options.quick
                 else '.'))
    if options.quick or only:
        arguments = ' '.join(shlex.quote(a) for a in (argv if argv is not None
                                                      else sys.argv[1:]))
        written_by = (f'Written by `bench/run_all.py {arguments}`, not by `make bench` '
                      '(which runs every script in full); generated, not edited by hand.')
    else:
        written_by = ('Written by `make bench` (`bench/run_all.py --out '
                      'docs/performance.md`); generated, not edited by hand.')
    domain_id, lock = claim_domain_id()
    env = script_env(domain_id)
    load_before = os.getloadavg()[0]
    runs = []
    with tempfile.TemporaryDirectory(prefix='eha_bench_') as tmp:
        print("== warming the checkout's model kernels (eha_ros.cli.warm)", flush=True)
        subprocess.run([sys.executable, '-m', 'eha_ros.cli.warm'], cwd=ROOT, env=env,
                       check=False)
        for name, subjects, full, quick in SCRIPTS:
            if only and name not in only:
                continue
            arguments = [a.format(tmp=tmp, domain=domain_id)
                         for a in (quick if options.quick else full)]
            command = ' '.join(['python', f'bench/{name}.py', *arguments, '--json'])
            print(f'\n== {command}', flush=True)
            report, status, wall_s, tail = run_script(
                [sys.executable, os.path.join(HERE, f'{name}.py'), *arguments, '--json'], env)
            command = command.replace(tmp, '$TMP')
            runs.append((name, subjects, command, report, status, wall_s, tail))
    lock.close()
    load_after = os.getloadavg()[0]
    total_s = sum(run[5] for run in runs)
    runs_note = (f'The scripts took {total_s / 60:.1f} min together; load average (1 min): '
                 f'{load_before:.2f} before them, {load_after:.2f} after.')
    write_page(out, header, written_by + ' ' + runs_note, cores, runs)
    print(f'\nwrote {options.out}: {len(runs)} scripts in {total_s:.0f} s')
    return 0 if all(run[3] is not None for run in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
