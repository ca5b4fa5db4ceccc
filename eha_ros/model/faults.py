"""The fault catalogue: what can fail in an EHA, with magnitude, and its validation.

``Faults`` holds one setting per field (``FAULT_INFO``: unit, range, meaning); each fault
acts on the block of the model it belongs to (``fault_step``), in both models. A change
of a magnitude (``RAMPED``) moves linearly from its present value to the new one over
``ramp_s``; booleans, ``runaway``, the choices and ``bypass_damping_nm_s_per_rad`` act at
once. The catalogue, the physics, the derivations and the signature each fault is tested
against: docs/faults.md, "The catalogue" and "Ramps".
"""

from dataclasses import dataclass, fields, replace
import math
from typing import Dict, Tuple

from .parameters import ParameterError

__all__ = ['FAULT_BOOLEANS', 'FAULT_CHOICES', 'FAULT_INFO', 'FAULT_RANGES', 'Faults', 'HEALTHY',
           'RAMPED', 'SEED_MAX', 'parse_fault_value']

# name -> (unit, range or choices as text, what it models). The ROS layer makes the
# parameter descriptors ``fault.<name>`` from it.
FAULT_INFO = {
    'friction_factor': ('1', '[0, 1000], 1 = healthy',
                        'dry friction growth: TFRs0 and TFRd0 multiplied by it'),
    'jam': ('bool', 'true/false', 'jam: the output locked at its angle, omega = 0'),
    'runaway': ('1', '-1, 0 or +1', 'hard-over: servo valve driven fully open that way'),
    'spool_stuck': ('bool', 'true/false', 'contamination: the spool XS frozen where it is'),
    'valve_bias_a': ('A', '[-1, 1]', 'valve null bias: current added to the PID output'),
    'torque_motor_factor': ('1', '[1e-6, 1], 1 = healthy',
                            'torque-motor gain loss: GM multiplied by it'),
    'supply_factor': ('1', '[0, 1], 1 = healthy', 'supply pressure loss: PSR multiplied by it'),
    'leakage_m3_per_s_pa': ('m^3/(s*Pa)', '[0, 1e-6]',
                            'internal cross-port leakage Cl: flow Ql = Cl*P12'),
    'oscillation_amplitude': ('A or rad', '[0, 10]',
                              'OFC amplitude: A at the current, rad at the sensor'),
    'oscillation_hz': ('Hz', '[0, 10000], at most half the model rate',
                       'OFC frequency'),
    'oscillation_mode': ('', 'liquid or solid',
                         'OFC added to (liquid) or replacing (solid) the signal'),
    'oscillation_at': ('', 'current or sensor',
                       'OFC in the servo current Cor or in the measured angle'),
    'sensor_bias_rad': ('rad', '[-pi, pi]', 'position sensor bias'),
    'sensor_drift_rad_per_s': ('rad/s', '[-10, 10]', 'position sensor drift rate'),
    'sensor_noise_rad': ('rad', '[0, 1]',
                         'position sensor white noise, standard deviation (seeded by seed)'),
    'sensor_frozen': ('bool', 'true/false', 'position sensor frozen at its last value'),
    'bypass': ('bool', 'true/false',
               'bypass/float: motor ports short-circuited, no hydraulic torque'),
    'bypass_damping_nm_s_per_rad': ('N*m*s/rad', '(0, 1e6]',
                                    'viscous torque per speed of the motor in bypass'),
    'backlash_rad': ('rad', '[0, 0.2]',
                     'backlash: play of this width between the motor and the surface'),
    'sensor_at': ('', 'surface or motor',
                  'where the position sensor sits: on the surface or on the motor'),
    'seed': ('1', '[0, 4294967295]', 'seed of the sensor noise (replay is exact)'),
    'ramp_s': ('s', '[0, 1e6]',
               'a magnitude change moves linearly to its new value over this time'),
}

# Magnitudes that ramp, in the order of their rows and columns in ``layout``.
RAMPED = ('friction_factor', 'valve_bias_a', 'torque_motor_factor', 'supply_factor',
          'leakage_m3_per_s_pa', 'oscillation_amplitude', 'oscillation_hz',
          'sensor_bias_rad', 'sensor_drift_rad_per_s', 'sensor_noise_rad', 'backlash_rad')
# The rules, machine-readable (for parameter descriptors): the booleans, the choices,
# and name -> (low, high, low included, high included) for the real-valued fields;
# ``runaway`` is -1, 0 or +1 and ``seed`` an integer in [0, SEED_MAX].
FAULT_BOOLEANS = ('jam', 'spool_stuck', 'sensor_frozen', 'bypass')
FAULT_CHOICES = {'oscillation_mode': ('liquid', 'solid'), 'oscillation_at': ('current', 'sensor'),
                 'sensor_at': ('surface', 'motor')}
FAULT_RANGES = {
    'friction_factor': (0.0, 1000.0, True, True),
    'valve_bias_a': (-1.0, 1.0, True, True),
    'torque_motor_factor': (1e-6, 1.0, True, True),  # (0, 1]; > 0 keeps GSV a divisor
    'supply_factor': (0.0, 1.0, True, True),
    'leakage_m3_per_s_pa': (0.0, 1e-6, True, True),
    'oscillation_amplitude': (0.0, 10.0, True, True),
    'oscillation_hz': (0.0, 10000.0, True, True),
    'sensor_bias_rad': (-math.pi, math.pi, True, True),
    'sensor_drift_rad_per_s': (-10.0, 10.0, True, True),
    'sensor_noise_rad': (0.0, 1.0, True, True),
    'bypass_damping_nm_s_per_rad': (0.0, 1e6, False, True),
    'backlash_rad': (0.0, 0.2, True, True),
    'ramp_s': (0.0, 1e6, True, True),
}
SEED_MAX = 2 ** 32 - 1


