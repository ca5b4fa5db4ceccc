"""``eha_flight``: the aircraft flying on the actuators -- a JSBSim 737, seven EHAs, a law.

Usage::

    eha_flight [--scenario NAME|PATH] [--config NAME|PATH] [--duration S]
               [--offline | --real-time] [--out DIR] [--domain-id N]

By default it starts the three nodes -- ``eha_node`` (the actuators file of the flight
params file, recording its run into DIR), ``eha_autopilot`` and the FDM node -- in
lock-step on ``/clock``, which the FDM owns, and flies the scenario; the node's bag also
records the aircraft state and the autopilot's references (``record_topics``). ``--real-time``: the
nodes on their own clocks, the FDM at its own rate. ``--offline`` flies the same loop in
one process (``eha_ros.flight.loop``). It prints the summary (tracking errors, each
surface's travel, peak rate and peak hinge load against stall), writes
DIR/<scenario>.png, and a scenario with faults is compared with its healthy twin (flown
offline): the effects in numbers, the two overlaid in the plot. A ROS run then checks
that every input reached the node at its step (lock-step) and ends by replaying the
actuators from the node's recording (``eha_replay``), which must reproduce every output
bit for bit. The loop, the frames, the hinge model and the scenarios: docs/flight.md.
Bad arguments or configuration print one line ``eha_flight: error: ...`` and exit with
status 2; a run that fails its checks exits 1.
"""

import os
import subprocess
import sys
from typing import Optional, Sequence

from .arguments import (ArgumentParser, default_domain_id, domain_id_argument, MAX_DOMAIN_ID,
                        number_argument, print_error, run_program, UsageError)
from .child_processes import stop_child

__all__ = ['add_flight_arguments', 'build_parser', 'flight_scenario', 'main',
           'record_topics_value']

PROG = 'eha_flight'


def add_flight_arguments(parser) -> None:
    """Add ``--scenario``, ``--config`` and ``--duration``, which the flight programs share."""
    from ..sim.config_files import flight_scenario_names  # no model kernels for --help
    parser.add_argument('--scenario', default='bank_doublet', metavar='NAME|PATH',
                        help='the flight scenario: one of %s, or a YAML path (default '
                             'bank_doublet)' % ', '.join(flight_scenario_names()))
    parser.add_argument('--config', default='', metavar='NAME|PATH',
                        help="a flight params file instead of the scenario's (config/flight)")
    parser.add_argument('--duration', type=number_argument, metavar='S',
                        help="fly this long [s] instead of the scenario's duration_s")


def flight_scenario(options, needs_jsbsim: bool = True):
    """Return the scenario the options name (``--duration`` applied).

    :raises JsbsimMissing: (first) with ``needs_jsbsim``, when jsbsim is not installed.
    :raises FlightConfigError: a bad scenario or flight params file.
    :raises UsageError: a duration out of range.
    """
    if needs_jsbsim:
        from ..flight.aircraft import import_jsbsim
        import_jsbsim()
    from ..flight.scenario import load_flight_scenario
    scenario = load_flight_scenario(options.scenario, options.config)
    if options.duration is not None:
        if not 0.0 < options.duration <= 3600.0:
            raise UsageError(f'--duration: must be in (0, 3600] s (got {options.duration:g})')
        scenario.duration_s = options.duration
    return scenario


def build_parser() -> ArgumentParser:
    """Return the argument parser of ``eha_flight``."""
    parser = ArgumentParser(prog=PROG, description=__doc__.split('\n')[0])
    add_flight_arguments(parser)
    parser.add_argument('--offline', action='store_true',
                        help='fly the loop in one process, without ROS')
    parser.add_argument('--real-time', action='store_true',
                        help='the three nodes on their own clocks, the FDM at its own rate '
                             '(default: lock-step on /clock, owned by the FDM)')
    parser.add_argument('--out', default=os.path.join('out', 'flight'), metavar='DIR',
                        help="where the node's run (a bag directory) and the plot go "
                             '(default out/flight)')
    parser.add_argument('--domain-id', type=domain_id_argument, default=default_domain_id(),
                        help='the private ROS domain of the flight, in [0, %d] (default '
                             'from the pid)' % MAX_DOMAIN_ID)
    return parser


