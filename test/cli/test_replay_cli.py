"""eha_replay as its users run it: exit statuses, the report of a damaged run, Ctrl-C.

The runs are recorded offline (``record_simulation``: the real model, the real recorder)
with what a node adds to a damaged run called on the recorder as the node calls it
(input losses, the timing report of skipped steps) or made real (a full tmpfs); the
replay is the console script in a subprocess.
"""

import os
import signal
import subprocess
import sys
import time

from eha_ros import make_model
from eha_ros.recording import run_recorder
from eha_ros.recording.cdr import encode_diagnostic_array
from eha_ros.recording.mcap_writer import BagWriter
from eha_ros.recording.run_file import read_run
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import simulate
import pytest
from ros_helpers import node_env, REPO, wait_until

NOT_REPRODUCED, USAGE_ERROR, INCOMPLETE_RUN = 1, 2, 3


def replay(*args, **kwargs):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.replay', *map(str, args)],
                          cwd=REPO, env=node_env(), capture_output=True, text=True,
                          timeout=120, **kwargs)


def simulated(scenario='paper_fig4'):
    case = load_scenario(scenario)
    result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                      case.load, case.duration_s)
    return case, result


def record(path, monkeypatch, recorder_class, **options):
    """Record the paper's run to ``path`` with ``recorder_class`` as the recorder."""
    monkeypatch.setattr(run_recorder, 'RunRecorder', recorder_class)
    case, result = simulated()
    recorder = run_recorder.record_simulation(path, result, preset=case.preset,
                                              params=case.params(), **options)
    assert recorder.error is None, recorder.error
    return result


def test_a_complete_run_is_exit_0_and_names_no_shortfall(tmp_path, monkeypatch):
    path = tmp_path / 'run.mcap'
    record(path, monkeypatch, run_recorder.RunRecorder)
    completed = replay(path)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'inputs lost by the node (role/kind): none' in completed.stdout
    assert 'skipped steps (clock leaps: steps the clock asked for and the node did not ' \
           'run): 0' in completed.stdout


class LossyNodeRecorder(run_recorder.RunRecorder):
    """The recorder of a node that lost inputs and skipped steps (called as the node does)."""

    def close(self):
        step, time_ns = self._last_step, self._last_time_ns
        self.on_input_losses({'command/oversized': 2, 'load_torque/queue_overflow': 5,
                              'command/malformed': 0}, time_ns, step)
        timing = {'level': 2, 'name': '/eha: timing', 'message': '7 steps skipped',
                  'hardware_id': '/eha', 'values': [('steps', str(step)),
                                                    ('skipped_steps', '7')]}
        sec, nanosec = divmod(time_ns, 10**9)
        self.on_diagnostics(encode_diagnostic_array(sec, nanosec, [timing]), time_ns, step)
        super().close()


def test_lost_inputs_and_skipped_steps_reproduced_are_exit_3_naming_each(
        tmp_path, monkeypatch):
    path = tmp_path / 'run.mcap'
    record(path, monkeypatch, LossyNodeRecorder)
    run = read_run(path)
    assert run.input_losses == {'command/oversized': 2, 'load_torque/queue_overflow': 5}
    assert run.skipped_steps == 7
    completed = replay(path)
    assert completed.returncode == INCOMPLETE_RUN, completed.stdout + completed.stderr
    out = completed.stdout
    assert 'inputs lost by the node (role/kind): command/oversized 2, ' \
           'load_torque/queue_overflow 5' in out
    assert 'command/malformed' not in out  # a zero total is no loss
    assert 'run): 7' in out
    assert 'result: REPRODUCED what the file holds (steps 1-1500), but the run is not what ' \
           'the node was asked to do: the node skipped 7 step(s) (clock leaps); the node ' \
           'lost 7 input message(s) (command/oversized, load_torque/queue_overflow)' in out


@pytest.fixture
def quick_resume(monkeypatch):
    monkeypatch.setattr(run_recorder, 'RESUME_RETRY_S', 0.0)


