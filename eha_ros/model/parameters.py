"""The actuator's physical parameter set, its presets and its validation.

Every field carries its SI unit in its name and the paper's symbol in its description
(Dalla Vedova et al., first-order lumped-parameter EHA model). The defaults are the
physically consistent trim-tab set derived in docs/parameters.md; the papers give no numbers.

A set is valid when each value keeps its own rule and every derived constant a step
computes from the set alone is a finite number (so that no value, however extreme, makes
the step divide by zero or overflow); ``limits`` adds what depends on the model and dt.
"""

from dataclasses import dataclass, fields, replace
import math
from typing import Dict

__all__ = [
    'EhaParameters', 'ParameterError', 'PARAMETER_INFO', 'PRESETS',
    'distance_from_default', 'most_extreme', 'preset',
]


class ParameterError(ValueError):
    """An impossible parameter value; ``name`` is the parameter, ``rule`` what it broke."""

    def __init__(self, name: str, rule: str, value: object = None) -> None:
        """Say that parameter ``name`` must be ``rule``; ``value``, if not None, is shown."""
        self.name = name
        self.rule = rule
        self.value = value
        shown = '' if value is None else f' (got {value!r})'
        super().__init__(f'parameter {name}: must be {rule}{shown}')


# name -> (paper symbol, unit, description). The order is the one of the block diagram.
PARAMETER_INFO = {
    'kp_a_per_rad': ('Kp', 'A/rad', 'PID proportional gain'),
    'ki_a_per_rad_s': ('Ki', 'A/(rad*s)', 'PID integral gain'),
    'kd_a_s_per_rad': ('Kd', 'A*s/rad', 'PID derivative gain'),
    'current_max_a': ('CorM', 'A', 'servo-valve current saturation'),
    'torque_motor_gain_nm_per_a': ('GM', 'N*m/A', 'torque-motor gain'),
    'flapper_stiffness_nm_per_m': ('KF', 'N*m/m', 'flapper stiffness referred to XF'),
    'feedback_stiffness_nm_per_m': ('KFB', 'N*m/m', 'feedback-spring torque per spool travel'),
    'flapper_max_m': ('XFM', 'm', 'flapper-nozzle stop'),
    'spool_rate_gain_per_s': ('GXF', '1/s', 'spool speed per flapper displacement'),
    'spool_max_m': ('XSM', 'm', 'spool hard stop'),
    'pressure_gain_pa_per_m': ('GP', 'Pa/m', 'valve pressure gain'),
    'flow_gain_m2_per_s': ('GQ', 'm^3/s/m', 'valve flow gain'),
    'supply_pressure_pa': ('PSR', 'Pa', 'supply minus return pressure'),
    'displacement_m3_per_rad': ('Disp', 'm^3/rad', 'hydraulic motor displacement'),
    'motor_damping_nm_s_per_rad': ('CM', 'N*m*s/rad', 'motor viscous coefficient'),
    'inertia_kg_m2': ('J', 'kg*m^2', 'moving inertia (second-order model only)'),
    'static_friction_nm': ('TFRs0', 'N*m', 'no-load static friction'),
    'dynamic_friction_nm': ('TFRd0', 'N*m', 'no-load dynamic friction'),
    'opposing_efficiency': ('EtOJ', '1', 'transmission efficiency, opposing load'),
    'aiding_efficiency': ('EtAJ', '1', 'transmission efficiency, aiding load (<=0: self-locking)'),
    'travel_limit_rad': ('THM', 'rad', 'end-of-travel stop, symmetric'),
}

_NON_NEGATIVE = frozenset((
    'kp_a_per_rad', 'ki_a_per_rad_s', 'kd_a_s_per_rad', 'static_friction_nm',
    'dynamic_friction_nm'))
_EFFICIENCIES = frozenset(('opposing_efficiency', 'aiding_efficiency'))