def main(args: Optional[Sequence[str]] = None) -> int:
    """Fly the scenario; return 0, 1 if the run failed its checks, 2 for a bad start-up.

    Ctrl-C: ``interrupted``, 2 (``arguments.run_program``).
    """
    return run_program(PROG, _main, args)


def _main(args):
    try:
        options = build_parser().parse_args(args)
        if options.offline and options.real_time:
            raise UsageError('--real-time is for the ROS loop, not --offline')
        scenario = flight_scenario(options)
        from ..flight.aircraft import Aircraft
        real_time = options.real_time and not options.offline
        aircraft = Aircraft(scenario.config,
                            dt=1.0 / scenario.config.fdm_rate_hz if real_time else None)
    except (UsageError, ValueError, RuntimeError, OSError) as error:
        # UsageError, FlightConfigError (a ValueError), JsbsimMissing (a RuntimeError)
        print_error(PROG, error)
        return 2
    try:
        if options.offline:
            return _offline(options, scenario, aircraft)
        return _ros(options, scenario, aircraft)
    finally:
        aircraft.close()


def _header(scenario, how):
    config = scenario.config
    print(f'scenario {scenario.name}: {scenario.description}')
    print(f'  aircraft {config.aircraft} ({config.name}), {len(config.actuator_names)} '
          f'actuators, {scenario.steps()} steps at {config.rate_hz:g} Hz, {how}')


def _offline(options, scenario, aircraft) -> int:
    """Fly offline; summarize; plot. ``aircraft``: the scenario's, trimmed."""
    from ..flight.loop import fly
    _header(scenario, 'offline')
    run = fly(scenario, aircraft)
    print(f'  flown in {run.wall_time_s:.2f} s: '
          f'{scenario.duration_s / run.wall_time_s:.1f} model s per wall s')
    _report(options, scenario, run)
    return 0


def _report(options, scenario, run) -> None:
    """Print the summary and the faults' effects (against an offline healthy twin); plot."""
    from ..flight.loop import fly
    from ..flight.report import fault_effects, format_effects, format_summary, plot_flight
    for line in format_summary(run):
        print(line)
    healthy = None
    if scenario.faults:
        healthy = fly(scenario.healthy())
        for line in format_effects(fault_effects(run, healthy)):
            print(line)
    os.makedirs(options.out, exist_ok=True)
    plot = os.path.join(options.out, scenario.name + '.png')
    plot_flight(plot, run, healthy, f'{scenario.name}: {scenario.description}')
    print(f'  plot: {plot}')


def record_topics_value() -> str:
    """Return the node's ``record_topics`` of a flight, as a ``-p`` value (quoted YAML).

    The FDM's aircraft state and the autopilot's references and status
    (``fdm_node.RECORDED_TOPICS``), so that the node's bag holds the whole flight.
    """
    from ..ros.fdm_node import RECORDED_TOPICS
    return '[' + ', '.join(f'"/{topic}:{msg_type}"' for topic, msg_type
                           in RECORDED_TOPICS) + ']'


def _run_dirs(directory):
    """Return the bag directories (the node's runs) in ``directory``."""
    if not os.path.isdir(directory):
        return set()
    return {os.path.join(directory, name) for name in os.listdir(directory)
            if os.path.isdir(os.path.join(directory, name))}


