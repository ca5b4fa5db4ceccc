"""The reset between two test cases: the actuators back at their initial conditions.

What the node's ``~/reset`` service does and what replay does where a run file records
it, in one place: the command watchdog starts counting again (no actuator in its safe
state, each with its own faults), every command and load is 0, as before a node's first
input, and the fleet restarts (``ActuatorFleet.restart``: at rest at angle 0, every
integrator and friction state zero, the faults' ramps and onsets counted afresh). The
parameters and the injected faults stay as set; the step count goes on. No rclpy.
"""

import numpy as np

from .command_watchdog import CommandWatchdog
from .fleet import ActuatorFleet

__all__ = ['reset_actuators']


def reset_actuators(fleet: ActuatorFleet, watchdog: CommandWatchdog, commands: np.ndarray,
                    loads: np.ndarray) -> None:
    """Reset ``fleet``, its ``watchdog`` and the inputs in force, in place (see the module)."""
    watchdog.restart(fleet.steps, fleet)
    commands[:] = 0.0
    loads[:] = 0.0
    fleet.restart()