@dataclass(frozen=True)
class Faults:
    """The faults injected in one actuator; the defaults are the healthy actuator.

    Units as the field names say; ``FAULT_INFO`` gives each one's range and meaning.
    Invalid values raise ``ParameterError('fault.<name>', rule, value)`` at construction,
    so an instance is always valid on its own (``runnable.check_faults`` adds what
    depends on the model and its step).
    """

    friction_factor: float = 1.0
    jam: bool = False
    runaway: int = 0
    spool_stuck: bool = False
    valve_bias_a: float = 0.0
    torque_motor_factor: float = 1.0
    supply_factor: float = 1.0
    leakage_m3_per_s_pa: float = 0.0
    oscillation_amplitude: float = 0.0
    oscillation_hz: float = 0.0
    oscillation_mode: str = 'liquid'
    oscillation_at: str = 'current'
    sensor_bias_rad: float = 0.0
    sensor_drift_rad_per_s: float = 0.0
    sensor_noise_rad: float = 0.0
    sensor_frozen: bool = False
    bypass: bool = False
    bypass_damping_nm_s_per_rad: float = 20.0
    backlash_rad: float = 0.0
    sensor_at: str = 'surface'
    seed: int = 0
    ramp_s: float = 0.0

    def __post_init__(self) -> None:
        """Refuse a value of the wrong type, not finite or out of its range."""
        for name in FAULT_INFO:
            _check(name, getattr(self, name))

    def replace(self, **changes: object) -> 'Faults':
        """Return a validated copy with ``changes`` applied (unknown names refused)."""
        unknown = set(changes) - set(FAULT_INFO)
        if unknown:
            raise ParameterError('fault.' + sorted(unknown)[0],
                                 'a known fault (see FAULT_INFO)')
        return replace(self, **changes)

    def as_dict(self) -> Dict[str, object]:
        """Return ``{name: value}`` of every field."""
        return {name: getattr(self, name) for name in FAULT_INFO}

    def active(self) -> Tuple[str, ...]:
        """Return the names of the faults that differ from the healthy actuator.

        The settings of a fault (``oscillation_hz``, ``oscillation_mode``,
        ``oscillation_at``, ``bypass_damping_nm_s_per_rad``, ``sensor_at``, ``seed``,
        ``ramp_s``) are
        not faults themselves; the oscillation is active when its amplitude and frequency
        are both non-zero.
        """
        names = []
        for name in FAULT_INFO:
            if name in _SETTINGS or getattr(self, name) == _DEFAULTS[name]:
                continue
            if name == 'oscillation_amplitude' and self.oscillation_hz == 0.0:
                continue
            names.append(name)
        return tuple(names)


_SETTINGS = frozenset(('oscillation_hz', 'oscillation_mode', 'oscillation_at',
                       'bypass_damping_nm_s_per_rad', 'sensor_at', 'seed', 'ramp_s'))
_DEFAULTS = {f.name: f.default for f in fields(Faults)}


def _check(name: str, value: object) -> None:
    """Raise ``ParameterError('fault.<name>', ...)`` when ``value`` breaks its rule."""
    key = 'fault.' + name
    if name in FAULT_BOOLEANS:
        if not isinstance(value, bool):
            raise ParameterError(key, 'a bool', value)
    elif name in FAULT_CHOICES:
        if value not in FAULT_CHOICES[name]:
            raise ParameterError(key, 'one of ' + ', '.join(FAULT_CHOICES[name]), value)
    elif name == 'runaway':
        if isinstance(value, bool) or value not in (-1, 0, 1):
            raise ParameterError(key, '-1, 0 or +1', value)
    elif name == 'seed':
        if isinstance(value, bool) or not isinstance(value, int) or not (
                0 <= value <= SEED_MAX):
            raise ParameterError(key, f'an integer in [0, {SEED_MAX}]', value)
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(key, 'a real number', value)
        if not math.isfinite(value):
            raise ParameterError(key, 'finite', value)
        low, high, low_in, high_in = FAULT_RANGES[name]
        if not ((low <= value if low_in else low < value)
                and (value <= high if high_in else value < high)):
            raise ParameterError(key, f'in {"[" if low_in else "("}{low:g}, {high:g}'
                                 f'{"]" if high_in else ")"}', value)


HEALTHY = Faults()


def parse_fault_value(name: str, text: str) -> object:
    """Return the value of fault ``name`` written as ``text`` (e.g. ``'true'``, ``'3'``).

    Booleans are ``true``/``false`` (also ``1``/``0``, ``yes``/``no``, ``on``/``off``);
    ``runaway`` and ``seed`` integers; the choices their words; the others real numbers.
    The value is checked against its rule.

    :raises ParameterError: unknown name, unparsable text or a value out of its rule.
    """
    if name not in FAULT_INFO:
        raise ParameterError('fault.' + name, 'a known fault (see FAULT_INFO)')
    key, word = 'fault.' + name, text.strip()
    if name in FAULT_BOOLEANS:
        lowered = word.lower()
        if lowered in ('true', '1', 'yes', 'on'):
            value = True
        elif lowered in ('false', '0', 'no', 'off'):
            value = False
        else:
            raise ParameterError(key, 'true or false', text)
    elif name in FAULT_CHOICES:
        value = word.lower()
    elif name in ('runaway', 'seed'):
        try:
            value = int(word)
        except ValueError:
            raise ParameterError(key, 'an integer', text) from None
    else:
        try:
            value = float(word)
        except ValueError:
            raise ParameterError(key, 'a real number', text) from None
    _check(name, value)
    return value
