"""The actuator's state and outputs after a model step, shared by both models."""

from typing import Dict

from .outputs import OUTPUTS

__all__ = ['ActuatorState']


class ActuatorState:
    """State and outputs of one actuator after its latest step.

    States (integrated): ``angle`` theta [rad], ``spool_position`` XS [m],
    ``integral`` I [A] of the PID, ``error`` Err [rad] of the last step, and for the
    second-order model ``velocity`` omega [rad/s] (the first-order model keeps it as
    the paper's memory of the previous speed).

    Outputs of the last step: ``velocity`` omega [rad/s], ``motor_torque`` T12 =
    Disp*P12 [N*m], ``friction_torque`` TFR [N*m] (signed, positive resists positive
    rotation), ``stuck`` (friction holds the actuator), ``aiding`` (the load aids the
    motion or impending motion), ``pressure`` P12 [Pa], ``current`` Cor [A],
    ``flapper_position`` XF [m]; saturations as -1/0/+1: ``current_saturated``,
    ``spool_on_stop``, ``pressure_saturated``, ``end_stop`` (contact with -THM or +THM);
    ``measured_angle`` [rad], the position sensor's sample of theta after the step, which
    the loop sees at the next step (theta itself unless a sensor fault or an OFC at the
    sensor is injected, see ``faults``); ``applied_command`` Com [rad] and
    ``applied_load`` TLD [N*m], the inputs the step was given (0 before the first step).
    """

    __slots__ = (
        'angle', 'velocity', 'spool_position', 'integral', 'error', 'motor_torque',
        'friction_torque', 'stuck', 'aiding', 'pressure', 'current', 'flapper_position',
        'current_saturated', 'spool_on_stop', 'pressure_saturated', 'end_stop',
        'measured_angle', 'applied_command', 'applied_load',
    )

    def __init__(self, angle: float = 0.0, velocity: float = 0.0, spool_position: float = 0.0,
                 integral: float = 0.0) -> None:
        """Start at rest at ``angle`` [rad] with spool XS [m] and integrator I [A]."""
        self.angle = float(angle)
        self.velocity = float(velocity)
        self.spool_position = float(spool_position)
        self.integral = float(integral)
        self.error = None
        self.motor_torque = 0.0
        self.friction_torque = 0.0
        self.stuck = velocity == 0.0
        self.aiding = False
        self.pressure = 0.0
        self.current = 0.0
        self.flapper_position = 0.0
        self.current_saturated = 0
        self.spool_on_stop = 0
        self.pressure_saturated = 0
        self.end_stop = 0
        self.measured_angle = self.angle
        self.applied_command = 0.0
        self.applied_load = 0.0

    def as_dict(self) -> Dict[str, object]:
        """Return every field as ``{name: value}``."""
        return {name: getattr(self, name) for name in self.__slots__}

    def copy(self) -> 'ActuatorState':
        """Return an independent copy."""
        other = ActuatorState.__new__(ActuatorState)
        for name in self.__slots__:
            setattr(other, name, getattr(self, name))
        return other

    def __repr__(self) -> str:
        """Show the outputs of the table of outputs (``eha_ros.outputs``)."""
        return ('ActuatorState(' + ', '.join(
            f'{o.attribute}={getattr(self, o.attribute)!r}' for o in OUTPUTS) + ')')
