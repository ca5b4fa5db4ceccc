"""eha_replay on offline runs (eha_sim --mcap): exact verification, what-ifs, exports, errors.

The node-run cases (real time with jitter, sim time, --publish) are in
test_node_recording.py; here the run files come from ``eha_sim --mcap``, which writes the
same format, so every replay feature is checked quickly and deterministically.
"""

import dataclasses
import math
import os
import struct
import subprocess
import sys
from types import SimpleNamespace

from eha_ros import make_model
from eha_ros.model.actuators import Actuators
from eha_ros.recording.cdr import encode_float64, encode_float64_multi_array
from eha_ros.recording.input_messages import input_topics
from eha_ros.recording.mcap_writer import BagWriter
from eha_ros.recording.run_file import InputStream, read_run
from eha_ros.recording.run_recorder import record_simulation
from eha_ros.recording.run_stream import iter_run
from eha_ros.sim.replay import _Inputs, compare, input_events, replay_run, verify_run
from eha_ros.sim.run_envelope import RunEnvelope
from eha_ros.sim.scenario import load_scenario
from eha_ros.sim.simulation import CSV_HEADER, simulate
import numpy as np
import pytest
from ros_helpers import node_env, REPO
from run_windows import check_windows

# The stored run files of the file-format tests (a format 1 and a format 3 file).
RUN_FILES = os.path.join(os.path.dirname(os.path.dirname(__file__)), 'recording', 'data')

SCENARIO = 'paper_fig4'  # a 20 deg step, then a 2 Hz sinusoidal load from 0.5 s


def run_cli(module, *args):
    return subprocess.run([sys.executable, '-m', module, *map(str, args)], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=120)


@pytest.fixture(scope='module')
def offline(tmp_path_factory):
    """Run the scenario with eha_sim, written as CSV and as a run file."""
    directory = tmp_path_factory.mktemp('offline')
    csv, mcap = directory / 'sim.csv', directory / 'sim.mcap'
    completed = run_cli('eha_ros.cli.sim', '--scenario', SCENARIO, '--csv', csv, '--mcap', mcap)
    assert completed.returncode == 0, completed.stderr
    return {'dir': directory, 'csv': csv, 'mcap': mcap}


def test_offline_run_replays_bit_identically_and_exports_the_same_csv(offline):
    csv, png = offline['dir'] / 'replay.csv', offline['dir'] / 'replay.png'
    completed = run_cli('eha_ros.cli.replay', offline['mcap'], '--csv', csv, '--plot', png)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'every output bit-identical' in completed.stdout
    assert 'steps: 1500 ' in completed.stdout
    assert 'covered: steps 1-1500; the node ran 1500 step(s)' in completed.stdout
    assert 'outputs compared at 1500 step(s): 1-1500' in completed.stdout
    assert 'the run is reproduced' in completed.stdout
    # The replay is the run itself: its CSV is byte for byte the one eha_sim wrote.
    assert csv.read_bytes() == offline['csv'].read_bytes()
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('window_steps', [100, 700, None])
def test_a_csv_written_a_window_at_a_time_is_the_csv_of_the_run(offline, tmp_path,
                                                                window_steps):
    path = tmp_path / 'windows.csv'
    with open(path, 'w', encoding='ascii', newline='\n') as stream:
        stream.write(CSV_HEADER)
        verification, _ = verify_run(offline['mcap'], window_steps=window_steps,
                                     on_window=lambda replay: replay.result().write_csv_rows(
                                         stream))
    # (A window ends at a mark of the step table: about window_steps steps.)
    assert (verification.windows > 1) == (window_steps is not None)
    assert path.read_bytes() == offline['csv'].read_bytes()


