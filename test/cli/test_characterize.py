"""eha_characterize as a user runs it: bounds of its options, bad spec files, Ctrl-C."""

import os
import subprocess
import sys

from interrupted_process import assert_interrupted, interrupt_when_working, PACKAGE_ROOT
import pytest


def characterize(*args, cwd):
    """Run ``eha_characterize ARGS``; return the completed process (text output)."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [PACKAGE_ROOT, env.get('PYTHONPATH')]))
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.characterize', *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('args, message', [
    # At or above the Nyquist frequency 1/(2*dt) a dwell is aliased: never measured.
    (['--frequencies', '0.5,1,3,1e9'],
     '--frequencies: 1e+09 Hz is not below the Nyquist frequency 500 Hz of dt 0.001 s'),
    (['--frequencies', '500'], '500 Hz is not below the Nyquist frequency 500 Hz'),
    (['--dt', '0.01', '--frequencies', '1,60'], 'Nyquist frequency 50 Hz of dt 0.01 s'),
    # A dwell longer than memory allows: refused before the arrays are allocated.
    (['--frequencies', '1e-9'], 'the limit is 1 GiB, 4194304 samples'),
    (['--frequencies', '0,1'], 'expected positive numbers'),
    (['--amplitudes', 'nan'], 'expected positive numbers'),
    (['--dt', '0'], "--dt: must be > 0 s (got '0')"),
    (['--dt', '0.2'], "--dt: must be <= 0.1 s (got '0.2')"),
    (['--dt', 'inf'], "--dt: 'inf' is not finite"),
    (['--timeout', '-1'], "--timeout: must be > 0 s (got '-1')"),
])
def test_an_option_out_of_its_bounds_is_one_line_naming_the_bound(tmp_path, args, message):
    run = characterize(*args, '--json', 'r.json', cwd=tmp_path)
    assert run.returncode == 2
    assert run.stdout == '' and len(run.stderr.splitlines()) == 1, run.stderr
    assert run.stderr.startswith('eha_characterize: error: ') and message in run.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_spec_whose_sequence_the_step_cannot_measure_names_the_file(tmp_path):
    (tmp_path / 'fast.yaml').write_text('sequence:\n  frequencies_hz: [1, 800]\n')
    run = characterize('--spec', 'fast.yaml', cwd=tmp_path)
    assert run.returncode == 2, run.stdout
    assert 'fast.yaml: sequence.frequencies_hz: 800 Hz is not below the Nyquist' in run.stderr
    assert 'Traceback' not in run.stderr


@pytest.mark.parametrize('content, problem', [
    (b'\xff\xfelimits: {}\n', 'not UTF-8 text (byte 0xff at offset 0)'),
    (b'limits: {hysteresis_deg: {max: 0.3}\n', 'not valid YAML'),
    (b'[' * 5000 + b']' * 5000, 'not valid YAML'),
])
def test_an_unreadable_spec_is_one_line_naming_the_file(tmp_path, content, problem):
    (tmp_path / 'spec.yaml').write_bytes(content)
    run = characterize('--spec', 'spec.yaml', cwd=tmp_path)
    assert run.returncode == 2
    assert len(run.stderr.splitlines()) == 1, run.stderr
    assert f'spec.yaml: {problem}' in run.stderr


def test_ctrl_c_during_the_sequence_exits_2_interrupted_and_writes_nothing(tmp_path):
    status, out, err = interrupt_when_working(
        'eha_ros.cli.characterize', ['--json', 'r.json', '--plots', 'plots'],
        lambda out, err: 'running threshold' in err, cwd=tmp_path)
    assert_interrupted(status, err, 'eha_characterize')
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_during_a_live_run_exits_2_interrupted():
    from ros_helpers import node_env, NodeProcess, REPO
    with NodeProcess('--params-file', 'config/eha.yaml') as node:
        status, out, err = interrupt_when_working(
            'eha_ros.cli.characterize', ['--target', 'ros', '--spec', 'live', '--timeout', 60],
            lambda out, err: 'running ' in err, env=node_env(), cwd=REPO)
        assert node.process.poll() is None, node.output()
    assert_interrupted(status, err, 'eha_characterize')
