"""What recording a run costs: CPU at 1 kHz, timing, bytes per minute, replay speed.

Not a test: it prints the figures. Usage::

    AMENT_PREFIX_PATH=$VENV PYTHONPATH=. python bench/recording_cost.py [--seconds 20 |
        --quick] [--json]

1. The hook call itself: mean and worst time of one tick's ``on_step`` call (the
   payloads a one-actuator node publishes per step, of which the two of every actuator
   are recorded) with the writer thread and with inline writes.
2. The node at 1 kHz, the same run three times (no recording; recording with the writer
   thread, the default; recording inline), each driven by a 100 Hz sine command for
   ``--seconds``: CPU of the node process (user + system, from /proc) as % of one core
   over the run, and from its last /diagnostics the late ticks (caught up) and the worst
   tick latency.
3. The run file of the default configuration: bytes per minute of run.
4. ``eha_replay`` of that file: replay speed as a multiple of real time (model steps
   only, and including reading the file).

Baselines, measured in the same run: the node without recording for the CPU and the late
ticks; the hook with inline writes for the writer thread's; the recorded messages' own
bytes (their CDR payloads, uncompressed) for the run file's size; the replay's stepping
alone for the replay including reading. Target: the run file <= 3 MB per
actuator-minute (``TARGET_MB_PER_ACTUATOR_MINUTE``). ``--quick`` runs the node
``QUICK_SECONDS`` each and times ``QUICK_HOOK_TICKS`` hook calls; ``--json`` also prints
these figures as one JSON object on the last line (``bench/figures.py``).

``--sizes`` prints instead the size of one minute of 1 kHz run with every output
recorded (``eha_sim --mcap``, the outputs a node records: ``joint_states`` and
``actuator_states``, the inputs, the step table), for one actuator and for the seven of
``aircraft_manoeuvre``, per actuator-minute, written again with each chunk length and
zstd level, and the part of it that is message indexes. ``--commit-cost`` prints the
CPU time of one commit (a chunk of 0.5 s of 1 kHz messages on the three topics a node
records every step or tick, made with synthetic messages as fast as they can be
written) in the first minute and after 1 h of log time, for one file and for a bag
directory split every ``--part-minutes``. ``--long-replay MINUTES`` makes a run of
MINUTES (default 60) of one actuator at 1 kHz under sim time (offline, as ``eha_sim
--mcap`` records: commands and loads changing at 50 Hz, every output recorded, in parts
of the node's default ``record_max_duration_s``) and prints its size, and ``eha_replay``'s
verification of it: speed including reading, and the replay process's peak memory.
"""

import argparse
import glob
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path[:0] = [REPO, os.path.join(REPO, 'test')]

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from eha_ros import __version__  # noqa: E402
from eha_ros.model.actuators import Actuators  # noqa: E402
from eha_ros.model.fleet import ActuatorFleet  # noqa: E402
from eha_ros.model.outputs import INTERNAL_OUTPUTS, OUTPUTS  # noqa: E402
from eha_ros.recording import cdr  # noqa: E402
from eha_ros.recording.bag_directory import BagDirectoryWriter  # noqa: E402
from eha_ros.recording.cdr import encode_step_table  # noqa: E402
from eha_ros.recording.mcap_writer import BagWriter  # noqa: E402
from eha_ros.recording.output_messages import (  # noqa: E402
    FleetEncoder, node_output_topics, run_output_topics)
from eha_ros.recording.run_file import describe_topics, read_run, RunInfo  # noqa: E402
from eha_ros.recording.run_recorder import RunRecorder  # noqa: E402
from eha_ros.sim.replay import BOOL_QUANTITIES, replay_run  # noqa: E402
from figures import emit, figure  # noqa: E402 (bench/figures.py)
from ros_helpers import diagnostic_values, node_env, RosProbe  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

CONFIGURATIONS = ('none', 'threaded', 'inline')
TARGET_MB_PER_ACTUATOR_MINUTE = 3.0
QUICK_SECONDS = 5.0
HOOK_TICKS = 5000
QUICK_HOOK_TICKS = 1000
_TICKS_NS = 10 ** 6