def test_a_replay_that_fails_leaves_no_csv(offline, tmp_path):
    corrupt, csv = tmp_path / 'corrupt.mcap', tmp_path / 'out.csv'
    data = bytearray(offline['mcap'].read_bytes())
    data[len(data) // 3:len(data) // 3 + 64] = bytes(64)  # inside a chunk
    corrupt.write_bytes(bytes(data))
    assert 'not a readable MCAP file' in one_line_error(
        run_cli('eha_ros.cli.replay', corrupt, '--csv', csv))
    assert not csv.exists()
    one_line_error(run_cli('eha_ros.cli.replay', offline['mcap'], '--set',
                           'static_friction_nm=0.1', '--csv', csv))
    assert not csv.exists()


@pytest.fixture(scope='module')
def aircraft(tmp_path_factory):
    """Run the seven-surface scenario offline: one file, and a bag of 0.25 s parts."""
    from eha_ros.sim.fleet_simulation import simulate_fleet
    directory = tmp_path_factory.mktemp('aircraft')
    case = load_scenario('aircraft_manoeuvre')
    result = simulate_fleet(case.model, case.names(), case.parameter_sets(), case.profiles(),
                            case.duration_s, case.dt_s, case.fault_sets())
    paths = {'file': directory / 'run.mcap', 'split': directory / 'split'}
    for name, path in paths.items():
        recorder = record_simulation(os.fspath(path), result, preset=case.preset,
                                     parameters=case.run_parameters(),
                                     max_duration_s=0.25 if name == 'split' else 0.0)
        assert recorder.error is None
    return paths


def test_a_plot_kept_a_window_at_a_time_is_the_plot_of_the_run_at_once(tmp_path):
    """eha_replay --plot: the envelope of the windows' replays is that of the whole run."""
    case = load_scenario('tracking_sine')
    result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                      case.load, 12.0)
    path = tmp_path / 'run.mcap'
    record_simulation(path, result, preset=case.preset, params=case.params())
    envelopes = {}
    for window_steps in (1, None):
        envelope = envelopes[window_steps] = RunEnvelope(1000)
        verification, _ = verify_run(path, window_steps=window_steps, on_window=lambda done: (
            envelope.add(done.result(), done.run.first_step)))
        assert (verification.windows > 2) == (window_steps is not None)
    at_once, windows = envelopes[None].result(), envelopes[1].result()
    assert envelopes[1].width == 16 and len(windows.t) < len(result.t) / 4
    for name, values in at_once.arrays().items():
        assert (getattr(windows, name) == values).all(), name
    kept = np.rint(windows.t / case.dt_s).astype(np.int64) - 1
    assert (windows.angle == result.angle[kept]).all()


def test_a_run_in_windows_is_the_run_at_once(offline, aircraft, tmp_path):
    """What eha_replay streams is what it would hold at once, window size whatever."""
    cut = tmp_path / 'cut.mcap'
    data = offline['mcap'].read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    data_dir = RUN_FILES
    for path in (offline['mcap'], cut, aircraft['file'],
                 os.path.join(data_dir, 'format3_offline.mcap')):
        whole, one = check_windows(path)
        assert whole.steps and sum(count for _, count in one.report.values()) == 0
    # Split in parts: the same windows, the same run as the one file.
    whole, one = check_windows(aircraft['split'])
    assert len(os.listdir(aircraft['split'])) > 10
    single = read_run(aircraft['file'])
    assert whole.steps == single.steps == 3000 and whole.closed
    for key, values in single.outputs.items():
        assert np.array_equal(whole.outputs[key], values), key


def test_a_format_1_file_is_one_window(tmp_path):
    fixture = os.path.join(RUN_FILES, 'format1_offline.mcap')
    (window,) = iter_run(fixture, 10)
    assert window.steps == read_run(fixture).steps == 200


