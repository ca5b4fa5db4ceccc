"""Offline simulation: run one actuator model over command and load profiles.

Time convention (zero-order hold, one row per step, no initial row). Step ``k``
(k = 0 .. steps-1) starts at ``k*dt``: the command Com and load TLD are the profiles'
values at ``k*dt``, held over the step. Row ``k`` reports those inputs, the time at the
END of the step ``t = (k+1)*dt`` and the state after the step. The initial state (at
rest at 0 rad, t = 0) is not a row, so a run of ``duration_s`` has exactly
``steps = round(duration_s/dt)`` rows and its last row is at ``t = steps*dt``.
"""

from dataclasses import dataclass, make_dataclass
import math
from operator import attrgetter
import time
from typing import Dict, Optional, TYPE_CHECKING

import numpy as np

from .profiles import Profile
from ..model.outputs import OUTPUTS

if TYPE_CHECKING:  # the model is not imported here: it is handed in
    from .fault_schedule import FaultSchedule
    from ..model.actuator import ActuatorModel

__all__ = ['BYTES_PER_ACTUATOR_STEP', 'BYTES_PER_STEP', 'CSV_COLUMNS', 'CSV_HEADER', 'CSV_OUTPUTS',
           'MAX_RUN_BYTES', 'MAX_STEPS', 'RunMetrics', 'SETTLE_BAND', 'SimulationResult',
           'run_metrics', 'simulate', 'step_count']

# The CSV's fixed outputs, in their columns (4 to 11), so a reader by column index finds
# them; the other CSV outputs of the table (the measured angle) follow them.
_FIRST_CSV_OUTPUTS = ('angle', 'velocity', 'motor_torque', 'friction_torque', 'stuck',
                      'spool_position', 'pressure', 'current')
# The outputs of the outputs table (``eha_ros.outputs``) marked for the CSV, in CSV order.
CSV_OUTPUTS = tuple(name for name in _FIRST_CSV_OUTPUTS if any(
    row.name == name and row.csv for row in OUTPUTS)) + tuple(
    row.name for row in OUTPUTS if row.csv and row.name not in _FIRST_CSV_OUTPUTS)
# The CSV's columns, in order, all SI: t [s], command [rad], load_torque [N*m], then the
# outputs ``CSV_OUTPUTS``.
CSV_COLUMNS = ('t', 'command', 'load_torque') + CSV_OUTPUTS
CSV_HEADER = ','.join(CSV_COLUMNS) + '\n'
# The outputs recorded per step (every row of the table) and the state attribute of each.
_STATE_FIELDS = tuple(row.name for row in OUTPUTS)
_BOOL_FIELDS = tuple(row.name for row in OUTPUTS if row.is_bool)
_READ_STATE = attrgetter(*(row.attribute for row in OUTPUTS))
# The memory a run may take [bytes], and what it takes per step: ``simulate`` holds each
# step's inputs and outputs as Python objects (about 0.5 kB) until it packs them into
# arrays; a fleet run (``fleet_simulation``) writes each actuator's step into arrays (12
# quantities of 8 bytes, with room). ``step_count`` refuses a run above the limit.
MAX_RUN_BYTES = 2 ** 30
BYTES_PER_STEP = 512
BYTES_PER_ACTUATOR_STEP = 128
# The most steps of a run of one actuator.
MAX_STEPS = MAX_RUN_BYTES // BYTES_PER_STEP
# Settling band: a fraction of the step amplitude.
SETTLE_BAND = 0.02