def hook_cost(threaded, ticks=HOOK_TICKS):
    """Return (mean, worst) time [us] of one tick's on_step call, paced at 1 kHz."""
    with tempfile.TemporaryDirectory() as directory:
        recorder = RunRecorder(os.path.join(directory, 'run.mcap'), threaded=threaded)
        actuators = Actuators(['eha'])
        recorder.on_start(RunInfo(node='/eha', version=__version__, model='first_order',
                                  preset='reversible', rate_hz=1000.0, dt_s=1e-3,
                                  substeps=1, sim_time=False, start_time_ns=1,
                                  parameters={}, actuators=['eha'],
                                  output_topics=describe_topics(run_output_topics(actuators))))
        encode = FleetEncoder(actuators, node_output_topics(actuators, True))
        fleet = ActuatorFleet('first_order', n=1)
        fleet.step(0.1, 0.0)
        durations = []
        next_ns = time.monotonic_ns()
        for step in range(1, ticks + 1):
            time_ns = step * _TICKS_NS
            payloads = encode(fleet.state_arrays, time_ns)
            began = time.perf_counter_ns()
            recorder.on_step(step, time_ns, payloads)
            durations.append(time.perf_counter_ns() - began)
            next_ns += _TICKS_NS
            time.sleep(max(0, next_ns - time.monotonic_ns()) * 1e-9)
        recorder.close()
    return sum(durations) / len(durations) * 1e-3, max(durations) * 1e-3


_NODE_RUNNER = """
import signal, sys, rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from eha_ros.ros.node import EhaNode
from eha_ros.recording.run_recorder import run_file_path, RunRecorder
mode, directory = sys.argv[1], sys.argv[2]
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
node = EhaNode()
if mode != 'none':
    node.attach_recorder(RunRecorder(run_file_path(directory, '/eha'),
                                     threaded=mode == 'threaded'))
executor = SingleThreadedExecutor()
executor.add_node(node)
while not stop:
    executor.spin_once(timeout_sec=0.1)
node.close_recorder()
node.destroy_node()
rclpy.try_shutdown()
"""


