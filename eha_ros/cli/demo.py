"""``make demo``: the emulator node driven over DDS on a scenario, with a verdict.

By default in lock-step on sim time: ``eha_node`` runs with ``use_sim_time``, and the demo
publishes ``/clock`` and the scenario's inputs step by step (``eha_replay --publish
--clock`` of the scenario simulated offline), waiting for each step's outputs, so every
run gives the same figures whatever the machine's load; the verdict is that the node's
run over DDS is bit-identical to the offline model's. ``--real-time`` plays the scenario
with ``eha_scenario`` in real time instead, and the verdict says whether real time held.
Either way the demo prints a summary (settle time, peak error, steps), writes a plot of
what the node published (t = 0 is the scenario's start, the first command), and ends by
replaying the node's recording through the model (``eha_replay``), which must reproduce
every output bit for bit. What a healthy run prints and each option: docs/cli.md.
"""

import contextlib
import dataclasses
import io
import math
import os
import subprocess
import sys
import tempfile
import time
from typing import Optional, Sequence, Tuple, TYPE_CHECKING

from .arguments import (ArgumentParser, default_domain_id, domain_id_argument, EXIT_NO,
                        MAX_DOMAIN_ID, run_program, UsageError)
from .child_processes import stop_child

if TYPE_CHECKING:  # the scenario module is imported only when the demo runs
    from ..sim.scenario import Scenario

__all__ = ['main', 'summarize']

SETTLE_BAND = 0.02
# The worst tick latency [ms] under which a real-time run held real time.
REAL_TIME_BOUND_MS = 5.0
_NS = 10 ** 9
# How long the demo waits for the node to publish: its first start compiles the model.
NODE_START_TIMEOUT_S = 300.0
PROG = 'eha_demo'


def _stamp_ns(msg):
    return msg.header.stamp.sec * _NS + msg.header.stamp.nanosec


def summarize(scenario: 'Scenario', times_s: Sequence[float], angles_rad: Sequence[float]
              ) -> Tuple[Optional[float], float, float]:
    """Return settle time [s] (None if never), peak error after it [rad] and the band [rad].

    ``times_s`` are scenario times of the published angles; the command at each is the
    scenario's profile value. Settling is judged before the load first acts (or over the
    whole run without load): the last entry into the 2 % band of the final command.
    """
    load_start = next((t for t in times_s if scenario.load.value(t) != 0.0), math.inf)
    band = SETTLE_BAND * abs(scenario.command.value(scenario.duration_s)) or SETTLE_BAND
    settle = None
    for t, angle in zip(times_s, angles_rad):
        if t >= load_start:
            break
        inside = abs(angle - scenario.command.value(t)) <= band
        if not inside:
            settle = None
        elif settle is None:
            settle = t
    errors = [abs(a - scenario.command.value(t)) for t, a in zip(times_s, angles_rad)
              if settle is not None and t >= settle]
    return settle, max(errors, default=math.nan), band


def _plot(path, scenario, record):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    deg = 180.0 / math.pi
    t, angle = record['t'], record['angle']
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    top.plot(t, [scenario.command.value(x) * deg for x in t], 'k--', lw=1,
             label='command (scenario)')
    top.plot(t, [a * deg for a in angle], lw=1.5, label='angle (published)')
    top.set_ylabel('angle [deg]')
    top.legend(loc='lower right')
    top.grid(True, alpha=0.3)
    bottom.plot(record['load_t'], record['load'], 'k--', lw=1, label='load torque (sent)')
    bottom.plot(record['friction_t'], record['friction'], lw=1,
                label='friction torque (published)')
    bottom.plot(t, record['effort'], lw=1, label='motor torque (published)')
    bottom.set_ylabel('torque [N*m]')
    bottom.set_xlabel('time [s]')
    bottom.legend(loc='lower right')
    bottom.grid(True, alpha=0.3)
    top.set_title(f'eha_node over DDS: scenario {scenario.name} ({scenario.model}, '
                  f'{scenario.preset})')
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _node_command(scenario, record_dir):
    from ..sim.config_files import config_dir
    params_file = scenario.params_file or os.path.join(config_dir(), 'eha.yaml')
    args = ['--ros-args', '--params-file', params_file,
            '-p', f'model:={scenario.model}', '-p', f'preset:={scenario.preset}',
            '-p', f'rate:={1.0 / scenario.dt_s!r}', '-p', f'record_dir:={record_dir}']
    if scenario.actuators and not scenario.params_file:
        args += ['-p', f'actuators:=[{", ".join(scenario.names())}]']
    for name, value in scenario.parameters.items():
        text = value if isinstance(value, str) else repr(float(value))
        args += ['-p', f'{name}:={text}']
    return [sys.executable, '-m', 'eha_ros.cli.node', *args]