def step_count(duration_s: float, dt: float, fleet_size: int = 0) -> int:
    """Return the number of steps (CSV rows) of a run: round(duration_s/dt), at least 1.

    ``fleet_size``: the actuators of a fleet run (0: ``simulate``, one actuator).
    Raise ``ValueError`` when the duration is not finite and positive, when it is shorter
    than half a step, or when the run's arrays would exceed ``MAX_RUN_BYTES``.
    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f'duration: must be a finite time > 0 s (got {duration_s!r})')
    steps = round(duration_s / dt)
    if steps < 1:
        raise ValueError(f'duration: {duration_s!r} s is shorter than one step of {dt!r} s')
    per_step = fleet_size * BYTES_PER_ACTUATOR_STEP if fleet_size else BYTES_PER_STEP
    if steps * per_step > MAX_RUN_BYTES:
        most = MAX_RUN_BYTES // per_step
        actuators = f' of {fleet_size} actuators' if fleet_size else ''
        raise ValueError(f'duration: {duration_s!r} s at dt {dt!r} s is {steps} steps{actuators}, '
                         f'about {steps * per_step / 2 ** 30:.3g} GiB; the limit is '
                         f'{MAX_RUN_BYTES / 2 ** 30:g} GiB, {most} steps '
                         f'({most * dt:.6g} s at this dt)')
    return steps


class RunTiming:
    """A run's length and cost from its ``t`` [s], ``dt`` [s] and ``wall_time_s`` [s]."""

    @property
    def steps(self) -> int:
        """Return the number of rows, one per model step."""
        return len(self.t)

    @property
    def duration_s(self) -> float:
        """Simulated time [s]: steps*dt."""
        return self.steps * self.dt

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time (inf if the clock did not advance)."""
        return self.duration_s / self.wall_time_s if self.wall_time_s > 0.0 else math.inf


@dataclass
class _RunRecord(RunTiming):
    """The fields of a ``SimulationResult`` before the outputs, and its methods."""

    model: str
    dt: float
    substeps: int
    wall_time_s: float
    t: np.ndarray
    command: np.ndarray
    load_torque: np.ndarray

    def arrays(self) -> Dict[str, np.ndarray]:
        """Return every per-step array (``t``, the inputs, the outputs) by field name."""
        return {name: values for name, values in vars(self).items()
                if isinstance(values, np.ndarray)}

    def write_csv(self, path: str) -> None:
        """Write the header and one row per step to ``path``.

        Floats are written with ``repr`` (shortest text that reads back bit-exactly), so
        equal runs give byte-identical files; flags (``stuck``) are written 0/1.
        """
        with open(path, 'w', encoding='ascii', newline='\n') as stream:
            stream.write(CSV_HEADER)
            self.write_csv_rows(stream)

    def write_csv_rows(self, stream) -> None:
        """Write the rows of :meth:`write_csv`, without the header, to the text ``stream``.

        A run written in parts (``eha_replay --csv`` writes a window at a time) gives the
        file :meth:`write_csv` gives for the whole.
        """
        columns = [getattr(self, name).astype(int if name in _BOOL_FIELDS else float).tolist()
                   for name in CSV_COLUMNS]
        stream.writelines(','.join(map(repr, row)) + '\n' for row in zip(*columns))


_RESULT_DOC = """One run's per-step record (numpy arrays, one element per step) and its cost.

    Arrays, SI units: ``t`` [s] (end of the step), ``command`` Com [rad] and
    ``load_torque`` TLD [N*m] (held over the step), then the state after the step, one
    array per row of the outputs table (``eha_ros.outputs``): ``angle`` theta [rad],
    ``velocity`` omega [rad/s], ``motor_torque`` T12 [N*m], ``friction_torque`` TFR
    [N*m], ``stuck`` and ``aiding`` (bool), ``spool_position`` XS [m], ``pressure`` P12
    [Pa], ``current`` Cor [A].
    Run facts: ``model`` (name), ``dt`` [s], ``steps``, ``substeps`` (second-order
    sub-steps per step, 1 for the first-order model), ``wall_time_s`` (the stepping loop
    only) and ``real_time_factor`` (simulated time / wall time; > 1 is faster than real
    time).
    """
# The outputs' fields come from the outputs table: a new output needs no change here.
SimulationResult = make_dataclass(
    'SimulationResult', [(name, np.ndarray) for name in _STATE_FIELDS], bases=(_RunRecord,),
    namespace={'__module__': __name__, '__doc__': _RESULT_DOC})


def simulate(model: 'ActuatorModel', command: Profile, load: Profile, duration_s: float,
             faults: Optional['FaultSchedule'] = None) -> SimulationResult:
    """Run ``model`` (from ``make_model``) for ``duration_s`` [s] from its current state.

    Time t = 0 is the model's state at the call (a fresh or reset model is at rest at 0).

    ``command`` (rad) and ``load`` (N*m, > 0 resists positive rotation) are ``Profile``
    objects (anything with ``value(t)``), sampled at the start of each step; see the module
    docstring for the time convention. ``faults`` (a ``fault_schedule.FaultSchedule``)
    sets ``model.faults`` at the start of the step of each event's time (events past
    the run's end are ignored). Return a ``SimulationResult``.
    """
    dt = model.dt
    steps = step_count(duration_s, dt)
    start_times = [k * dt for k in range(steps)]
    commands = [command.value(t) for t in start_times]
    loads = [load.value(t) for t in start_times]
    step, read = model.step, _READ_STATE
    due = faults.by_step(dt) if faults else {}
    began = time.perf_counter()
    rows, done = [], 0
    for k in sorted(k for k in due if k < steps) + [steps]:
        rows.extend(read(step(c, tld)) for c, tld in zip(commands[done:k], loads[done:k]))
        if k < steps:
            model.faults = faults.apply(model.faults, due[k])
        done = k
    wall_time_s = time.perf_counter() - began
    records = {name: np.array([row[i] for row in rows],
                              dtype=bool if name in _BOOL_FIELDS else float)
               for i, name in enumerate(_STATE_FIELDS)}
    return SimulationResult(
        model=model.name, dt=dt, substeps=getattr(model, 'substeps', 1),
        wall_time_s=wall_time_s, t=(np.arange(steps) + 1.0) * dt,
        command=np.array(commands), load_torque=np.array(loads), **records)


@dataclass
class RunMetrics:
    """Summary of a run; the step-response figures are None where they do not apply.

    The step is the first change of the command (at t = 0 when Com(0) differs from the
    initial angle), judged over its window: the rows until the command or the load next
    changes. It must be held for more than one step (a sine or ramp command has no step).
    ``settle_time_s``: time from the step until the angle stays within ``SETTLE_BAND``
    (2 %) of the step amplitude around the commanded value, None if it does not within
    the window. ``overshoot_rad``: the angle's largest excursion past the commanded value
    in the window (>= 0). ``peak_error_rad``: the largest |Com - theta| once the step
    response is over: after the window when the command or load changes later (e.g. under
    a load applied after the step), else from the settle time; over the whole run when
    there is no settled step. ``final_angle_rad``: theta at the last row.
    """

    steps: int
    duration_s: float
    wall_time_s: float
    real_time_factor: float
    final_angle_rad: float
    peak_error_rad: float
    settle_time_s: Optional[float] = None
    overshoot_rad: Optional[float] = None


def _first_change(values, after):
    """Return the first row > ``after`` whose value differs from row ``after``, else len."""
    changed = np.nonzero(values[after + 1:] != values[after])[0]
    return after + 1 + int(changed[0]) if changed.size else len(values)


def run_metrics(result: SimulationResult, initial_angle_rad: float = 0.0) -> RunMetrics:
    """Return the ``RunMetrics`` of ``result``; the run started at ``initial_angle_rad``."""
    command = result.command
    if command[0] != initial_angle_rad:
        step_row, before = 0, initial_angle_rad
    else:
        step_row = _first_change(command, 0)
        before = command[0]
    error = np.abs(command - result.angle)
    settle_time_s = overshoot_rad = None
    tracking_from = 0
    if step_row < result.steps:
        window = min(_first_change(command, step_row),
                     _first_change(result.load_torque, step_row))
        target = command[step_row]
        amplitude = target - before
        if window - step_row > 1:
            deviation = (result.angle[step_row:window] - target) * math.copysign(1.0, amplitude)
            overshoot_rad = max(0.0, float(np.max(deviation)))
            outside = np.nonzero(np.abs(deviation) > SETTLE_BAND * abs(amplitude))[0]
            settled_row = step_row + (int(outside[-1]) + 1 if outside.size else 0)
            if settled_row < window:
                # The step is applied at the start of its row; row k ends at t[k].
                settle_time_s = float(result.t[settled_row]) - step_row * result.dt
                tracking_from = window if window < result.steps else settled_row
    return RunMetrics(
        steps=result.steps, duration_s=result.duration_s, wall_time_s=result.wall_time_s,
        real_time_factor=result.real_time_factor, final_angle_rad=float(result.angle[-1]),
        peak_error_rad=float(np.max(error[tracking_from:])),
        settle_time_s=settle_time_s, overshoot_rad=overshoot_rad)
