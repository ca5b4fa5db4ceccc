"""Offline simulation of several actuators: one ``ActuatorFleet`` over their profiles.

The time convention is ``simulation``'s (zero-order hold, one row per step, no initial
row): step ``k`` starts at ``k*dt`` with every actuator's command and load sampled there,
and row ``k`` holds those inputs, ``t = (k+1)*dt`` and the state after the step. Every
actuator is stepped by the one fleet kernel, as ``eha_node`` steps a node of several
(``model.fleet``): actuator i gives bit for bit what a one-actuator run with its
parameters and inputs gives, and a run file of it replays bit-identically
(``recording.run_recorder.record_simulation``).
"""

import time
from typing import Optional, Sequence, Tuple

import numpy as np

from .profiles import Profile
from .simulation import CSV_OUTPUTS, RunTiming, SimulationResult, step_count
from ..model.faults import HEALTHY
from ..model.fleet import ActuatorFleet
from ..model.outputs import OUTPUTS

__all__ = ['csv_columns', 'FleetResult', 'plot_fleet', 'simulate_fleet']

_QUANTITIES = tuple(row.name for row in OUTPUTS)
_BOOL = frozenset(row.name for row in OUTPUTS if row.is_bool)
_CSV_QUANTITIES = CSV_OUTPUTS
_ATTRIBUTES = {row.name: row.attribute for row in OUTPUTS}


def csv_columns(names: Sequence[str]) -> Tuple[str, ...]:
    """Return the CSV header of a run of actuators ``names``.

    ``t``, then per actuator ``<name>/command``, ``<name>/load_torque`` and
    ``<name>/<quantity>`` for each output of the one-actuator CSV (``CSV_OUTPUTS``).
    """
    return ('t',) + tuple(f'{name}/{quantity}' for name in names
                          for quantity in ('command', 'load_torque') + _CSV_QUANTITIES)


class FleetResult(RunTiming):
    """One run of several actuators: arrays of shape (steps, actuators), SI units.

    ``names`` (in order), ``model``, ``dt``, ``substeps`` (the most of any actuator),
    ``wall_time_s``, ``t`` (steps,), ``command``, ``load_torque``, and one array per
    output of the outputs table (``angle``, ``motor_torque``, ``stuck``...); indexing
    a row gives every actuator's value at that step, as the fleet's arrays do.
    """

    def __init__(self, names, model, dt, substeps, wall_time_s, command, load_torque,
                 states):
        """Keep the run's facts and arrays."""
        self.names = tuple(names)
        self.model = model
        self.dt = dt
        self.substeps = substeps
        self.wall_time_s = wall_time_s
        steps = len(command)
        self.t = (np.arange(steps) + 1.0) * dt
        self.command = command
        self.load_torque = load_torque
        for quantity, values in states.items():
            setattr(self, quantity, values)

    def result(self, i: int, substeps: Optional[int] = None) -> SimulationResult:
        """Return actuator ``i``'s run as a one-actuator ``SimulationResult``."""
        return SimulationResult(
            model=self.model, dt=self.dt,
            substeps=self.substeps if substeps is None else substeps,
            wall_time_s=self.wall_time_s, t=self.t, command=self.command[:, i],
            load_torque=self.load_torque[:, i],
            **{q: getattr(self, q)[:, i] for q in _QUANTITIES})

    def write_csv(self, path: str) -> None:
        """Write the header (``csv_columns``) and one row per step to ``path``.

        Floats as ``repr`` (bit-exact, byte-identical for equal runs), flags 0/1.
        """
        columns = [self.t.tolist()]
        for i in range(len(self.names)):
            for quantity in ('command', 'load_torque') + _CSV_QUANTITIES:
                values = getattr(self, quantity)[:, i]
                columns.append(values.astype(int if quantity in _BOOL else float).tolist())
        with open(path, 'w', encoding='ascii', newline='\n') as stream:
            stream.write(','.join(csv_columns(self.names)) + '\n')
            stream.writelines(','.join(map(repr, row)) + '\n' for row in zip(*columns))


def simulate_fleet(model_name: str, names: Sequence[str], params: Sequence,
                   profiles: Sequence[Tuple[Profile, Profile]], duration_s: float,
                   dt: float, faults: Sequence = ()) -> FleetResult:
    """Run actuators ``names`` (``params``: their ``EhaParameters``) for ``duration_s``.

    ``profiles``: each actuator's ``(command, load)`` profiles. One ``ActuatorFleet`` of
    ``model_name`` at step ``dt`` [s], from rest at 0 rad. ``faults``: each actuator's
    ``Faults`` injected from the start (``Actuators.fault_sets``; none: healthy).

    :raises ParameterError: a set the model cannot run, naming the actuator's index.
    :raises ValueError: a duration out of range (``simulation.step_count``).
    """
    fleet = ActuatorFleet(model_name, list(params), dt=dt)
    for i, injected in enumerate(faults):
        if injected != HEALTHY:
            fleet.set_faults(i, injected)
    dt = fleet.dt
    n = fleet.n
    steps = step_count(duration_s, dt, n)
    command, load = np.empty((steps, n)), np.empty((steps, n))
    for i, (command_profile, load_profile) in enumerate(profiles):
        command[:, i] = [command_profile.value(k * dt) for k in range(steps)]
        load[:, i] = [load_profile.value(k * dt) for k in range(steps)]
    states = {q: np.empty((steps, n), dtype=bool if q in _BOOL else float)
              for q in _QUANTITIES}
    # Read each step: most are arrays the fleet updates in place, one (the measured
    # angle) is computed.
    columns = [(states[q], _ATTRIBUTES[q]) for q in _QUANTITIES]
    began = time.perf_counter()
    for k in range(steps):
        fleet.step(command[k], load[k])
        for record, attribute in columns:
            record[k] = getattr(fleet, attribute)
    wall_time_s = time.perf_counter() - began
    substeps = max(fleet.substeps)
    return FleetResult(names, fleet.name, dt, substeps, wall_time_s, command, load, states)


def plot_fleet(result: FleetResult, path: str, title: str = 'eha_sim run') -> None:
    """Write a PNG of a run of several actuators: angles and commands, motor torques.

    One colour per actuator: its angle theta (solid) and command Com (dashed) [deg] in
    the top panel, its motor torque T12 (solid) and load TLD (dotted) [N*m] below.
    """
    from .figures import _DPI, _figure, _legend
    figure, (angle_ax, torque_ax) = _figure(2, (1.4, 1), title)
    colors = [f'C{i % 10}' for i in range(len(result.names))]
    for i, (name, color) in enumerate(zip(result.names, colors)):
        angle_ax.plot(result.t, np.degrees(result.command[:, i]), color=color, ls='--',
                      lw=0.9)
        angle_ax.plot(result.t, np.degrees(result.angle[:, i]), color=color, lw=1.5,
                      label=name)
        torque_ax.plot(result.t, result.motor_torque[:, i], color=color, lw=1.2, label=name)
        torque_ax.plot(result.t, result.load_torque[:, i], color=color, ls=':', lw=1.0)
    angle_ax.set_ylabel('angle θ (—), command (--) [deg]')
    torque_ax.set_ylabel('motor T12 (—), load (···) [N·m]')
    _legend(angle_ax)
    _legend(torque_ax)
    figure.savefig(path, dpi=_DPI)