def _plot_actuators(path, scenario, record):
    """Plot every actuator: angle against its command, and motor torque."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    deg = 180.0 / math.pi
    t = record['t']
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(10, 7))
    for i, actuator in enumerate(scenario.actuators):
        color = f'C{i % 10}'
        top.plot(t, [actuator.command.value(x) * deg for x in t], '--', color=color, lw=0.9)
        top.plot(t, [a * deg for a in record['angle'][actuator.name]], color=color, lw=1.5,
                 label=actuator.name)
        bottom.plot(t, record['effort'][actuator.name], color=color, lw=1.2,
                    label=actuator.name)
    top.set_ylabel('angle (published, —), command (--) [deg]')
    bottom.set_ylabel('motor torque (published) [N*m]')
    bottom.set_xlabel('time [s]')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='center left', bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    top.set_title(f'eha_node over DDS: scenario {scenario.name} ({scenario.model}, '
                  f'{len(scenario.actuators)} actuators)')
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _settle_text(settle):
    return 'not settled' if settle is None else f'{settle:.3f} s'


def _peak_text(settle, peak):
    """Return the peak error [rad] as text in degrees ('none': it never settled)."""
    return 'none (not settled)' if settle is None else f'{math.degrees(peak):.3f} deg'


def _summarize_actuators(scenario, record):
    """Print each actuator's settle time and peak error, against its own profiles."""
    for actuator in scenario.actuators:
        alone = dataclasses.replace(scenario, command=actuator.command, load=actuator.load,
                                    actuators=())
        settle, peak, band = summarize(alone, record['t'], record['angle'][actuator.name])
        print('  %s: settle time (2 %% band, %.3f deg): %s, peak error after settling: %s'
              % (actuator.name, math.degrees(band), _settle_text(settle),
                 _peak_text(settle, peak)))


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_demo``."""
    from ..sim.config_files import scenario_names
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='paper_fig4', metavar='NAME|PATH',
                        help='the scenario: one of %s, or a YAML path (default paper_fig4)'
                        % ', '.join(scenario_names()))
    parser.add_argument('--aircraft', action='store_true',
                        help='the same as --scenario aircraft_manoeuvre (config/aircraft.yaml)')
    parser.add_argument('--real-time', action='store_true',
                        help='play the scenario in real time (eha_scenario) instead of in '
                             'lock-step on sim time; the summary says whether real time held')
    parser.add_argument('--plot', default=os.path.join('out', 'demo_node.png'),
                        metavar='FILE.png', help='where to write the plot of the run')
    parser.add_argument('--record-dir', default=os.path.join('out', 'runs'),
                        help='where the node writes its run (a bag directory), replayed at '
                             'the end')
    parser.add_argument('--domain-id', type=domain_id_argument, default=default_domain_id(),
                        help='the private ROS domain of the demo, in [0, %d] (default from '
                             'the pid)' % MAX_DOMAIN_ID)
    return parser


def _demo(args: Optional[Sequence[str]]) -> int:
    """Run the demo; return its exit status (bad input raises ``UsageError``)."""
    options = build_parser().parse_args(args)
    if options.aircraft:
        options.scenario = 'aircraft_manoeuvre'
    from ..sim.scenario import load_scenario, ScenarioError
    try:
        scenario = load_scenario(options.scenario)
    except (ScenarioError, FileNotFoundError) as error:
        raise UsageError(str(error)) from None
    if scenario.faults.events:
        raise UsageError(f'scenario {scenario.name} schedules faults; play it with '
                         'eha_scenario against a running eha_node')
    os.environ['ROS_DOMAIN_ID'] = str(options.domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if options.real_time:
        return _real_time(options, scenario)
    return _lock_step(options, scenario)


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the demo; return 0 when the run is reproduced (and held real time, if asked).

    1 when the verdict or the replay fails; 2 on bad input, an output that cannot be
    written, or Ctrl-C (the node it started is stopped first).
    """
    return run_program(PROG, _demo, args, (OSError,))