def _ros(options, scenario, aircraft) -> int:
    """Fly with eha_node, eha_autopilot and the FDM node; summarize; replay the actuators."""
    from ..ros.fdm_node import FdmNode
    config = scenario.config
    os.environ['ROS_DOMAIN_ID'] = str(options.domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    lock_step = not options.real_time
    _header(scenario, 'eha_node + eha_autopilot + eha_fdm, '
            + ('lock-step on /clock' if lock_step else 'real time'))
    os.makedirs(options.out, exist_ok=True)
    before = _run_dirs(options.out)
    flight = ['--scenario', options.scenario, '--config', options.config or config.path]
    if options.duration is not None:
        flight += ['--duration', repr(options.duration)]
    # In lock-step the autopilot waits at every law step for the node's acknowledgement
    # of its commands: under use_sim_time the node's readers answer a heartbeat at once
    # (its own DDS profile, ros/input_process).
    node = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.node', '--ros-args',
                             '--params-file', config.actuators_file,
                             '-p', f'use_sim_time:={str(lock_step).lower()}',
                             '-p', f'record_dir:={options.out}',
                             '-p', f'record_topics:={record_topics_value()}'])
    autopilot = subprocess.Popen([sys.executable, '-m', 'eha_ros.cli.autopilot', *flight]
                                 + ([] if lock_step else ['--real-time']))
    fdm = None
    try:
        fdm = FdmNode(scenario, aircraft, lock_step=lock_step, recorded=True)
        run = fdm.fly_lock_step() if lock_step else fdm.fly_real_time()
        timing = fdm.node_timing
    except (TimeoutError, RuntimeError) as error:
        print_error(PROG, error)
        return 1
    finally:
        if fdm is not None:
            fdm.close()
        statuses = (stop_child(autopilot), stop_child(node))
    print(f'  flown in {run.wall_time_s:.2f} s: {len(run.t) * run.dt / run.wall_time_s:.2f} '
          f'model s per wall s; eha_autopilot exit {statuses[0]}, eha_node exit {statuses[1]}')
    print('  late ticks of eha_node: ' + ('no timing report seen' if timing is None else
                                          f'{timing[0]} by its last report ({timing[1]} steps)'))
    recorded = sorted(_run_dirs(options.out) - before)
    if len(recorded) != 1:
        print(f'{PROG}: expected one new run in {options.out}, found {recorded}',
              file=sys.stderr)
        return 1
    late = _from_recording(run, recorded[0], lock_step)
    _report(options, scenario, run)
    if lock_step:
        print('  inputs: every joint_loads and joint_commands message reached the node before '
              'the step it was stamped for' if not late else
              f'  inputs: {late} message(s) reached the node after the step they were for')
    from .replay import main as replay
    print(f'  run: {recorded[0]}; eha_replay re-runs the actuators through the model:')
    sys.stdout.flush()
    replayed = replay([recorded[0]])
    return 1 if replayed or any(statuses) or late else 0


def _from_recording(run, path, lock_step) -> int:
    """Fill ``run.true_angle`` from the node's recording; return the inputs taken late.

    In lock-step each ``joint_loads`` and ``joint_commands`` message is stamped with the
    time of the step it is for, and the node must have taken it before running that step
    (its recorded ``steps_done`` is the step's index). In real time the angles stay the
    reported ones and nothing is checked (0).
    """
    from ..recording.cdr import decode_joint_state_fields
    from ..recording.run_file import read_run
    from ..ros.fdm_node import ORIGIN_NS
    if not lock_step:
        run.true_angle[:] = run.angle
        return 0
    recording = read_run(path)
    steps = recording.output_steps
    keep = (steps >= 1) & (steps <= len(run.t))
    for i, name in enumerate(run.names):
        run.true_angle[steps[keep] - 1, i] = recording.outputs[f'{name}/angle'][keep]
    late = 0
    step_ns = round(1e9 * run.dt)
    for role in ('joint_loads', 'joint_commands'):
        stream = recording.inputs.get(role)
        for steps_done, data in zip(stream.steps_done, stream.data):
            stamp = decode_joint_state_fields(data)[0]
            late += (stamp - ORIGIN_NS) // step_ns != steps_done
    return int(late)


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
