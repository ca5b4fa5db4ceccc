"""Re-run a recorded run through the model, exactly or as a what-if.

The recorded inputs go through the recorded model (name, parameters, dt, sub-steps) step
by step: every parameter change and every input from the step the step table says it took
effect, rejected (non-finite, undecodable) inputs ignored as the node ignores them. A
step the node's model refused (a failed step of the step table) is not run: the node kept
its state there, and so does the replay (the step has no state: NaN). ``compare`` sets
every recorded output beside the replayed step it belongs to.
"""

import time
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

from .run_file import Run
from .. import make_model
from ..model.parameters import EhaParameters, PARAMETER_INFO
from ..outputs import OUTPUTS
from ..sim.simulation import SimulationResult

__all__ = ['BOOL_QUANTITIES', 'compare', 'input_events', 'QUANTITIES', 'Replay', 'replay_run']

# The quantities replayed and compared, in the outputs table's order.
QUANTITIES = tuple(row.name for row in OUTPUTS)
BOOL_QUANTITIES = tuple(row.name for row in OUTPUTS if row.is_bool)
_ATTRIBUTES = tuple(row.attribute for row in OUTPUTS)


def _events(stream):
    """Return ``[(steps_done, value)]`` of the accepted messages of an input stream."""
    return [(step, value) for step, value in zip(stream.steps_done, stream.values())
            if value is not None]


class Replay:
    """A replayed run: per step (1..steps) the inputs used and the state after it."""

    def __init__(self, run, model_name, params, dt, substeps, wall_time_s, command,
                 load, states, rejected, undecodable=None):
        """Keep the arrays; ``states`` is ``{quantity: array}``.

        ``rejected`` and ``undecodable`` are ``{input role: count}``: inputs the node
        rejected, and inputs recorded on their ``undecodable`` channel.
        """
        self.run = run
        self.model_name = model_name
        self.params = params
        self.dt = dt
        self.substeps = substeps
        self.wall_time_s = wall_time_s
        self.command = command
        self.load = load
        self.states = states
        self.rejected = rejected
        self.undecodable = undecodable or {'command': 0, 'load_torque': 0}

    def result(self):
        """Return the replay as an ``eha_ros.sim.simulation.SimulationResult``."""
        steps = len(self.command)
        return SimulationResult(
            model=self.model_name, dt=self.dt, substeps=self.substeps,
            wall_time_s=self.wall_time_s, t=(np.arange(steps) + 1.0) * self.dt,
            command=self.command, load_torque=self.load, **self.states)


def replay_run(run: Run, model_name: Optional[str] = None,
               overrides: Optional[Mapping[str, float]] = None) -> 'Replay':
    """
    Re-run ``run`` (a ``run_file.Run``) step by step; return a :class:`Replay`.

    :param model_name: another model (what-if); default the recorded one.
    :param overrides: ``{parameter: value}`` on top of the recorded parameters.
    :raises ParameterError: if the overrides make an invalid parameter set.
    """
    overrides = dict(overrides or {})
    start = run.parameters
    params = EhaParameters(**{name: start[name] for name in PARAMETER_INFO})
    if overrides:
        params = params.replace(**overrides)
    model_name = model_name or run.info.model
    model = make_model(model_name, params, run.info.dt_s)
    steps = run.steps
    commands = _events(run.inputs['command'])
    loads = _events(run.inputs['load_torque'])
    changes = [(step, {name: value for name, value in changed.items()
                       if name in PARAMETER_INFO})
               for step, _, changed in run.parameter_changes]
    rejected = {name: len(run.inputs[name].data) - len(events)
                for name, events in (('command', commands), ('load_torque', loads))}
    undecodable = {name: sum(run.inputs[name].undecodable) for name in rejected}
    failed = set(run.failed_steps.tolist())
    command_used = np.empty(steps)
    load_used = np.empty(steps)
    states = {q: np.zeros(steps, dtype=bool if q in BOOL_QUANTITIES else float)
              for q in QUANTITIES}
    columns = [states[q] for q in QUANTITIES]
    command = load = 0.0
    ci = li = pi = 0
    step_model = model.step
    began = time.perf_counter()
    for k in range(steps):  # model step k + 1, after k steps done
        while ci < len(commands) and commands[ci][0] <= k:
            command = commands[ci][1]
            ci += 1
        while li < len(loads) and loads[li][0] <= k:
            load = loads[li][1]
            li += 1
        while pi < len(changes) and changes[pi][0] <= k:
            if changes[pi][1]:
                model.params = model.params.replace(**{**changes[pi][1], **overrides})
            pi += 1
        command_used[k] = command
        load_used[k] = load
        if failed and k + 1 in failed:
            for column in columns:
                column[k] = np.nan
            continue
        try:
            s = step_model(command, load)
        except FloatingPointError:
            for column in columns:
                column[k] = np.nan
            continue
        for column, attribute in zip(columns, _ATTRIBUTES):
            column[k] = getattr(s, attribute)
    wall_time_s = time.perf_counter() - began
    return Replay(run, model_name, model.params, model.dt, getattr(model, 'substeps', 1),
                  wall_time_s, command_used, load_used, states, rejected, undecodable)


def compare(replay: Replay) -> Dict[str, Tuple[float, int]]:
    """Return ``{quantity: (max |replayed - recorded|, outputs that differ)}``."""
    run = replay.run
    index = run.output_steps - 1
    report = {}
    for quantity in QUANTITIES:
        if quantity not in run.outputs:
            continue  # an output the recording's table did not have
        recorded = run.outputs[quantity]
        replayed = replay.states[quantity][index]
        if quantity in BOOL_QUANTITIES:
            differ = recorded != replayed
            deviation = float(np.count_nonzero(differ) > 0)
        else:
            same = (recorded == replayed) | (np.isnan(recorded) & np.isnan(replayed))
            differ = ~same
            deviation = float(np.max(np.abs(recorded - replayed), initial=0.0))
        report[quantity] = (deviation, int(np.count_nonzero(differ)))
    return report


def input_events(run: Run) -> List[tuple]:
    """Return ``[(steps_done, receive_time_ns, role, data)]`` of the inputs, in order."""
    events = [(step, time_ns, role, data) for role, stream in run.inputs.items()
              for step, time_ns, data in zip(
                  stream.steps_done, stream.receive_time_ns, stream.data)]
    return sorted(events, key=lambda event: (event[0], event[1]))
