"""The actuator's physical parameter set, its presets and its validation.

Every field carries its SI unit in its name and the paper's symbol in its description
(Dalla Vedova et al., first-order lumped-parameter EHA model). The defaults are the
physically consistent trim-tab set derived in docs/parameters.md; the papers give no numbers.

A set is valid when each value keeps its own rule (a real number, finite, within its
interval of ``PARAMETER_RANGES``), each pair of ``PARAMETER_ORDER`` is in order (TFRd0 <=
TFRs0) and every derived constant a step computes from the set alone is a finite number
(so that no value, however extreme, makes the step divide by zero or overflow);
``limits`` adds what depends on the model and dt. The ROS descriptors of the parameters
(``ros.parameter_descriptors``) are built from the same tables.
"""

from dataclasses import dataclass, fields, replace
import math
from typing import Dict

__all__ = [
    'EhaParameters', 'ParameterError', 'ParameterRange', 'PARAMETER_INFO', 'PARAMETER_ORDER',
    'PARAMETER_RANGES', 'PRESETS', 'distance_from_default', 'most_extreme', 'order_rule',
    'parameter_rule', 'preset',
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


@dataclass(frozen=True)
class ParameterRange:
    """The values a parameter may take: an interval, each end open or closed, and its rule.

    ``rule`` is the interval as a ``ParameterError`` states it (``must be <rule>``).
    """

    low: float
    low_closed: bool
    high: float
    high_closed: bool
    rule: str

    def __contains__(self, value: float) -> bool:
        """Return True when ``value`` lies within the interval."""
        above = value >= self.low if self.low_closed else value > self.low
        below = value <= self.high if self.high_closed else value < self.high
        return above and below


_POSITIVE = ParameterRange(0.0, False, math.inf, False, '> 0')
_NON_NEGATIVE = ParameterRange(0.0, True, math.inf, False, '>= 0')

# name -> (paper symbol, unit, description, range), in the order of the block diagram.
# Every value is also a real number (not a bool) and finite.
_PARAMETERS = {
    'kp_a_per_rad': ('Kp', 'A/rad', 'PID proportional gain', _NON_NEGATIVE),
    'ki_a_per_rad_s': ('Ki', 'A/(rad*s)', 'PID integral gain', _NON_NEGATIVE),
    'kd_a_s_per_rad': ('Kd', 'A*s/rad', 'PID derivative gain', _NON_NEGATIVE),
    'current_max_a': ('CorM', 'A', 'servo-valve current saturation', _POSITIVE),
    'torque_motor_gain_nm_per_a': ('GM', 'N*m/A', 'torque-motor gain', _POSITIVE),
    'flapper_stiffness_nm_per_m': ('KF', 'N*m/m', 'flapper stiffness referred to XF', _POSITIVE),
    'feedback_stiffness_nm_per_m': (
        'KFB', 'N*m/m', 'feedback-spring torque per spool travel', _POSITIVE),
    'flapper_max_m': ('XFM', 'm', 'flapper-nozzle stop', _POSITIVE),
    'spool_rate_gain_per_s': ('GXF', '1/s', 'spool speed per flapper displacement', _POSITIVE),
    'spool_max_m': ('XSM', 'm', 'spool hard stop', _POSITIVE),
    'pressure_gain_pa_per_m': ('GP', 'Pa/m', 'valve pressure gain', _POSITIVE),
    'flow_gain_m2_per_s': ('GQ', 'm^3/s/m', 'valve flow gain', _POSITIVE),
    'supply_pressure_pa': ('PSR', 'Pa', 'supply minus return pressure', _POSITIVE),
    'displacement_m3_per_rad': ('Disp', 'm^3/rad', 'hydraulic motor displacement', _POSITIVE),
    'motor_damping_nm_s_per_rad': ('CM', 'N*m*s/rad', 'motor viscous coefficient', _POSITIVE),
    'inertia_kg_m2': ('J', 'kg*m^2', 'moving inertia (second-order model only)', _POSITIVE),
    'static_friction_nm': ('TFRs0', 'N*m', 'no-load static friction', _NON_NEGATIVE),
    'dynamic_friction_nm': ('TFRd0', 'N*m', 'no-load dynamic friction', _NON_NEGATIVE),
    'opposing_efficiency': (
        'EtOJ', '1', 'transmission efficiency, opposing load',
        ParameterRange(0.0, False, 1.0, True, 'in (0, 1] (EtOJ)')),
    'aiding_efficiency': (
        'EtAJ', '1', 'transmission efficiency, aiding load (<=0: self-locking)',
        ParameterRange(-math.inf, False, 1.0, True, '<= 1 (EtAJ)')),
    'travel_limit_rad': (
        'THM', 'rad', 'end-of-travel stop, symmetric',
        ParameterRange(0.0, False, math.pi, False,
                       '> 0 and < pi (THM, a stop within one turn)')),
}

# name -> (paper symbol, unit, description).
PARAMETER_INFO = {name: row[:3] for name, row in _PARAMETERS.items()}
# name -> its ``ParameterRange``.
PARAMETER_RANGES = {name: row[3] for name, row in _PARAMETERS.items()}
# The rules between two parameters: (lesser, greater), the first <= the second.
PARAMETER_ORDER = (('dynamic_friction_nm', 'static_friction_nm'),)


def order_rule(lesser: str, greater: str) -> str:
    """Return the rule text of ``lesser`` <= ``greater`` as ``lesser`` must keep it."""
    return f'<= {greater} ({PARAMETER_INFO[lesser][0]} <= {PARAMETER_INFO[greater][0]})'


def parameter_rule(name: str) -> str:
    """Return every rule of parameter ``name``: its range's, then those of ``PARAMETER_ORDER``.

    Besides, every value is a real number and finite.
    """
    rules = [PARAMETER_RANGES[name].rule]
    for lesser, greater in PARAMETER_ORDER:
        if name == lesser:
            rules.append(order_rule(lesser, greater))
        elif name == greater:
            rules.append(f'>= {lesser}')
    return ', '.join(rules)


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

        Each parameter's own rules in block-diagram order (a real number, finite, within
        its ``PARAMETER_RANGES`` interval), then ``PARAMETER_ORDER``, then the derived
        constants of a step (finite Ceq, tau_sv, GSV, spool band and rate, stall torque).
        What depends on the model and its step too (sub-steps, the spool's precision, a
        trial step) is ``limits``'s.
        """
        for name, bounds in PARAMETER_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(name, 'a real number', value)
            if not math.isfinite(value):
                raise ParameterError(name, 'finite', value)
            if value not in bounds:
                raise ParameterError(name, bounds.rule, value)
        for lesser, greater in PARAMETER_ORDER:
            if getattr(self, lesser) > getattr(self, greater):
                raise ParameterError(lesser, order_rule(lesser, greater), getattr(self, lesser))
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