def _lock_step(options, scenario) -> int:
    """Drive the node in lock-step with the offline run's inputs; summarize; replay."""
    from . import sim
    from ..recording.run_file import read_run
    from ..ros.replay_player import publish_run
    runs_before = set(_run_files(options.record_dir))
    with tempfile.TemporaryDirectory(prefix='eha_demo_') as scratch:
        offline = os.path.join(scratch, 'offline.mcap')
        # The offline run's summary is not the demo's; its errors (a scenario eha_sim
        # refuses, an unwritable scratch file) are a start-up error of the demo.
        with contextlib.redirect_stdout(io.StringIO()):
            sim.run(['--scenario', options.scenario, '--mcap', offline])
        emulator = subprocess.Popen(_node_command(scenario, options.record_dir)
                                    + ['-p', 'use_sim_time:=true'])
        try:
            print('eha_demo: ' + publish_run(offline, clock=True))
            node_status = stop_child(emulator)
        finally:
            stop_child(emulator)
        reference = read_run(offline)
    print(f'eha_node exit {node_status}')
    recorded = sorted(set(_run_files(options.record_dir)) - runs_before)
    if len(recorded) != 1:
        print(f'demo: expected one new run in {options.record_dir}, found {recorded}',
              file=sys.stderr)
        return 1
    run = read_run(recorded[0])
    _summarize_run(options, scenario, run)
    differing = _differing_outputs(run, reference)
    if differing:
        print('  verdict: the node over DDS DIFFERS from the offline model in '
              + ', '.join(differing))
    else:
        print(f"  verdict: lock-step on sim time: the node's {run.steps} steps over DDS are "
              'bit-identical to the offline model (eha_sim)')
    return _replay(options, runs_before, 1 if node_status or differing else 0)


def _differing_outputs(run, reference):
    """Return the output keys whose values differ between two runs (stamps aside)."""
    keys = [key for key in reference.outputs if key not in ('output_time_ns', 'stamp_ns')]
    if run.steps != reference.steps:
        return [f'steps ({run.steps} against {reference.steps})']
    return [key for key in keys
            if key not in run.outputs or not _same(run.outputs[key], reference.outputs[key])]


def _same(a, b):
    import numpy as np
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _summarize_run(options, scenario, run):
    """Summarize and plot a recorded lock-step run from its outputs (step k at k*dt)."""
    times = [int(step) / run.info.rate_hz for step in run.output_steps]
    print(f'scenario {scenario.name}: {scenario.description}')
    os.makedirs(os.path.dirname(os.path.abspath(options.plot)), exist_ok=True)
    if scenario.actuators:
        names = scenario.names()
        record = {'t': times,
                  'angle': {n: list(run.outputs[f'{n}/measured_angle']) for n in names},
                  'effort': {n: list(run.outputs[f'{n}/motor_torque']) for n in names}}
        print(f'  {len(names)} actuators ({", ".join(names)}), steps: {run.steps}')
        _summarize_actuators(scenario, record)
        _plot_actuators(options.plot, scenario, record)
    else:
        record = {'t': times, 'angle': list(run.outputs['measured_angle']),
                  'effort': list(run.outputs['motor_torque']),
                  'friction_t': times, 'friction': list(run.outputs['friction_torque']),
                  'load_t': times, 'load': [scenario.load.value(t) for t in times]}
        settle, peak, band = summarize(scenario, record['t'], record['angle'])
        print(f'  steps: {run.steps}')
        print('  settle time (2 %% band, %.3f deg): %s' % (math.degrees(band),
                                                           _settle_text(settle)))
        print(f'  peak error after settling: {_peak_text(settle, peak)}')
        _plot(options.plot, scenario, record)
    print(f"  plot: {options.plot} (t = 0: the scenario's start)")