def test_a_recording_gap_is_named_with_its_steps_and_is_exit_3(
        small_filesystem, monkeypatch, quick_resume):
    mount = small_filesystem('512k')
    ballast = mount / 'ballast'
    ballast.write_bytes(bytes(512 * 1024 - 120 * 1024))

    class FreedAtStep1200(run_recorder.RunRecorder):
        """The disk fills during the run; space returns at step 1200."""

        def on_step(self, step, time_ns, payloads):
            if step == 1200:
                assert self._gaps_begun == 1, 'the disk did not fill before step 1200'
                ballast.unlink()
            super().on_step(step, time_ns, payloads)

    record(mount / 'run', monkeypatch, FreedAtStep1200, max_duration_s=100.0)
    run = read_run(mount / 'run')
    (gap,) = run.gaps
    assert gap['last_step'] == 1199 and gap['first_step'] == run.steps + 1
    completed = replay(mount / 'run')
    assert completed.returncode == INCOMPLETE_RUN, completed.stdout + completed.stderr
    out = completed.stdout
    assert 'killed' not in out
    assert (f'recording gap 1: steps {gap["first_step"]}-1199 not recorded (the recorder '
            'could not write: ') in out and 'No space left on device' in out
    assert 'after the gap(s): steps up to 1500 recorded, not replayed' in out
    assert f'result: REPRODUCED what the file holds (steps 1-{run.steps})' in out
    assert f'1 recording gap(s) from step {gap["first_step"]} on' in out


def test_a_killed_looking_file_is_still_not_reproduced_exit_1(tmp_path, monkeypatch):
    class Killed(run_recorder.RunRecorder):
        def close(self):
            self._write_queued()
            self._bag.flush()  # as a kill -9 leaves it: committed, no end row
    path = tmp_path / 'run.mcap'
    record(path, monkeypatch, Killed)
    completed = replay(path)
    assert completed.returncode == NOT_REPRODUCED, completed.stdout + completed.stderr
    assert 'the node was killed, or its disk stayed full to the end' in completed.stdout


def foreign_mcap(path):
    with BagWriter(path) as bag:
        bag.write(bag.add_topic('/chatter', 'std_msgs/msg/Float64'), b'\x00\x01\x00\x00' +
                  bytes(8), 1)


@pytest.mark.parametrize('make, says', [
    (lambda p: p.write_bytes(os.urandom(4096)), 'is not a readable MCAP file'),
    (lambda p: p.write_bytes(b''), 'is not a readable MCAP file'),
    (foreign_mcap, 'is not an eha_ros run file'),
    (lambda p: p.mkdir(), 'is not a bag'),
    (lambda p: None, 'cannot open'),
])
def test_what_is_not_a_run_is_one_line_and_exit_2(tmp_path, make, says):
    path = tmp_path / 'input.mcap'
    make(path)
    completed = replay(path)
    assert completed.returncode == USAGE_ERROR, completed.stdout + completed.stderr
    assert completed.stderr.count('\n') == 1 and 'Traceback' not in completed.stderr
    assert completed.stderr.startswith('eha_replay: error: ') and says in completed.stderr


def test_an_export_into_a_missing_directory_is_exit_2_with_the_reason(tmp_path, monkeypatch):
    path = tmp_path / 'run.mcap'
    record(path, monkeypatch, run_recorder.RunRecorder)
    for option, target in (('--csv', 'out.csv'), ('--plot', 'out.png')):
        missing = tmp_path / 'no' / 'such' / target
        completed = replay(path, option, missing)
        assert completed.returncode == USAGE_ERROR, completed.stdout + completed.stderr
        assert completed.stderr.startswith(f'eha_replay: error: {option} {missing}: ')
        assert 'Traceback' not in completed.stderr and not missing.parent.exists()
    completed = replay(path, '--csv', tmp_path / 'no' / 'such' / 'out.csv')
    assert 'No such file or directory' in completed.stderr


def test_ctrl_c_is_interrupted_exit_2_with_the_partial_csv_removed(tmp_path):
    run, csv = tmp_path / 'long.mcap', tmp_path / 'long.csv'
    made = subprocess.run([sys.executable, '-m', 'eha_ros.cli.sim', '--duration', '150',
                           '--mcap', str(run)], cwd=REPO, env=node_env(),
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    process = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.replay', str(run),
                                '--csv', str(csv)], cwd=REPO, env=node_env(),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Working: the export has its first window of rows (it is written as it goes).
        wait_until(lambda: csv.exists() and csv.stat().st_size > 100_000, 60.0,
                   what='the replay writing its CSV')
        process.send_signal(signal.SIGINT)
        began = time.monotonic()
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == USAGE_ERROR, out + err
    assert err == 'eha_replay: error: interrupted\n', err
    assert time.monotonic() - began < 5.0
    assert not csv.exists()