def test_streaming_memory_does_not_grow_with_the_run(tmp_path):
    """A run 4 times longer peaks at the same memory in windows, 4 times more at once.

    Both runs are several of the reader's batches long (8 chunks of 0.5 s): a run shorter
    than a batch peaks lower.
    """
    import tracemalloc
    case = load_scenario('tracking_sine')
    peaks = {}
    for seconds in (20.0, 80.0):
        result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                          case.load, seconds)
        path = tmp_path / f'{seconds:g}s.mcap'
        record_simulation(path, result, preset=case.preset, params=case.params())
        for window_steps in (2000, None):
            tracemalloc.start()
            verification, _ = verify_run(path, window_steps=window_steps)
            peaks[seconds, window_steps] = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            assert verification.output_steps.count == round(seconds / case.dt_s)
    assert peaks[80.0, 2000] < 1.25 * peaks[20.0, 2000]
    assert peaks[80.0, None] > 3.0 * peaks[20.0, None]


def test_a_one_ulp_difference_in_one_output_is_a_mismatch(tmp_path):
    case = load_scenario(SCENARIO)
    result = simulate(make_model(case.model, case.params(), case.dt_s), case.command,
                      case.load, case.duration_s)
    angle = result.angle.copy()
    angle[700] = np.nextafter(angle[700], math.inf)
    path = tmp_path / 'tampered.mcap'
    record_simulation(path, dataclasses.replace(result, angle=angle), preset=case.preset,
                      params=case.params())
    completed = run_cli('eha_ros.cli.replay', path)
    assert completed.returncode == 1
    assert 'MISMATCH: 1 output values differ' in completed.stdout
    angle_row = next(line for line in completed.stdout.splitlines() if line.startswith('angle'))
    assert angle_row.split()[-1] == '1'


def test_inputs_take_effect_at_the_step_the_table_says(offline):
    run = read_run(offline['mcap'])
    assert all(count == 0 for _, count in compare(replay_run(run)).values())
    # One step late, the load sine drives a different trajectory: the table is what
    # makes the replay exact, not a coincidence of the inputs.
    loads = run.inputs['load_torque']
    loads.steps_done = [step + 1 for step in loads.steps_done]
    report = compare(replay_run(run))
    assert report['angle'][1] > 0 and report['motor_torque'][1] > 0


def test_what_if_second_order_model_agrees_at_low_inertia_only(offline):
    """The paper's Fig. 1 claim: the degraded model is right at low inertia only."""
    completed = run_cli('eha_ros.cli.replay', offline['mcap'], '--model', 'second_order')
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'what-if: second_order model' in completed.stdout
    run = read_run(offline['mcap'])
    low = compare(replay_run(run, 'second_order'))['angle'][0]
    high = compare(replay_run(run, 'second_order', {'inertia_kg_m2': 1.0}))['angle'][0]
    step = math.radians(20.0)
    assert 0.0 < low < 0.01 * step  # within 1 % of the 20 deg step at J = 1e-3 kg*m^2
    assert high > 10 * low  # and far off at J = 1 kg*m^2


def test_what_if_inertia_changes_nothing_in_the_first_order_model(offline):
    """The degraded model neglects J: any --set inertia_kg_m2 gives zero residuals."""
    completed = run_cli('eha_ros.cli.replay', offline['mcap'], '--set', 'inertia_kg_m2=1.0')
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'what-if done: 0 output values differ' in completed.stdout
    completed = run_cli('eha_ros.cli.replay', offline['mcap'], '--set', 'kp_a_per_rad=0.1')
    assert completed.returncode == 0
    assert 'what-if done: 0 output' not in completed.stdout


def test_a_cut_file_replays_what_it_holds_and_fails_saying_so(offline, tmp_path):
    """Half a file: its steps replay bit-identically, but it is not the run: exit 1."""
    data = offline['mcap'].read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    completed = run_cli('eha_ros.cli.replay', cut)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'cut short' in completed.stdout and 'every output bit-identical' in completed.stdout
    steps = int(completed.stdout.split('steps: ')[1].split()[0])
    assert 0 < steps < 1500
    assert f'NOT REPRODUCED: the file describes steps 1-{steps} only' in completed.stdout