@dataclass(frozen=True)
class EhaParameters:
    """Physical parameters of the EHA; SI units as the field names say.

    See ``PARAMETER_INFO`` for each field's paper symbol. Derived quantities are
    properties: ``equivalent_damping`` (Ceq), ``stall_torque``, ``max_slew_rate``,
    ``servo_time_constant`` (tau_sv) and ``second_order_dt_limit`` (2*J/Ceq).
    """

    kp_a_per_rad: float = 0.05
    ki_a_per_rad_s: float = 0.02
    kd_a_s_per_rad: float = 0.0
    current_max_a: float = 0.010
    torque_motor_gain_nm_per_a: float = 3.0
    flapper_stiffness_nm_per_m: float = 1000.0
    feedback_stiffness_nm_per_m: float = 60.0
    flapper_max_m: float = 3.0e-5
    spool_rate_gain_per_s: float = 4167.0
    spool_max_m: float = 5.0e-4
    pressure_gain_pa_per_m: float = 1.38e11
    flow_gain_m2_per_s: float = 0.02
    supply_pressure_pa: float = 20.7e6
    displacement_m3_per_rad: float = 2.0e-6
    motor_damping_nm_s_per_rad: float = 0.1
    inertia_kg_m2: float = 1.0e-3
    static_friction_nm: float = 1.5
    dynamic_friction_nm: float = 1.0
    opposing_efficiency: float = 0.905
    aiding_efficiency: float = 0.896
    travel_limit_rad: float = math.radians(30.0)

    def __post_init__(self) -> None:
        """Reject impossible sets at construction: an instance is always valid."""
        self.validate()

    def validate(self) -> None:
        """Raise ``ParameterError`` naming the first parameter that breaks a rule.

        The rules of each parameter, then of the derived constants of a step (finite Ceq,
        tau_sv, GSV, spool band and rate, stall torque). What depends on the model and its
        step too (sub-steps, the spool's precision, a trial step) is ``limits``'s.
        """
        for name in PARAMETER_INFO:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(name, 'a real number', value)
            if not math.isfinite(value):
                raise ParameterError(name, 'finite', value)
            if name in _NON_NEGATIVE and value < 0.0:
                raise ParameterError(name, '>= 0', value)
            if name not in _NON_NEGATIVE and name not in _EFFICIENCIES and value <= 0.0:
                raise ParameterError(name, '> 0', value)
        if self.dynamic_friction_nm > self.static_friction_nm:
            raise ParameterError(
                'dynamic_friction_nm', '<= static_friction_nm (TFRd0 <= TFRs0)',
                self.dynamic_friction_nm)
        if not 0.0 < self.opposing_efficiency <= 1.0:
            raise ParameterError('opposing_efficiency', 'in (0, 1] (EtOJ)',
                                 self.opposing_efficiency)
        if self.aiding_efficiency > 1.0:
            raise ParameterError('aiding_efficiency', '<= 1 (EtAJ)', self.aiding_efficiency)
        if self.travel_limit_rad >= math.pi:
            raise ParameterError('travel_limit_rad', '< pi (THM, a stop within one turn)',
                                 self.travel_limit_rad)
        self._validate_derived()

    def _validate_derived(self):
        """Raise ``ParameterError`` when a derived constant of the step is not a usable number.

        Each value passing the rules above can still make a product or quotient of the
        step overflow to infinity or underflow to zero: Ceq, tau_sv, GSV, the spool's
        band KF*XFM/KFB and rate GXF*XFM (a divisor) and the stall torque Disp*PSR must be
        finite, tau_sv and the rate > 0. The parameter named is, of those the quantity is
        made of, the one farthest from its default (``most_extreme``).
        """
        p = self
        try:
            ceq = p.equivalent_damping
        except OverflowError:  # Disp**2
            ceq = math.inf
        try:
            tau = p.servo_time_constant
        except ZeroDivisionError:  # GXF*KFB underflows to 0
            tau = math.inf
        checks = (
            (ceq, 'Ceq = CM + (GP/GQ)*Disp^2 is finite [N*m*s/rad]', False,
             ('motor_damping_nm_s_per_rad', 'pressure_gain_pa_per_m', 'flow_gain_m2_per_s',
              'displacement_m3_per_rad')),
            (tau, 'tau_sv = KF/(GXF*KFB) is finite and > 0 [s]', True,
             ('flapper_stiffness_nm_per_m', 'spool_rate_gain_per_s',
              'feedback_stiffness_nm_per_m')),
            (p.torque_motor_gain_nm_per_a / p.feedback_stiffness_nm_per_m,
             'GSV = GM/KFB is finite [m/A]', False,
             ('torque_motor_gain_nm_per_a', 'feedback_stiffness_nm_per_m')),
            (p.flapper_stiffness_nm_per_m * p.flapper_max_m / p.feedback_stiffness_nm_per_m,
             "the spool's band KF*XFM/KFB is finite [m]", False,
             ('flapper_stiffness_nm_per_m', 'flapper_max_m', 'feedback_stiffness_nm_per_m')),
            (p.spool_rate_gain_per_s * p.flapper_max_m,
             "the spool's rate GXF*XFM is finite and > 0 [m/s]", True,
             ('spool_rate_gain_per_s', 'flapper_max_m')),
            (p.stall_torque, 'the stall torque Disp*PSR is finite [N*m]', False,
             ('displacement_m3_per_rad', 'supply_pressure_pa')),
        )
        for value, what, positive, names in checks:
            if not math.isfinite(value) or (positive and value <= 0.0):
                name = most_extreme(p, names)
                raise ParameterError(name, f'a value for which {what} (here {value!r})',
                                     getattr(p, name))

    def replace(self, **changes: float) -> 'EhaParameters':
        """Return a validated copy with ``changes`` applied."""
        unknown = set(changes) - set(PARAMETER_INFO)
        if unknown:
            raise ParameterError(sorted(unknown)[0], 'a known parameter (see PARAMETER_INFO)')
        return replace(self, **changes)

    def as_dict(self) -> Dict[str, float]:
        """Return ``{name: value}`` for every parameter, in block-diagram order."""
        return {name: getattr(self, name) for name in PARAMETER_INFO}

    @property
    def equivalent_damping(self) -> float:
        """Ceq = CM + (GP/GQ)*Disp^2 [N*m*s/rad], the motor plus valve damping (eq. 3-4)."""
        return (self.motor_damping_nm_s_per_rad
                + self.pressure_gain_pa_per_m / self.flow_gain_m2_per_s
                * self.displacement_m3_per_rad ** 2)

    @property
    def stall_torque(self) -> float:
        """Disp*PSR [N*m]: the largest torque the motor can produce."""
        return self.displacement_m3_per_rad * self.supply_pressure_pa

    @property
    def max_slew_rate(self) -> float:
        """(Disp*GP*XSM - TFRd0)/Ceq [rad/s]: no-load speed with the spool on its stop.

        Valid while the pressure stays unsaturated there, as with the defaults.
        """
        return ((self.displacement_m3_per_rad * self.pressure_gain_pa_per_m * self.spool_max_m
                 - self.dynamic_friction_nm) / self.equivalent_damping)

    @property
    def servo_time_constant(self) -> float:
        """tau_sv = KF/(GXF*KFB) [s], the spool's first-order time constant."""
        return self.flapper_stiffness_nm_per_m / (
            self.spool_rate_gain_per_s * self.feedback_stiffness_nm_per_m)

    @property
    def second_order_dt_limit(self) -> float:
        """2*J/Ceq [s]: explicit integration of the second-order model is stable below it."""
        return 2.0 * self.inertia_kg_m2 / self.equivalent_damping