def _real_time(options, scenario) -> int:
    """Play the scenario in real time with ``eha_scenario``; summarize with a verdict."""
    several = bool(scenario.actuators)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    rclpy.init()
    node = rclpy.create_node('eha_demo')
    states, friction, diagnostics, commands, loads = [], [], [], [], []
    clock = node.get_clock()
    node.create_subscription(JointState, 'joint_states', states.append, 1000)
    node.create_subscription(
        Float64, 'friction/torque',
        lambda m: friction.append((clock.now().nanoseconds, m.data)), 1000)
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    if several:
        node.create_subscription(
            JointState, 'joint_commands',
            lambda m: commands.append((clock.now().nanoseconds, m)), 1000)
        # eha_scenario waits for its listeners on both inputs.
        node.create_subscription(
            JointState, 'joint_loads', lambda m: loads.append((clock.now().nanoseconds, m)),
            1000)
    node.create_subscription(
        Float64, 'command', lambda m: commands.append((clock.now().nanoseconds, m.data)), 1000)
    node.create_subscription(
        Float64, 'load_torque', lambda m: loads.append((clock.now().nanoseconds, m.data)), 1000)

    def spin_until(condition, timeout_s):
        deadline = time.monotonic() + timeout_s
        while not condition() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        return condition()

    runs_before = set(_run_files(options.record_dir))
    emulator = subprocess.Popen(_node_command(scenario, options.record_dir))
    player = None
    status = 1
    try:
        # A generous wait: the node's first start after an install compiles the model
        # (numba; up to a minute on a slow machine), and a node that fails exits at once.
        if not spin_until(lambda: len(states) > 100 or emulator.poll() is not None,
                          NODE_START_TIMEOUT_S):
            raise RuntimeError(f'eha_node did not start publishing in {NODE_START_TIMEOUT_S:g} s')
        player = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.scenario',
                                   options.scenario, '--listeners', 'eha', 'eha_demo'])
        spin_until(lambda: player.poll() is not None, scenario.duration_s + 60.0)
        player_status = player.wait(1.0)
        marker = len(diagnostics)
        spin_until(lambda: len(diagnostics) > marker, 3.0)  # the latest counters
        node_status = stop_child(emulator)
        status = 0 if (player_status, node_status) == (0, 0) else 1
        print(f'eha_scenario exit {player_status}, eha_node exit {node_status}')
    finally:
        for process in (player, emulator):
            if process is not None:
                stop_child(process)
        node.destroy_node()
        rclpy.try_shutdown()

    if not commands:
        print('demo: no command seen', file=sys.stderr)
        return 1
    start = commands[0][0]
    played = [m for m in states if start <= _stamp_ns(m) < start + scenario.duration_s * _NS]
    if several:
        return _report_actuators(options, scenario, played, start, diagnostics, loads,
                                 runs_before, status)
    record = {
        't': [(_stamp_ns(m) - start) * 1e-9 for m in played],
        'angle': [m.position[0] for m in played],
        'effort': [m.effort[0] for m in played],
    }
    for name, series in (('friction', friction), ('load', loads)):
        kept = [((t - start) * 1e-9, v) for t, v in series
                if start <= t <= start + scenario.duration_s * _NS]
        record[name + '_t'] = [t for t, _ in kept]
        record[name] = [v for _, v in kept]
    settle, peak, band = summarize(scenario, record['t'], record['angle'])
    print(f'scenario {scenario.name}: {scenario.description}')
    print(f'  published samples in the run: {len(record["t"])}')
    print('  settle time (2 %% band, %.3f deg): %s' % (math.degrees(band),
                                                       _settle_text(settle)))
    print(f'  peak error after settling: {_peak_text(settle, peak)}')
    held = _real_time_verdict(diagnostics, [t for t, _ in loads], scenario.dt_s)
    os.makedirs(os.path.dirname(os.path.abspath(options.plot)), exist_ok=True)
    _plot(options.plot, scenario, record)
    print(f"  plot: {options.plot} (t = 0: the scenario's start, its first command)")
    return _replay(options, runs_before, status or (0 if held else 1))