def test_a_run_without_outputs_replays_its_steps_and_fails_with_nothing_compared(tmp_path):
    """publish_divider beyond the run: the file knows its 1000 steps, nothing to verify."""
    from eha_ros import __version__, preset
    from eha_ros.recording.cdr import encode_float64
    from eha_ros.recording.run_file import RunInfo
    from eha_ros.recording.run_recorder import RunRecorder
    path = tmp_path / 'silent.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(RunInfo(node='/eha', version=__version__, model='first_order',
                              preset='reversible', rate_hz=1000.0, dt_s=0.001, substeps=1,
                              sim_time=True, parameters={'publish_divider': 2 ** 31 - 1,
                                                         **preset('reversible').as_dict()}))
    recorder.on_input('command', encode_float64(0.2), 0, 0)
    for steps in range(1, 1001):
        recorder.on_steps_done(steps, steps * 1_000_000)
    recorder.close()
    completed = run_cli('eha_ros.cli.replay', path)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'steps: 1000 ' in completed.stdout
    assert 'covered: steps 1-1000; the node ran 1000 step(s)' in completed.stdout
    assert 'no output of the 1000 step(s) is in the file' in completed.stdout


def test_a_format_1_file_replays_and_says_it_has_no_step_count():
    fixture = os.path.join(RUN_FILES, 'format1_offline.mcap')
    completed = run_cli('eha_ros.cli.replay', fixture)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert 'format 1 does not record how many steps the node ran' in completed.stdout
    assert 'the run is reproduced' in completed.stdout


def one_line_error(completed):
    assert completed.returncode == 2, completed.stdout + completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('eha_replay: error: ')
    return lines[0]


def _text_file(offline, directory):
    path = directory / 'text.mcap'
    path.write_text('hello')
    return [path]


def _no_run_file(offline, directory):
    path = directory / 'plain.mcap'
    with BagWriter(path) as bag:
        bag.write(bag.add_topic('/x', 'std_msgs/msg/Float64'), b'\x00\x01\x00\x00' + bytes(8),
                  1)
    return [path]


def _corrupt_run(offline, directory):
    path = directory / 'corrupt.mcap'
    data = bytearray(offline['mcap'].read_bytes())
    middle = len(data) // 3
    data[middle:middle + 64] = bytes(64)
    path.write_bytes(bytes(data))
    return [path]


# Each case: the arguments (from the offline run and a temporary directory) and the text
# its one-line error must hold (None: any one line).
BAD_INPUTS = {
    'missing file': (lambda offline, directory: [directory / 'none.mcap'], 'cannot open'),
    'text file': (_text_file, 'not a readable MCAP file'),
    'not a run file': (_no_run_file, 'not an eha_ros run file'),
    'corrupt run file': (_corrupt_run, None),
    'invalid --set': (lambda offline, directory: [offline['mcap'], '--set',
                                                  'static_friction_nm=0.1'], None),
    '--rate without --publish': (lambda offline, directory: [offline['mcap'], '--rate', '2'],
                                 None),
    '--ack-timeout without --publish': (
        lambda offline, directory: [offline['mcap'], '--ack-timeout', '1'],
        'go with --publish'),
    'negative --ack-timeout': (
        lambda offline, directory: [offline['mcap'], '--publish', '--ack-timeout', '-1'],
        '--ack-timeout: must be >= 0'),
}


@pytest.mark.parametrize('case', BAD_INPUTS)
def test_bad_input_is_one_line_and_status_2(offline, tmp_path, case):
    arguments, named = BAD_INPUTS[case]
    line = one_line_error(run_cli('eha_ros.cli.replay', *arguments(offline, tmp_path)))
    if named is not None:
        assert named in line, line


