"""Re-run a recorded run through the model, exactly or as a what-if.

The recorded inputs go through the recorded model (name, every actuator's parameters,
dt), all actuators stepped together as the node stepped them
(``model.fleet.ActuatorFleet``): every parameter change and every input from the step
the step table says it took effect, each input message applied by the function the node
applied it with (``input_messages.apply_input``: rejected values ignored as the node
ignored them). The steps between two events that need the fleet between two steps (a
parameter or fault change, a failed step, the command watchdog's deadline, and while
the watchdog is on each input) run in one compiled call (``ActuatorFleet.run``), their
inputs set row by row beforehand: the same steps, in the same order, as one call each.
A step in which the node's model refused every actuator (a failed step of the step
table) is not run: the node kept its state there, and so does the replay (the step has
no state: NaN). The node's resets and lifecycle transitions (``Run.events``) act where
the node did them, between the inputs taken before and after: a reset puts the actuators
back at their initial conditions (``model.reset``), a deactivation puts each in the
command watchdog's safe state. ``compare`` sets every recorded output beside the
replayed step it belongs to.
"""

from concurrent.futures import ThreadPoolExecutor
import time
from typing import Callable, Dict, List, Mapping, Optional, Tuple

import numba
import numpy as np

from .simulation import SimulationResult
from ..model.command_watchdog import arrival_steps_done, CommandWatchdog
from ..model.faults import HEALTHY
from ..model.fleet import ActuatorFleet
from ..model.outputs import OUTPUTS
from ..model.parameters import PARAMETER_INFO, ParameterError
from ..model.reset import reset_actuators
from ..recording.input_messages import apply_input, COMMAND, plain_values
from ..recording.run_format import Run
from ..recording.run_stream import iter_run

__all__ = ['BOOL_QUANTITIES', 'compare', 'fault_history', 'input_events', 'QUANTITIES',
           'Replay', 'Replayer', 'replay_run', 'StepRanges', 'Verification', 'verify_run']

# The quantities replayed and compared, in the outputs table's order.
QUANTITIES = tuple(row.name for row in OUTPUTS)
# Steps x actuators stepped per compiled call at most (the state after each is kept:
# about 450 bytes per actuator and step).
_BLOCK_VALUES = 1 << 16
BOOL_QUANTITIES = tuple(row.name for row in OUTPUTS if row.is_bool)
_ATTRIBUTES = {row.name: row.attribute for row in OUTPUTS}


class Replay:
    """A replayed run: per step and actuator the inputs used and the state after.

    ``command``, ``load`` and ``states[quantity]`` are arrays of shape (steps, actuators),
    row ``k`` of step ``run.first_step + k + 1``;
    ``rejected`` and ``undecodable`` are ``{input role: messages}``: inputs with a value
    the node rejected, and inputs recorded on their ``undecodable`` channel.
    """

    def __init__(self, run, model_name, fleet, wall_time_s, command, load, states,
                 rejected, undecodable):
        """Keep the arrays and the replayed ``fleet`` (its final state and parameters)."""
        self.run = run
        self.model_name = model_name
        self.fleet = fleet
        self.params = fleet.params
        self.dt = fleet.dt
        self.substeps = fleet.substeps
        self.wall_time_s = wall_time_s
        self.command = command
        self.load = load
        self.states = states
        self.rejected = rejected
        self.undecodable = undecodable

    def result(self, actuator: int = 0):
        """Return actuator ``actuator``'s replay as a ``sim.simulation.SimulationResult``."""
        steps = len(self.command)
        return SimulationResult(
            model=self.model_name, dt=self.dt, substeps=int(self.substeps[actuator]),
            wall_time_s=self.wall_time_s,
            t=(self.run.first_step + np.arange(steps) + 1.0) * self.dt,
            command=self.command[:, actuator], load_torque=self.load[:, actuator],
            **{q: values[:, actuator] for q, values in self.states.items()})


def _overridden(run, sets, overrides):
    """Return ``{actuator index: {parameter: value}}`` of ``--set``-style overrides.

    A physical parameter's own name applies to every actuator; ``<actuator>.<name>`` to
    one (a one-actuator run knows only the plain names).

    :raises ParameterError: naming an override that is no parameter of the run.
    """
    actuators = run.info.actuator_set()
    per_actuator = {i: {} for i in range(len(sets))}
    for name, value in overrides.items():
        i, physical = actuators.split_parameter(name)
        if i >= 0:
            per_actuator[i][physical] = value
        elif name in PARAMETER_INFO:
            for named in per_actuator.values():
                named[name] = value
        else:
            raise ParameterError(name, 'a physical parameter of the run, or '
                                 '<actuator>.<parameter> with an actuator of '
                                 + ', '.join(actuators.names), None)
    return per_actuator


