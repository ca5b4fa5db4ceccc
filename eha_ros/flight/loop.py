"""The aircraft loop offline: law -> actuators -> aircraft -> law, in one process.

One step k (every 1/rate s, the actuators' step), the order the lock-step ROS loop
keeps too (docs/flight.md, "The loop"):

1. the faults of step k are injected (``FlightScenario.faults``);
2. every ``law_divider``-th step the law reads the aircraft state at t_k (what the
   ``Imu`` carries) and the references at t_k, and gives new commands, held until its
   next update;
3. the hinge loads at t_k: from the state at t_k and the actuator positions the last
   ``joint_states`` reported (the measured angles after step k-1);
4. the fleet steps once with those commands and loads (``ActuatorFleet.step``);
5. the aircraft writes its surfaces from the new positions and advances one step.

The fleet is the one ``eha_node`` runs (``model.fleet.ActuatorFleet``, the parameters
the node computes from the same params file), so a replay of the actuators from a
recording is bit-identical.
"""

import time
from typing import Optional

import numpy as np

from .aircraft import Aircraft, STATE_FIELDS, STATE_INDEX
from .frames import aerospace_angles
from .law import FlightLaw, LAW_OUTPUTS
from .scenario import FlightScenario
from ..model.actuators import Actuators
from ..model.faults import HEALTHY
from ..model.fleet import ActuatorFleet
from ..sim.fault_schedule import FaultSchedule

__all__ = ['fly', 'FlightRun', 'imu_fields', 'initial_faults', 'references', 'trim_pitch']

_IMU = (slice(STATE_INDEX['qx'], STATE_INDEX['qw'] + 1),
        slice(STATE_INDEX['p_flu'], STATE_INDEX['r_flu'] + 1),
        slice(STATE_INDEX['ax_flu'], STATE_INDEX['az_flu'] + 1))


def imu_fields(state: np.ndarray):
    """Return (orientation (x, y, z, w), body rates, specific force) of a state: the Imu's."""
    return state[_IMU[0]], state[_IMU[1]], state[_IMU[2]]


def trim_pitch(state: np.ndarray) -> float:
    """Return the pitch [rad] as the law sees it in ``state`` (from the Imu's orientation)."""
    return aerospace_angles(state[_IMU[0]])[1]


def references(scenario: FlightScenario, t: float, trim_pitch_rad: float):
    """Return (bank, pitch) references [rad] at ``t``: the pitch relative to the trim's."""
    return scenario.bank.value(t), trim_pitch_rad + scenario.pitch.value(t)


def initial_faults(scenario: FlightScenario):
    """Return each actuator's faults the params file injects from the start."""
    config = scenario.config
    return Actuators(config.actuator_names).fault_sets(config.actuator_values)


class FlightRun:
    """One flight: arrays over the steps, row k after step k (t = (k+1)*dt).

    ``state`` (``STATE_FIELDS`` at the times ``state_t``: t = 0 (the trimmed state),
    then every law period and the end), and of shape
    (steps, actuators): ``command``, ``load`` (the TLD of the step), ``angle`` (measured,
    as ``joint_states``), ``true_angle``, ``velocity``, ``motor_torque``; ``law``
    (steps, ``LAW_OUTPUTS``) the law's last update; ``names``, ``dt``, ``stall_torque``
    (actuators,), ``wall_time_s``.
    """

    def __init__(self, scenario, steps, n, trim_pitch_rad):
        """Allocate the arrays."""
        self.scenario = scenario
        self.names = scenario.config.actuator_names
        self.dt = scenario.config.dt
        self.trim_pitch_rad = trim_pitch_rad
        self.t = (np.arange(steps) + 1.0) * self.dt
        divider = scenario.config.law_divider()
        rows = (steps + divider - 1) // divider + 1
        self.state_t = np.minimum(np.arange(rows) * divider, steps) * self.dt
        self.state = np.empty((rows, len(STATE_FIELDS)))
        for name in ('command', 'load', 'angle', 'true_angle', 'velocity', 'motor_torque'):
            setattr(self, name, np.empty((steps, n)))
        self.law = np.empty((steps, len(LAW_OUTPUTS)))
        self.stall_torque = np.array([p.stall_torque for p in scenario.config.actuator_params])
        self.wall_time_s = 0.0

    def field(self, name: str) -> np.ndarray:
        """Return state field ``name`` at the times ``state_t``."""
        return self.state[:, STATE_INDEX[name]]

    def law_output(self, name: str) -> np.ndarray:
        """Return the law's output ``name`` (``LAW_OUTPUTS``) after each step."""
        return self.law[:, LAW_OUTPUTS.index(name)]


def fly(scenario: FlightScenario, aircraft: Optional[Aircraft] = None) -> FlightRun:
    """Fly ``scenario`` offline; return the ``FlightRun``.

    ``aircraft``: a freshly trimmed ``Aircraft`` of the scenario's config (default: one is
    loaded and closed here).
    """
    config = scenario.config
    own = aircraft is None
    aircraft = Aircraft(config) if own else aircraft
    try:
        return _fly(scenario, aircraft)
    finally:
        if own:
            aircraft.close()


def _fly(scenario, aircraft):
    config = scenario.config
    fleet = ActuatorFleet(config.model, list(config.actuator_params), dt=config.dt)
    for i, faults in enumerate(initial_faults(scenario)):
        if faults != HEALTHY:
            fleet.set_faults(i, faults)
    events = {i: scenario.faults[name].by_step(config.dt)
              for i, name in enumerate(config.actuator_names) if name in scenario.faults}
    fault_steps = {step for by_step in events.values() for step in by_step}
    law = FlightLaw(config)
    divider = config.law_divider()
    steps, n = scenario.steps(), fleet.n
    trimmed = trim_pitch(aircraft.state)
    run = FlightRun(scenario, steps, n, trimmed)
    run.state[0] = state = aircraft.state
    reported = fleet.measured_angle
    began = time.perf_counter()
    for k in range(steps):
        if k in fault_steps:
            for i, by_step in events.items():
                if k in by_step:
                    fleet.set_faults(i, FaultSchedule.apply(fleet.faults[i], by_step[k]))
        if k % divider == 0:
            bank_ref, pitch_ref = references(scenario, k * config.dt, trimmed)
            commands = law.update(*imu_fields(state), bank_ref, pitch_ref).copy()
            # Held until the law's next update: the rows of the steps until then.
            run.command[k:k + divider] = commands
            run.law[k:k + divider] = [law.outputs[name] for name in LAW_OUTPUTS]
        loads = aircraft.loads(reported)
        fleet.step(commands, loads)
        reported = fleet.measured_angle
        aircraft.step(reported)
        if (k + 1) % divider == 0 or k + 1 == steps:
            state = aircraft.read_state()
            run.state[(k + 1 + divider - 1) // divider] = state
        run.load[k], run.angle[k] = loads, reported
        run.true_angle[k], run.velocity[k] = fleet.angle, fleet.velocity
        run.motor_torque[k] = fleet.motor_torque
    run.wall_time_s = time.perf_counter() - began
    return run