def _real_time_verdict(diagnostics, inputs, period_s):
    """Print the node's timing and whether real time held; return True if it held.

    It held when the node's worst tick latency stayed within ``REAL_TIME_BOUND_MS`` with no
    skipped step, and the player's inputs (``inputs``: their receive times [ns] here)
    never paused more than that beyond their period ``period_s``.
    """
    values = {}
    for entry in (diagnostics[-1].status if diagnostics else ()):
        if entry.name.endswith('timing'):
            values = {v.key: v.value for v in entry.values}
    if not values:
        print('  verdict: real time NOT JUDGED: the node published no timing diagnostics')
        return False
    print(f'  steps run: {values["steps"]}, catch-up steps: {values["catch_up_steps"]}, '
          f'late ticks: {values["late_ticks"]}, '
          f'worst tick latency: {values["worst_tick_latency_ms"]} ms')
    worst_tick = float(values['worst_tick_latency_ms'])
    skipped = int(values.get('skipped_steps', 0))
    gaps = [(b - a) * 1e-9 for a, b in zip(inputs, inputs[1:])]
    worst_pause_ms = max(0.0, (max(gaps, default=period_s) - period_s) * 1e3)
    print(f'  scenario player: {len(inputs)} inputs, worst pause beyond its period: '
          f'{worst_pause_ms:.1f} ms')
    held = worst_tick <= REAL_TIME_BOUND_MS and not skipped and (
        worst_pause_ms <= REAL_TIME_BOUND_MS)
    if held:
        print(f'  verdict: real time held (every tick and input within '
              f'{REAL_TIME_BOUND_MS:g} ms)')
    else:
        print(f'  verdict: real time MISSED ({values["late_ticks"]} late ticks, worst '
              f'{worst_tick:g} ms; {skipped} skipped steps; inputs paused up to '
              f"{worst_pause_ms:.1f} ms): the figures above are not the model's response "
              'to the scenario; run the lock-step demo (without --real-time)')
    return held


def _report_actuators(options, scenario, played, start, diagnostics, loads, runs_before,
                      status):
    """Summarize, plot and replay a run of several actuators; return the exit status."""
    names = scenario.names()
    record = {'t': [], 'angle': {name: [] for name in names},
              'effort': {name: [] for name in names}}
    for message in played:
        index = {name: j for j, name in enumerate(message.name)}
        if not all(name in index for name in names):
            continue
        record['t'].append((_stamp_ns(message) - start) * 1e-9)
        for name in names:
            record['angle'][name].append(message.position[index[name]])
            record['effort'][name].append(message.effort[index[name]])
    print(f'scenario {scenario.name}: {scenario.description}')
    print(f'  {len(names)} actuators ({", ".join(names)}), published samples in the run: '
          f'{len(record["t"])}')
    _summarize_actuators(scenario, record)
    held = _real_time_verdict(diagnostics, [t for t, _ in loads], scenario.dt_s)
    os.makedirs(os.path.dirname(os.path.abspath(options.plot)), exist_ok=True)
    _plot_actuators(options.plot, scenario, record)
    print(f"  plot: {options.plot} (t = 0: the scenario's start, its first command)")
    return _replay(options, runs_before, status or (0 if held else 1))


def _replay(options, runs_before, status):
    """Replay the one new run file through the model (``eha_replay``); return the status."""
    recorded = sorted(set(_run_files(options.record_dir)) - runs_before)
    if len(recorded) != 1:
        print(f'demo: expected one new run file in {options.record_dir}, found {recorded}',
              file=sys.stderr)
        return 1
    from .replay import main as replay
    print(f'  run file: {recorded[0]}; eha_replay re-runs it through the model:')
    replayed = replay([recorded[0]])
    # Whatever eha_replay's reason (not reproduced, a damaged or unreadable run file),
    # the demo's answer is no.
    return status or (EXIT_NO if replayed else 0)


def _run_files(directory):
    """Return the runs in ``directory``: bag directories (the node's) and ``.mcap`` files."""
    if not os.path.isdir(directory):
        return []
    paths = [os.path.join(directory, name) for name in os.listdir(directory)]
    return [path for path in paths if path.endswith('.mcap') or os.path.isdir(path)]


if __name__ == '__main__':
    sys.exit(main())