def distance_from_default(params: 'EhaParameters', name: str) -> float:
    """Return how far parameter ``name`` of ``params`` is from its default value.

    In orders of magnitude, ``|log10(|value|/|default|)|``: infinite where exactly one of
    the two is 0, 0 where both are.
    """
    value, default = abs(getattr(params, name)), abs(_DEFAULTS[name])
    if value == 0.0 or default == 0.0:
        return 0.0 if value == default else math.inf
    return abs(math.log10(value) - math.log10(default))


def most_extreme(params: 'EhaParameters', names: tuple) -> str:
    """Return the one of ``names`` whose value in ``params`` is farthest from its default.

    The distance is ``distance_from_default``; ties go to the first. This names the
    parameter most likely at fault when a combination of parameters breaks a rule.
    """
    return max(names, key=lambda name: distance_from_default(params, name))


_DEFAULTS = {f.name: f.default for f in fields(EhaParameters)}

PRESETS = {
    'reversible': {'opposing_efficiency': 0.905, 'aiding_efficiency': 0.896},
    'irreversible': {'opposing_efficiency': 0.383, 'aiding_efficiency': -0.598},
}


def preset(name: str, **changes: float) -> EhaParameters:
    """Return the default parameters with preset ``name`` and then ``changes`` applied."""
    if name not in PRESETS:
        raise ParameterError('preset', 'one of ' + ', '.join(PRESETS), name)
    return EhaParameters().replace(**{**PRESETS[name], **changes})
