"""What an acceptance test runs against: a target plays input samples, returns the motion.

A target is anything with ``dt`` [s], ``description`` (a line for the report),
``timing()`` (a dict, possibly empty) and ``play(command_rad, load_nm) -> Record``:
sample k of the inputs is held over step k + 1 and the record's sample k is the state
after that step, at time (k + 1)*dt from the start of the segment. The state carries
over from one ``play`` to the next, as on a test rig: the procedures only command, they
never reset. ``ModelTarget`` (here) runs the package's model offline;
``eha_ros.ros.characterization_target.LiveTarget`` drives a node over ROS.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import make_model
from ..model.parameters import EhaParameters

__all__ = ['ModelTarget', 'Record']


@dataclass
class Record:
    """The response to one played segment: one sample per step, SI units.

    ``angle`` theta [rad], ``velocity`` omega [rad/s] and ``effort`` (the motor torque
    T12 [N*m]; NaN where the target does not report it).
    """

    angle: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class ModelTarget:
    """The emulator's model stepped offline: the whole acceptance sequence in seconds."""

    def __init__(self, model_name: str = 'first_order',
                 params: Optional[EhaParameters] = None, dt: float = 1.0e-3) -> None:
        """Create the model (``make_model``) at rest at angle 0."""
        self.model = make_model(model_name, params, dt)
        self.dt = self.model.dt
        self.description = f'{model_name} model offline, dt = {self.dt:g} s'

    @property
    def params(self) -> EhaParameters:
        """The model's ``EhaParameters``."""
        return self.model.params

    def timing(self) -> dict:
        """Nothing to report: offline steps are exact."""
        return {}

    def play(self, command_rad: np.ndarray, load_nm: np.ndarray) -> Record:
        """Step the model once per input sample; return the states after each step."""
        n = len(command_rad)
        angle, velocity, effort = np.empty(n), np.empty(n), np.empty(n)
        step = self.model.step
        for k, (command, load) in enumerate(zip(command_rad.tolist(), load_nm.tolist())):
            state = step(command, load)
            angle[k], velocity[k], effort[k] = state.angle, state.velocity, state.motor_torque
        return Record(angle, velocity, effort)