class Replayer:
    """Re-runs a run window after window (``run_stream.iter_run``), its state carried on.

    The fleet, the command watchdog, the commands and loads in force, and the fault
    settings go from one window to the next as they went from one step to the next in
    the node, so replaying the windows one after another is replaying the run.
    """

    def __init__(self, run: Run, model_name: Optional[str] = None,
                 overrides: Optional[Mapping[str, float]] = None) -> None:
        """
        Set up the recorded model and parameters of ``run`` (its first window).

        :param model_name: another model (what-if); default the recorded one.
        :param overrides: ``{parameter: value}`` on top of the recorded parameters (and
            winning over recorded changes of the same name): ``static_friction_nm`` for
            every actuator, ``left_aileron.static_friction_nm`` for one.
        :raises ParameterError: if the overrides name no parameter of the run or make an
            invalid parameter set.
        """
        self.actuators = actuators = run.info.actuator_set()
        sets = list(actuators.parameter_sets(run.parameters))
        self.forced = _overridden(run, sets, dict(overrides or {}))
        sets = [params.replace(**self.forced[i]) if self.forced[i] else params
                for i, params in enumerate(sets)]
        self.model_name = model_name or run.info.model
        self.fleet = fleet = ActuatorFleet(self.model_name, sets, dt=run.info.dt_s)
        for i, injected in enumerate(actuators.fault_sets(run.parameters)):
            if injected != HEALTHY:
                fleet.set_faults(i, injected)
        self.watchdog = CommandWatchdog(
            len(sets), fleet.dt, float(run.parameters.get('command_timeout_s', 0.0)),
            run.parameters.get('on_command_loss', 'hold'))
        self.watchdog_config = (self.watchdog.timeout_s, self.watchdog.action)
        self.table = {topic.role: topic for topic in run.info.input_topic_table()}
        self.faults = list(fleet.faults)
        self.commands, self.loads = np.zeros(len(sets)), np.zeros(len(sets))

    def advance(self, run: Run) -> 'Replay':
        """Replay the window ``run`` (steps ``run.first_step + 1`` to ``run.steps``)."""
        return _WindowReplay(self, run).replay()