def test_input_events_are_in_the_nodes_order_and_replay_takes_them_so():
    # By step, then receive time, then the input table's order (the roles' order in
    # run.inputs), then each role's own order: a role may bring two messages at one time.
    table = {topic.role: topic for topic in input_topics(Actuators(['a', 'b']))}
    c = [encode_float64_multi_array([1.0, 2.0]), b'bad', encode_float64_multi_array([3.0])]
    a = [encode_float64(value) for value in (1.0, 2.0, math.nan, 4.0)]
    b = [encode_float64(-1.0)]
    streams = {  # (receive times, steps done, payloads)
        'commands': InputStream([5, 5, 9], [2, 2, 2], c),
        # a[1] arrived 2.5 steps before the node took it (a backlog), the others at once
        'a/command': InputStream([5, 3, 7, 9], [2, 2, 1, 2], a, age_ns=[0, 2_500_000, 0, 0]),
        'b/load_torque': InputStream([1], [2], b),
    }
    run = SimpleNamespace(inputs=streams)
    expected = [(1, 7, 'a/command', a[2]), (2, 1, 'b/load_torque', b[0]),
                (2, 3, 'a/command', a[1]), (2, 5, 'commands', c[0]), (2, 5, 'commands', c[1]),
                (2, 5, 'a/command', a[0]), (2, 9, 'commands', c[2]), (2, 9, 'a/command', a[3])]
    assert input_events(run) == expected
    # What replay holds at once: the finite Float64s, with their actuator and kind.
    inputs = _Inputs(run, table, 1e-3)
    assert inputs.steps.tolist() == [event[0] for event in expected]
    # The watchdog counts from the arrival: a[1] (event 2) arrived at 0 steps done.
    assert inputs.arrivals.tolist() == [1, 2, 0, 2, 2, 2, 2, 2]
    assert [inputs.role_and_data(e) for e in range(len(expected))] == [
        (role, data) for _, _, role, data in expected]
    assert inputs._not_plain.tolist() == [0, 3, 4, 6, 8]
    for e in (1, 2, 5, 7):
        role, data = expected[e][2:]
        assert inputs.actuators[e] == table[role].actuator
        assert inputs.commands[e] == (role == 'a/command')
        assert inputs.values[e] == struct.unpack_from('<d', data, 4)[0]
    assert inputs.run_end(1, 3) == 3 and inputs.run_end(5, 3) == 6 and \
        inputs.run_end(1, 2) == 1


@pytest.mark.parametrize('age_steps, acts', [(0, True), (80, False)])
def test_replay_counts_the_watchdog_from_each_commands_recorded_arrival(tmp_path, age_steps,
                                                                        acts):
    """A command taken at 100 steps done, with a timeout of 50 steps.

    Fresh, it acts from step 101 until the watchdog engages again at 150 steps done;
    arrived 80 steps before it was taken, it is stale and the actuator stays held.
    """
    from eha_ros import __version__, preset
    from eha_ros.recording.run_file import RunInfo
    from eha_ros.recording.run_recorder import RunRecorder
    path = tmp_path / 'watchdog.mcap'
    recorder = RunRecorder(path, threaded=False)
    recorder.on_start(RunInfo(
        node='/eha', version=__version__, model='first_order', preset='reversible',
        rate_hz=1000.0, dt_s=0.001, substeps=1, sim_time=False,
        parameters={'publish_divider': 2 ** 31 - 1, 'command_timeout_s': 0.05,
                    'on_command_loss': 'hold', **preset('reversible').as_dict()}))
    recorder.on_input('command', encode_float64(0.1), 100_000_000, 100, age_steps * 10 ** 6)
    for steps in range(1, 201):
        recorder.on_steps_done(steps, steps * 1_000_000)
    recorder.close()
    run = read_run(path)
    assert run.inputs['command'].age_ns == [age_steps * 10 ** 6]
    used = replay_run(run).command[:, 0]  # row r: model step r + 1
    assert used[40] == 0.0 and used[60] == 0.0  # held at the start angle from step 51
    if acts:
        assert (used[100:150] == 0.1).all() and used[150] != 0.1
    else:
        assert not (used[100:] == 0.1).any()
