"""The healthy range of each identified degradation, the verdict on an estimate, the right one.

``THRESHOLDS[name] = (degraded, failed)`` in the catalogue's units (``faults.FAULT_INFO``):
an estimate is ``degraded`` from the first threshold on and ``failed`` from the second,
counted away from the healthy value (up for friction, leakage, biases and backlash, down
for the supply and torque-motor factors; the biases by their magnitude). The figures are
set against the loop's own scales, with the default parameters (docs/prognostics.md,
"Verdicts"): the static dead band, the loop's stiffness, the stall torque.
"""

from typing import Dict, Mapping, Tuple

__all__ = ['expected_verdicts', 'HEALTHY_VALUES', 'THRESHOLDS', 'healthy_range',
           'resolution', 'verdict', 'verdicts_right']

HEALTHY_VALUES = {'friction_factor': 1.0, 'leakage_m3_per_s_pa': 0.0, 'supply_factor': 1.0,
                  'valve_bias_a': 0.0, 'torque_motor_factor': 1.0, 'sensor_bias_rad': 0.0,
                  'backlash_rad': 0.0, 'jam': False, 'spool_stuck': False}
# (degraded from, failed from); the booleans fail when True.
THRESHOLDS: Dict[str, Tuple[float, float]] = {
    'friction_factor': (1.5, 3.0),            # the dead band 1.5x, 3x the healthy one
    'leakage_m3_per_s_pa': (3e-14, 1.5e-13),  # stiffness -17 %, about halved (GQ/GP)
    'supply_factor': (0.9, 0.7),              # stall torque -10 %, -30 %
    'valve_bias_a': (2e-4, 1e-3),             # 2 %, 10 % of CorM
    'torque_motor_factor': (0.85, 0.6),       # loop gain -15 %, -40 %
    'sensor_bias_rad': (1.75e-3, 8.7e-3),     # 0.1 deg, 0.5 deg
    'backlash_rad': (1.75e-3, 8.7e-3),        # 0.1 deg, 0.5 deg
    'jam': (1.0, 1.0),
    'spool_stuck': (1.0, 1.0),
}
_DOWNWARDS = ('supply_factor', 'torque_motor_factor')
_MAGNITUDE = ('valve_bias_a', 'sensor_bias_rad')


def healthy_range(name: str) -> str:
    """Return the healthy range of ``name`` as text (``[1, 1.5)``, ``false``)."""
    degraded, _ = THRESHOLDS[name]
    healthy = HEALTHY_VALUES[name]
    if isinstance(healthy, bool):
        return 'false'
    if name in _DOWNWARDS:
        return f'({degraded:g}, {healthy:g}]'
    if name in _MAGNITUDE:
        return f'(-{degraded:g}, {degraded:g})'
    return f'[{healthy:g}, {degraded:g})'


def resolution(name: str) -> float:
    """Return the largest uncertainty at which an estimate of ``name`` is identified.

    A tenth of the margin between the healthy value and the degraded threshold: the
    estimate then tells healthy from degraded.
    """
    return 0.1 * abs(THRESHOLDS[name][0] - float(HEALTHY_VALUES[name]))


def verdict(name: str, value: object) -> Tuple[str, str]:
    """Return ``(healthy | degraded | failed, the threshold crossed or the healthy range)``."""
    degraded, failed = THRESHOLDS[name]
    if isinstance(HEALTHY_VALUES[name], bool):
        return ('failed', 'true') if value else ('healthy', 'false')
    value = float(value)
    if name in _DOWNWARDS:
        if value <= failed:
            return 'failed', f'<= {failed:g}'
        if value <= degraded:
            return 'degraded', f'<= {degraded:g}'
        return 'healthy', healthy_range(name)
    level = abs(value) if name in _MAGNITUDE else value
    sign = '|x| ' if name in _MAGNITUDE else ''
    if level >= failed:
        return 'failed', f'{sign}>= {failed:g}'
    if level >= degraded:
        return 'degraded', f'{sign}>= {degraded:g}'
    return 'healthy', healthy_range(name)


_DISCRETE = ('jam', 'spool_stuck')


def expected_verdicts(injected: Mapping[str, object]) -> Dict[str, Tuple[str, ...]]:
    """Return, per identified name, the verdicts that are right for the injected truth.

    ``injected``: the degradations of the run (name: value; the others healthy). Each
    continuous one is right at the verdict its thresholds give its true value; a supply
    that is healthy may also be ``not identified`` (the run shows the supply only once
    its stall torque nears the manoeuvre's load). A jam or a stuck spool injected is
    ``failed`` and makes every other estimate ``not identified`` (the run is dominated
    by it); without one, both are ``healthy``.
    """
    discrete = [name for name in _DISCRETE if injected.get(name)]
    right = {}
    for name in HEALTHY_VALUES:
        if discrete:
            right[name] = ('failed',) if name in discrete else ('not identified',)
        elif name in _DISCRETE:
            right[name] = ('healthy',)
        else:
            judged = verdict(name, injected.get(name, HEALTHY_VALUES[name]))[0]
            right[name] = (judged, 'not identified') if (
                name == 'supply_factor' and judged == 'healthy') else (judged,)
    return right


def verdicts_right(verdicts: Mapping[str, Mapping[str, str]],
                   injected: Mapping[str, object]) -> bool:
    """Return True when every verdict (``Identification.verdicts``) is a right one."""
    right = expected_verdicts(injected)
    return all(verdicts[name]['verdict'] in right[name] for name in right if name in verdicts)