class _WindowReplay:
    """One window replayed by a :class:`Replayer`: its cursors and the rows it fills.

    ``k`` is the steps done (row ``k - first`` is model step ``k + 1``), ``ei`` the next
    input event, ``pi`` the next parameter change. :meth:`replay` goes step by step
    through what acts before each step, in the node's order (:meth:`apply_due`), then
    runs as many steps as it can in one compiled call (:meth:`run_block`).
    """

    def __init__(self, replayer, run):
        self.replayer, self.run = replayer, run
        self.fleet, self.watchdog = replayer.fleet, replayer.watchdog
        self.commands, self.loads = replayer.commands, replayer.loads
        n, self.first, self.steps = len(self.commands), run.first_step, run.steps
        self.n = n
        self.inputs = _Inputs(run, replayer.table, self.fleet.dt)
        self.event_steps = self.inputs.steps.tolist()
        # (steps done, {i: physical changes}, {i: fault changes}, node changes)
        self.changes = [(step, *replayer.actuators.split_changes(changed), changed)
                        for step, _, changed in run.parameter_changes]
        self.rejected = dict.fromkeys(run.inputs, 0)
        self.undecodable = {role: sum(stream.undecodable)
                            for role, stream in run.inputs.items()}
        self.failed = run.failed_steps  # sorted; step s is row s - 1 - first
        rows = self.steps - self.first
        self.command_used, self.load_used = np.empty((rows, n)), np.empty((rows, n))
        self.states = {q: np.zeros((rows, n), dtype=bool if q in BOOL_QUANTITIES else float)
                       for q in QUANTITIES}
        self.block = max(256, _BLOCK_VALUES // n)
        self.k, self.ei, self.pi, self.vi = self.first, 0, 0, 0

    def replay(self) -> 'Replay':
        """Replay every step of the window; return the :class:`Replay`."""
        began = time.perf_counter()
        while self.k < self.steps:
            self.apply_due()
            f = np.searchsorted(self.failed, self.k + 1)
            if f < len(self.failed) and self.failed[f] == self.k + 1:
                self.skip_failed_step()
            else:
                self.run_block(self.block_end(f))
        replayer = self.replayer
        return Replay(self.run, replayer.model_name, self.fleet, time.perf_counter() - began,
                      self.command_used, self.load_used, self.states, self.rejected,
                      self.undecodable)

    def apply_event(self, e):
        """Apply input event ``e`` as the node applied it (``apply_input``)."""
        role, data = self.inputs.role_and_data(e)
        topic = self.replayer.table[role]
        result = apply_input(topic, data, self.replayer.actuators.index,
                             self.commands if topic.quantity == COMMAND else self.loads)
        if result.rejected:
            self.rejected[role] += 1
        if topic.quantity == COMMAND and result.actuators:
            self.watchdog.commanded(result.actuators, int(self.inputs.arrivals[e]), self.fleet,
                                    self.commands, int(self.event_steps[e]))

    def apply_due(self):
        """Apply what acts before step ``k + 1``, in the node's order.

        The inputs, the parameter and fault changes, the watchdog.
        """
        k, event_steps, events = self.k, self.event_steps, self.run.events
        while True:
            due = self.vi < len(events) and events[self.vi][0] <= k
            before = events[self.vi][3] if due else len(event_steps)
            while self.ei < before and event_steps[self.ei] <= k:
                self.apply_event(self.ei)
                self.ei += 1
            if not due:
                break
            self.apply_node_event(events[self.vi][1])
            self.vi += 1
        while self.pi < len(self.changes) and self.changes[self.pi][0] <= k:
            self.apply_change(*self.changes[self.pi][1:])
            self.pi += 1
        self.watchdog.before_step(k, self.commands, self.fleet)

    def apply_node_event(self, kind):
        """Apply a reset or lifecycle transition of the node (``Run.events``).

        An activation changes nothing in the model: the node took no input while inactive.
        """
        if kind == 'reset':
            reset_actuators(self.fleet, self.watchdog, self.commands, self.loads)
        elif kind == 'deactivate':
            self.watchdog.engage_all(self.commands, self.fleet)

    def apply_change(self, physical, injected, changed):
        """Apply one recorded parameter change (the ``--set`` overrides still win)."""
        fleet, watchdog, replayer = self.fleet, self.watchdog, self.replayer
        for i, named in physical.items():
            fleet.set_params(i, fleet.params[i].replace(**{**named, **replayer.forced[i]}))
        for i, named in injected.items():
            replayer.faults[i] = replayer.faults[i].replace(**named)
            watchdog.set_faults(fleet, i, replayer.faults[i])
        if 'command_timeout_s' in changed or 'on_command_loss' in changed:
            replayer.watchdog_config = (
                changed.get('command_timeout_s', replayer.watchdog_config[0]),
                changed.get('on_command_loss', replayer.watchdog_config[1]))
            watchdog.configure(*replayer.watchdog_config)

    def skip_failed_step(self):
        """Step ``k + 1`` failed in the node: it keeps its state, the step has none."""
        row = self.k - self.first
        self.command_used[row], self.load_used[row] = self.commands, self.loads
        for column in self.states.values():
            column[row] = np.nan
        self.fleet.steps += 1
        self.k += 1

    def block_end(self, f):
        """Return the end of the steps from ``k + 1`` on that one compiled call runs.

        Up to the next thing that needs the fleet between two steps: a change, the
        failed step ``failed[f]``, the watchdog (its next deadline, and each input while
        it is on: a command resets it). Inputs alone only set the rows.
        """
        k, watchdog = self.k, self.watchdog
        end = min(self.steps, k + self.block)
        if self.pi < len(self.changes):
            end = min(end, self.changes[self.pi][0])
        if self.vi < len(self.run.events):
            end = min(end, self.run.events[self.vi][0])
        if f < len(self.failed):
            end = min(end, int(self.failed[f]) - 1)
        due = watchdog.next_due()
        if due is not None:
            end = min(end, max(due, k + 1))
        if (due is not None or watchdog.engaged.any()) and self.ei < len(self.event_steps):
            end = min(end, max(self.event_steps[self.ei], k + 1))
        return end

    def hold_inputs(self, end):
        """Apply the inputs before step ``end + 1``, each row holding the inputs in force."""
        inputs, event_steps, first = self.inputs, self.event_steps, self.first
        row = self.k
        while self.ei < len(event_steps) and event_steps[self.ei] < end:
            stop = inputs.run_end(self.ei, end)  # the plain inputs from ei on, in one call
            if stop > self.ei:
                row = _hold_inputs(self.command_used, self.load_used, self.commands,
                                   self.loads, self.watchdog.last_command, inputs.steps,
                                   inputs.arrivals, inputs.actuators, inputs.values,
                                   inputs.commands, self.ei, stop, row, first)
                self.ei = stop
                continue
            self.command_used[row - first:event_steps[self.ei] - first] = self.commands
            self.load_used[row - first:event_steps[self.ei] - first] = self.loads
            row = event_steps[self.ei]
            self.apply_event(self.ei)
            self.ei += 1
        self.command_used[row - first:end - first] = self.commands
        self.load_used[row - first:end - first] = self.loads

    def run_block(self, end):
        """Run steps ``k + 1`` to ``end`` in one compiled call and keep their states."""
        self.hold_inputs(end)
        rows = slice(self.k - self.first, end - self.first)
        after = self.fleet.run(self.command_used[rows], self.load_used[rows])
        for q in QUANTITIES:
            self.states[q][rows] = getattr(after, _ATTRIBUTES[q])
        refused = np.flatnonzero(after.failed_count == self.n)  # every actuator kept its state
        for column in self.states.values():
            column[self.k - self.first + refused] = np.nan
        self.k = end


class _Inputs:
    """The inputs of a window in the node's order (``input_events``), as arrays.

    ``steps`` (steps done when taken), ``arrivals`` (steps done when they arrived: the
    watchdog's count), ``actuators``, ``values`` and ``commands`` (a
    command, not a load) per event, the last three for the plain ones (``plain_values``),
    which replay holds at once; ``role_and_data(e)`` for the others; ``run_end(e, end)``
    is where the run of plain events from event ``e`` on that acts before step
    ``end + 1`` ends.
    """

    def __init__(self, run, table, dt):
        streams = run.inputs
        topics = [table[role] for role in streams]
        lengths = [len(stream.data) for stream in streams.values()]
        found = [plain_values(topic, stream.data)
                 for topic, stream in zip(topics, streams.values())]
        self.order, steps = _input_order(streams)
        order = self.order
        ages = _joined([stream.age_ns or [0] * len(stream.data)
                        for stream in streams.values()])
        # The steps done when each arrived: what the watchdog counts from.
        self.arrivals = arrival_steps_done(steps, ages, dt)[order]
        self.role_names = list(streams)
        self.roles = np.repeat(np.arange(len(streams)), lengths)
        self.data = [data for stream in streams.values() for data in stream.data]
        self.steps = steps[order]
        self.actuators = np.repeat(np.array([topic.actuator for topic in topics], np.int64),
                                   lengths)[order]
        self.commands = np.repeat(np.array([topic.quantity == COMMAND for topic in topics],
                                           np.bool_), lengths)[order]
        self.values = np.concatenate([values for _, values in found] + [np.zeros(0)])[order]
        plain = np.concatenate([plain for plain, _ in found] + [np.zeros(0, np.bool_)])[order]
        self._not_plain = np.append(np.flatnonzero(~plain), len(plain))

    def role_and_data(self, e):
        """Return event ``e``'s role and payload."""
        k = int(self.order[e])
        return self.role_names[self.roles[k]], self.data[k]

    def run_end(self, e, end):
        """Return the end of the plain events from ``e`` on with steps before ``end``."""
        other = int(self._not_plain[np.searchsorted(self._not_plain, e)])
        return min(other, int(np.searchsorted(self.steps, end)))


@numba.njit(cache=True)
def _hold_inputs(command_used, load_used, commands, loads, last_command, steps, arrivals,
                 actuators, values, is_command, first_event, stop, row,
                 first):  # pragma: no cover
    """Apply plain events ``first_event`` to ``stop``, holding the inputs in the rows.

    What the Python loop does event by event: the rows before an event's step keep the
    inputs in force, then the event sets its actuator's command (noted as the watchdog's
    last command, at its arrival) or load. Returns the row (steps done) of the last event.
    """
    for e in range(first_event, stop):
        step = steps[e]
        for r in range(row - first, step - first):
            command_used[r, :] = commands
            load_used[r, :] = loads
        row = step
        i = actuators[e]
        if is_command[e]:
            commands[i] = values[e]
            last_command[i] = max(last_command[i], arrivals[e])
        else:
            loads[i] = values[e]
    return row


def replay_run(run: Run, model_name: Optional[str] = None,
               overrides: Optional[Mapping[str, float]] = None) -> 'Replay':
    """
    Re-run ``run`` (a ``run_file.Run``: a whole run or a first window); return a ``Replay``.

    ``model_name`` and ``overrides`` as :class:`Replayer` takes them.

    :raises ParameterError: if the overrides name no parameter of the run or make an
        invalid parameter set.
    """
    return Replayer(run, model_name, overrides).advance(run)


def compare(replay: Replay) -> Dict[str, Tuple[float, int]]:
    """Return ``{output key: (max |replayed - recorded|, outputs that differ)}``."""
    run = replay.run
    actuators = run.info.actuator_set()
    index = run.output_steps - 1 - run.first_step
    report = {}
    for i in range(len(actuators)):
        for quantity in QUANTITIES:
            key = actuators.key(i, quantity)
            if key not in run.outputs:
                continue  # an output the recording's table did not have
            recorded = run.outputs[key]
            replayed = replay.states[quantity][index, i]
            if quantity in BOOL_QUANTITIES:
                differ = recorded != replayed
                deviation = float(np.count_nonzero(differ) > 0)
            else:
                same = (recorded == replayed) | (np.isnan(recorded) & np.isnan(replayed))
                differ = ~same
                deviation = float(np.max(np.abs(recorded - replayed), initial=0.0))
            report[key] = (deviation, int(np.count_nonzero(differ)))
    return report


class StepRanges:
    """Increasing step numbers as runs of consecutive steps, the first ``limit`` kept.

    ``count``: the steps; ``runs``: the number of runs; ``shown``: the first ``limit``
    runs ``[first, last]``; ``last``: the last run. Bounded memory, however many steps.
    """

    def __init__(self, limit: int = 4) -> None:
        """Start empty."""
        self.limit, self.count, self.runs = limit, 0, 0
        self.shown: List[List[int]] = []
        self.last: Optional[List[int]] = None

    def add(self, steps: np.ndarray) -> None:
        """Add ``steps`` (increasing, after every step added so far)."""
        if not len(steps):
            return
        self.count += len(steps)
        breaks = np.flatnonzero(np.diff(steps) != 1)
        firsts = np.concatenate([steps[:1], steps[breaks + 1]]).tolist()
        lasts = np.concatenate([steps[breaks], steps[-1:]]).tolist()
        for first, last in zip(firsts, lasts):
            if self.last is not None and first == self.last[1] + 1:
                self.last[1] = last
            else:
                self.runs += 1
                self.last = [first, last]
                if self.runs <= self.limit:
                    self.shown.append(self.last)


class Verification:
    """A run replayed window by window (:func:`verify_run`): what the windows gave in all.

    ``run``: the last window (the run's identity, ``steps``, ``complete``, ``closed``,
    ``node_steps``, ``relocated``); ``model_name``, ``substeps``, ``dt``: the replay's;
    ``output_steps`` and ``failed_steps``: :class:`StepRanges`; ``inputs``, ``rejected``,
    ``undecodable``: ``{input role: messages}``; ``parameter_changes``: every recorded
    change (as ``Run.parameter_changes``); ``events``: every reset and lifecycle
    transition (as ``Run.events``); ``report``: ``{output key: (max |replayed -
    recorded|, outputs that differ)}`` (as :func:`compare`); ``disagreements`` as
    ``Run.disagreements``; ``wall_time_s``: the replay's stepping time (the windows' own),
    ``total_s``: the whole verification's wall time, reading the file and stepping (which
    overlap); ``windows``: how many.
    """

    def __init__(self) -> None:
        """Start with nothing replayed."""
        self.run: Optional[Run] = None
        self.model_name, self.substeps, self.dt = '', [], 0.0
        self.output_steps, self.failed_steps = StepRanges(), StepRanges()
        self.inputs: Dict[str, int] = {}
        self.rejected: Dict[str, int] = {}
        self.undecodable: Dict[str, int] = {}
        self.parameter_changes: list = []
        self.events: list = []
        self.report: Dict[str, Tuple[float, int]] = {}
        self.disagreements: Dict[str, int] = {}
        self.wall_time_s = self.total_s = 0.0
        self.windows = 0

    def add(self, replay: Replay) -> None:
        """Add one window's replay."""
        run = self.run = replay.run
        self.model_name, self.substeps, self.dt = replay.model_name, replay.substeps, replay.dt
        self.output_steps.add(run.output_steps)
        self.failed_steps.add(run.failed_steps)
        for role, stream in run.inputs.items():
            self.inputs[role] = self.inputs.get(role, 0) + len(stream.data)
            self.rejected[role] = self.rejected.get(role, 0) + replay.rejected[role]
            self.undecodable[role] = self.undecodable.get(role, 0) + replay.undecodable[role]
        self.parameter_changes.extend(run.parameter_changes)
        self.events.extend(run.events)
        for key, (deviation, count) in compare(replay).items():
            worst, total = self.report.get(key, (0.0, 0))
            self.report[key] = (max(worst, deviation), total + count)
        for key, count in run.disagreements.items():
            self.disagreements[key] = self.disagreements.get(key, 0) + count
        self.wall_time_s += replay.wall_time_s
        self.windows += 1


def verify_run(path, model_name: Optional[str] = None,
               overrides: Optional[Mapping[str, float]] = None,
               window_steps: Optional[int] = None,
               on_window: Optional[Callable[[Replay], None]] = None
               ) -> Tuple[Verification, Replay]:
    """
    Replay the run at ``path`` window by window as it is read; return what it gave.

    ``window_steps``: the steps per window (``run_stream.iter_run``; default: the run in one
    window); memory is bounded by a window whatever the run's length. ``on_window`` is
    called with each window's :class:`Replay`, in order (an export written as it goes).
    Returns the :class:`Verification` and the last window's :class:`Replay` (with one
    window: the whole run's). ``model_name`` and ``overrides`` as :class:`Replayer` takes
    them.

    :raises RunFileError: as ``run_file.read_run``.
    :raises ParameterError: as :class:`Replayer`.
    """
    verification, replayer, replay, stepped = Verification(), None, None, None
    began = time.perf_counter()
    # One window is replayed in a thread while the next is read: the kernels release the
    # GIL, so on two cores the stepping and the reading overlap. The windows are replayed
    # and added up one after another, in order.
    with ThreadPoolExecutor(1, thread_name_prefix='replay') as stepping:
        for window in iter_run(path, window_steps):
            if replayer is None:
                replayer = Replayer(window, model_name, overrides)
            if stepped is not None:
                replay = _added(stepped.result(), verification, on_window)
            stepped = stepping.submit(replayer.advance, window)
        if stepped is not None:
            replay = _added(stepped.result(), verification, on_window)
    verification.total_s = time.perf_counter() - began
    return verification, replay


def _added(replay, verification, on_window):
    verification.add(replay)
    if on_window is not None:
        on_window(replay)
    return replay


def fault_history(run: Run, parameter_changes: Optional[list] = None
                  ) -> List[Tuple[int, str, Dict[str, object]]]:
    """Return the faults a run had: ``[(steps done, actuator, {fault: value})]``.

    The faults injected at the start (steps done 0; healthy actuators left out), then
    every recorded change of a fault parameter, at the step count it took effect after
    (the actuator's name; empty for a node's only actuator). ``parameter_changes``:
    the changes, when not ``run``'s own (a window's: ``Verification.parameter_changes``).
    """
    actuators = run.info.actuator_set()
    history = []
    for i, injected in enumerate(actuators.fault_sets(run.parameters)):
        active = {name: getattr(injected, name) for name in injected.active()}
        if active:
            history.append((0, actuators.label(i), active))
    for step, _, changed in (run.parameter_changes if parameter_changes is None
                             else parameter_changes):
        history.extend((step, actuators.label(i), faults)
                       for i, faults in actuators.split_changes(changed)[1].items())
    return history


def input_events(run: Run) -> List[tuple]:
    """Return ``[(steps_done, receive_time_ns, role, data)]`` of the inputs, in order.

    In the order the node took them: by step, then receive time (the node stamps each
    message as it takes it), then the input table's order.
    """
    order, _ = _input_order(run.inputs)
    events = [(step, time_ns, role, data) for role, stream in run.inputs.items()
              for step, time_ns, data in zip(
                  stream.steps_done, stream.receive_time_ns, stream.data)]
    return [events[k] for k in order.tolist()]


def _input_order(streams):
    """Return ``(order, steps)``: the order of ``input_events``, and the steps it sorts.

    Both of ``streams``' messages taken one role after another.
    """
    steps = _joined([stream.steps_done for stream in streams.values()])
    times = _joined([stream.receive_time_ns for stream in streams.values()])
    return np.lexsort((np.arange(len(steps)), times, steps)), steps


def _joined(lists):
    return np.concatenate([np.asarray(values, np.int64) for values in lists] +
                          [np.zeros(0, np.int64)])