def _cpu_s(pid):
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_run(mode, seconds, directory):
    """Run the node in ``mode`` for ``seconds``; return CPU %, timing figures, file."""
    process = subprocess.Popen([sys.executable, '-c', _NODE_RUNNER, mode, directory],
                               cwd=REPO, env=node_env(), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        with RosProbe('bench') as probe:
            diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
            command = probe.publisher(Float64, 'command', timeout_s=30.0)
            probe.wait_for(lambda: diagnostics, 30.0, 'the first /diagnostics')
            cpu0, wall0 = _cpu_s(process.pid), time.monotonic()
            next_ns = time.monotonic_ns()
            while time.monotonic() - wall0 < seconds:
                t = time.monotonic() - wall0
                command.publish(Float64(data=0.2 * math.sin(2 * math.pi * 0.5 * t)))
                next_ns += 10 * _TICKS_NS
                probe.spin(max(0.0, (next_ns - time.monotonic_ns()) * 1e-9))
            cpu = (_cpu_s(process.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
            count = len(diagnostics)
            probe.wait_for(lambda: len(diagnostics) > count, 5.0, 'a last /diagnostics')
            _, _, timing = diagnostic_values(diagnostics[-1], ': timing')
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(30)
    files = glob.glob(os.path.join(directory, '*.mcap'))
    return cpu, timing, files[0] if files else None


SIZE_OPTIONS = (  # (chunk_seconds, zstd level); the first is the default
    (0.5, 3), (0.5, 9), (1.0, 3), (1.0, 9), (2.0, 3), (2.0, 9), (5.0, 3), (0.5, 19))


def _run_messages(path):
    """Return the metadata records and every message (topic, type, data, log time)."""
    from mcap.reader import make_reader
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = {record.name: record.metadata for record in reader.iter_metadata()
                    if record.name != 'rosbag2'}
        messages = [(channel.topic, summary.schemas[channel.schema_id].name, message.data,
                     message.log_time)
                    for _, channel, message in reader.iter_messages(log_time_order=False)]
    return metadata, messages


def _message_index_bytes(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    return sum(chunk.message_index_length for chunk in chunks)


SIZE_RUNS = (  # (label, eha_sim options, actuators): a minute of 1 kHz run each
    ('one actuator, 1 Hz sine command (a new command every step)',
     ('--command', 'sine:5deg,1'), 1),
    ('aircraft_manoeuvre: 7 actuators (the rudder sine: a new command and load every step)',
     ('--scenario', 'aircraft_manoeuvre'), 7))


def sizes():
    """Print the size of a minute of run for each chunk length and zstd level."""
    for label, options, actuators in SIZE_RUNS:
        with tempfile.TemporaryDirectory() as directory:
            _sizes(directory, label, options, actuators)


def _sizes(directory, label, options, actuators):
    source = os.path.join(directory, 'run.mcap')
    subprocess.run([sys.executable, '-m', 'eha_ros.cli.sim', '--duration', '60', *options,
                    '--mcap', source], cwd=REPO, check=True, stdout=subprocess.DEVNULL)
    metadata, messages = _run_messages(source)
    minutes = (messages[-1][3] - messages[0][3]) / 60e9
    per = minutes * actuators
    print(f'\n{label}: {len(messages)} messages in {minutes:.3f} min of run, as written by '
          f'eha_sim: {os.path.getsize(source) / per / 1e6:.2f} MB per actuator-minute')
    print('| chunk [s] | zstd level | MB per actuator-minute | of which message indexes | '
          'without them | CPU [s] per minute |')
    print('|---|---|---|---|---|---|')
    for chunk_seconds, level in SIZE_OPTIONS:
        path = os.path.join(directory, 'repacked.mcap')
        began = time.process_time()
        with BagWriter(path, chunk_seconds=chunk_seconds, zstd_level=level,
                       metadata=metadata) as bag:
            channels = {}
            for topic, msg_type, data, log_time in messages:
                channel = channels.get(topic)
                if channel is None:
                    channel = channels[topic] = bag.add_topic(topic, msg_type)
                bag.write(channel, data, log_time)
        cpu = time.process_time() - began
        size, indexes = os.path.getsize(path), _message_index_bytes(path)
        print(f'| {chunk_seconds:g} | {level} | {size / per / 1e6:.2f} | '
              f'{indexes / per / 1e6:.2f} | {(size - indexes) / per / 1e6:.2f} | '
              f'{cpu / minutes:.2f} |')


_COMMIT_TOPICS = (('/joint_states', 'sensor_msgs/msg/JointState'),
                  ('/actuator_states', 'sensor_msgs/msg/JointState'),
                  ('/eha/record/steps', 'std_msgs/msg/UInt64MultiArray'))
_COMMIT_TICKS = 500  # a commit every 0.5 s of 1 kHz log time, as the recorder's chunks
_INTERNAL_NAMES = ['eha/' + row.name for row in INTERNAL_OUTPUTS]


def _commit_payloads():
    """Return 0.5 s of messages per tick (one per topic), from a varying state."""
    ticks = []
    for tick in range(_COMMIT_TICKS):
        angle = 0.1 * math.sin(tick * 1e-2)
        time_ns = tick * _TICKS_NS
        sec, nanosec = time_ns // 10**9, time_ns % 10**9
        payloads = [cdr.encode_joint_state(sec, nanosec, '', ['eha'], [angle],
                                           [math.cos(tick * 1e-2)], [3.5 * angle]),
                    cdr.encode_joint_state(sec, nanosec, '', _INTERNAL_NAMES,
                                           [angle * k for k in (1.5, 0, 1, 7e-4, 2e7, 0.03, 1)],
                                           [], [])]
        payloads.append(encode_step_table([(16, tick, tick)]) if tick % 100 == 0 else None)
        ticks.append(payloads)
    return ticks


def _summary_bytes(path):
    """Return the bytes from the summary start to the end of the file at ``path``."""
    with open(path, 'rb') as stream:
        stream.seek(-_FOOTER_TO_END, os.SEEK_END)
        summary_start = int.from_bytes(stream.read(8), 'little')
        return stream.seek(0, os.SEEK_END) - summary_start


# From the footer's summary_start field to the end: it, summary_offset_start, the CRC and
# the 8-byte magic.
_FOOTER_TO_END = 8 + 8 + 4 + 8


def commit_times(bag, minutes):
    """
    Write ``minutes`` of 1 kHz log time to ``bag``; return each commit's cost.

    :returns: (CPU time [s] of each commit, the summary bytes each rewrote). CPU time of
        this thread (user and system, the write to the page cache included), not wall
        time, so that what else the two cores run matters less.
    """
    channels = [bag.add_topic(topic, msg_type) for topic, msg_type in _COMMIT_TOPICS]
    payloads = _commit_payloads()
    times, summaries = [], []
    for commit in range(int(minutes * 60e3) // _COMMIT_TICKS):
        base_ns = 1_000_000_000 + commit * _COMMIT_TICKS * _TICKS_NS
        for tick, messages in enumerate(payloads):
            time_ns = base_ns + tick * _TICKS_NS
            for channel, data in zip(channels, messages):
                if data is not None:
                    bag.write(channel, data, time_ns)
        began = time.thread_time()
        bag.flush()
        times.append(time.thread_time() - began)
        summaries.append(_summary_bytes(getattr(bag, 'part_path', bag.path)))
    bag.close()
    return times, summaries


def commit_cost(minutes, part_minutes):
    """Print the commit time in the first minute and after ``minutes`` of log time."""
    per_minute = int(60e3) // _COMMIT_TICKS
    print(f'CPU time of a commit of 0.5 s of 1 kHz messages on {len(_COMMIT_TOPICS)} topics '
          f'(median of the {per_minute} commits of a minute of log time) and the summary '
          'it rewrites:')
    with tempfile.TemporaryDirectory() as directory:
        for name, bag in (
                ('one file', BagWriter(os.path.join(directory, 'run.mcap'),
                                       chunk_seconds=3600)),
                (f'parts of {part_minutes:g} min', BagDirectoryWriter(
                    os.path.join(directory, 'run'), chunk_seconds=3600,
                    max_duration_ns=int(part_minutes * 60e9)))):
            times, summaries = commit_times(bag, minutes + 1)
            minute_medians = [statistics.median(times[i:i + per_minute])
                              for i in range(0, len(times) - per_minute + 1, per_minute)]
            first, after, worst = minute_medians[0], minute_medians[-1], max(minute_medians)
            print(f'   {name:>16}: first minute {first * 1e3:.3f} ms, after {minutes:g} min '
                  f'{after * 1e3:.3f} ms ({after / first - 1:+.0%}), worst minute '
                  f'{worst * 1e3:.3f} ms ({worst / first - 1:+.0%}); summary '
                  f'{summaries[0] / 1e3:.1f} kB at the first commit, '
                  f'{summaries[-1] / 1e3:.1f} kB at the last, {max(summaries) / 1e3:.1f} kB '
                  'at most')


# eha_replay, then its own peak resident memory (VmHWM, of its own address space: the
# children's ru_maxrss would count the pages of this process it was forked from).
_REPLAY_WITH_PEAK = (
    'import sys\n'
    'from eha_ros.cli.replay import main\n'
    'status = main(sys.argv[1:])\n'
    "sys.stderr.write([line for line in open('/proc/self/status') "
    "if line.startswith('VmHWM')][0])\n"
    'sys.exit(status)\n')


def long_replay(minutes):
    """Make a run of ``minutes`` under sim time; print its size and its verification."""
    import numpy as np
    from eha_ros.model.parameters import preset
    from eha_ros.sim.replay import QUANTITIES
    from eha_ros.recording.run_recorder import record_simulation
    from eha_ros.ros.parameter_descriptors import NODE_PARAMETER_DEFAULTS
    from eha_ros.sim.simulation import SimulationResult
    params = preset('reversible')
    fleet = ActuatorFleet('first_order', [params], dt=0.001)
    steps = int(round(minutes * 60_000))
    held = np.floor(np.arange(steps) * 0.001 * 50.0) / 50.0  # the 50 Hz frame times [s]
    command = np.radians(10.0) * np.sin(2 * np.pi * 0.5 * held)
    load = 20.0 * np.sin(2 * np.pi * 2.0 * held)
    attributes = {row.name: row.attribute for row in OUTPUTS}
    states = {q: np.empty(steps, dtype=bool if q in BOOL_QUANTITIES else float)
              for q in QUANTITIES}
    block = 1 << 16
    for k in range(0, steps, block):
        after = fleet.run(command[k:k + block, None], load[k:k + block, None])
        for q in QUANTITIES:
            states[q][k:k + block] = getattr(after, attributes[q])[:, 0]
    result = SimulationResult(model='first_order', dt=0.001, substeps=1, wall_time_s=0.0,
                              t=(np.arange(steps) + 1.0) * 0.001, command=command,
                              load_torque=load, **states)
    with tempfile.TemporaryDirectory() as root:
        path = os.path.join(root, 'run')
        began = time.perf_counter()
        part_s = NODE_PARAMETER_DEFAULTS['record_max_duration_s']
        recorder = record_simulation(path, result, preset='reversible', params=params,
                                     max_duration_s=part_s)
        assert recorder.error is None, recorder.error
        made_s = time.perf_counter() - began
        del result, states
        size = sum(os.path.getsize(part) for part in glob.glob(os.path.join(path, '*.mcap')))
        print(f'5. a {minutes:g}-minute run under sim time (one actuator, 1 kHz, inputs at '
              f'50 Hz; written in {made_s:.0f} s): {len(glob.glob(path + "/*.mcap"))} parts, '
              f'{size / 1e6:.1f} MB ({size / 1e6 / minutes:.2f} MB per minute)')
        began = time.perf_counter()
        completed = subprocess.run([sys.executable, '-c', _REPLAY_WITH_PEAK, path],
                                   env=node_env(), capture_output=True, text=True)
        wall_s = time.perf_counter() - began
        peak_mb = int(completed.stderr.split('VmHWM:')[1].split()[0]) / 1e3
        lines = completed.stdout.splitlines()
        replay_line = next((line for line in lines if line.startswith('replay:')), '')
        result_line = next((line for line in lines if line.startswith('result:')), '')
        print(f'   eha_replay: exit {completed.returncode}, {wall_s:.1f} s wall for the '
              f'process ({minutes * 60 / wall_s:.0f} x real time, start-up included), peak '
              f'memory {peak_mb:.0f} MB\n   {replay_line}\n   {result_line}')


def main():
    """Measure and print the four figures (or the sizes, or the commit cost)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='each node run [s]')
    parser.add_argument('--sizes', action='store_true',
                        help='only the size of a minute of run per chunk length and level')
    parser.add_argument('--commit-cost', action='store_true',
                        help='only the commit time in the first minute and after 1 h')
    parser.add_argument('--part-minutes', type=float, default=10.0,
                        help='the split of the bag directory for --commit-cost [min]')
    parser.add_argument('--long-replay', type=float, nargs='?', const=60.0, metavar='MINUTES',
                        help='only a run of MINUTES (default 60) and its verification')
    parser.add_argument('--quick', action='store_true',
                        help=f'{QUICK_SECONDS:g} s node runs, {QUICK_HOOK_TICKS} hook calls')
    parser.add_argument('--json', action='store_true',
                        help='also print the four figures as JSON on the last line')
    args = parser.parse_args()
    seconds = QUICK_SECONDS if args.quick else args.seconds
    hook_ticks = QUICK_HOOK_TICKS if args.quick else HOOK_TICKS
    if args.long_replay:
        long_replay(args.long_replay)
        return
    if args.sizes:
        sizes()
        return
    if args.commit_cost:
        commit_cost(60.0, args.part_minutes)
        return
    payloads = len(node_output_topics(Actuators(['eha']), True))
    print(f'1. recorder hook, one tick (on_step with the {payloads} payloads of a one-actuator '
          'node; 2 recorded):')
    hooks = {}
    for threaded in (True, False):
        mean_us, worst_us = hooks[threaded] = hook_cost(threaded, hook_ticks)
        print(f'   {"writer thread" if threaded else "inline":>13}: mean {mean_us:6.1f} us, '
              f'worst {worst_us:8.1f} us')
    print(f'2. eha_node at 1 kHz, {seconds:g} s each, 100 Hz sine command:')
    results, timings = {}, {}
    with tempfile.TemporaryDirectory() as root:
        for mode in CONFIGURATIONS:
            directory = os.path.join(root, mode)
            os.makedirs(directory)
            cpu, timing, path = node_run(mode, seconds, directory)
            results[mode] = (cpu, path, os.path.getsize(path) if path else 0)
            timings[mode] = timing
            steps = int(timing['steps'])
            print(f'   recording {mode:>8}: CPU {cpu:5.1f} % of a core, '
                  f'late ticks {int(timing["late_ticks"])} of {steps} steps '
                  f'({int(timing["catch_up_steps"])} catch-up steps), worst tick latency '
                  f'{timing["worst_tick_latency_ms"]} ms')
        base = results['none'][0]
        for mode in ('threaded', 'inline'):
            print(f'   cost of recording ({mode}): {results[mode][0] - base:+.1f} % of a core')
        _, path, size = results['threaded']
        run = read_run(path)
        minutes = run.steps * run.info.dt_s / 60.0
        raw = sum(len(message[2]) for message in _run_messages(path)[1])
        print(f'3. run file: {size / 1e6:.2f} MB for {run.steps} steps: '
              f'{size / minutes / 1e6:.2f} MB per minute of run; the messages alone, '
              f'uncompressed: {raw / minutes / 1e6:.2f} MB per minute')
        began = time.perf_counter()
        run = read_run(path)
        replay = replay_run(run)
        total = time.perf_counter() - began
        model_s = run.steps * replay.dt
        print(f'4. eha_replay: {model_s / replay.wall_time_s:.0f} x real time stepping, '
              f'{model_s / total:.0f} x including reading the file ({total:.2f} s)')
    if args.json:
        emit('recording_cost', json_figures(
            seconds, hooks, results, timings, size / minutes / 1e6, raw / minutes / 1e6,
            model_s / total, model_s / replay.wall_time_s))


def json_figures(seconds, hooks, results, timings, mb_per_minute, raw_mb_per_minute,
                 replay_speed, stepping_speed):
    """Return the four figures for the page (``bench/figures.py``), each beside its baseline."""
    def late(mode):
        timing = timings[mode]
        return 100 * int(timing['late_ticks']) / max(1, int(timing['steps']))

    node = f'eha_node at 1 kHz, one actuator, {seconds:g} s'
    bare = 'the node without recording'
    out = []
    for index, kind in ((0, 'mean'), (1, 'worst')):
        out.append(figure('recording', f'recorder hook, one tick of a one-actuator node, '
                          f'writer thread: {kind}', hooks[True][index], 'us',
                          baseline='the hook writing inline', baseline_value=hooks[False][index]))
    for mode, label in (('threaded', 'writer thread'), ('inline', 'inline writes')):
        out.append(figure('recording', f'{node}, recording ({label}): CPU', results[mode][0],
                          '% of a core', baseline=bare, baseline_value=results['none'][0]))
    out.append(figure('recording', f'{node}, recording (writer thread): late ticks',
                      late('threaded'), '%', baseline=bare, baseline_value=late('none')))
    out.append(figure('recording', "the node's run file (100 Hz sine command): size",
                      mb_per_minute, 'MB per actuator-minute',
                      baseline="the recorded messages' own bytes, uncompressed",
                      baseline_value=raw_mb_per_minute,
                      target=f'<= {TARGET_MB_PER_ACTUATOR_MINUTE:g} MB per actuator-minute',
                      met=mb_per_minute <= TARGET_MB_PER_ACTUATOR_MINUTE))
    out.append(figure('replay/plot', "replay of the node's run file (read_run and replay_run, "
                      'in-process), including reading it', replay_speed, 'x real time',
                      baseline='its stepping alone', baseline_value=stepping_speed))
    return out


if __name__ == '__main__':
    main()
