"""eha_ros: a real-time electro-hydraulic flight-control actuator emulator.

The physics (``eha_ros.model``) never imports rclpy. The names below are imported when
first used, so that a command's ``--help`` or argument errors do not load the compiled
kernels (docs/architecture.md).
"""

import importlib
from typing import Optional, TYPE_CHECKING

if TYPE_CHECKING:
    from .model.actuator import ActuatorModel
    from .model.parameters import EhaParameters

__all__ = [
    'ActuatorModel', 'ActuatorState', 'EhaParameters', 'FirstOrderModel', 'InputError',
    'MODEL_NAMES', 'ParameterError', 'PRESETS', 'SecondOrderModel', 'make_model', 'preset',
]

__version__ = '0.1.0'

# The ``name`` of each model class, in this order (test/model/test_package.py checks it).
MODEL_NAMES = ('first_order', 'second_order')

_LAZY = {
    'ActuatorModel': 'model.actuator', 'InputError': 'model.actuator',
    'FirstOrderModel': 'model.first_order', 'SecondOrderModel': 'model.second_order',
    'EhaParameters': 'model.parameters', 'ParameterError': 'model.parameters',
    'preset': 'model.parameters', 'PRESETS': 'model.parameters',
    'ActuatorState': 'model.state',
}


def __getattr__(name):
    """Import one of ``__all__`` from its module when it is first used."""
    if name not in _LAZY:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module('.' + _LAZY[name], __name__), name)
    globals()[name] = value
    return value


def make_model(name: str, params: Optional['EhaParameters'] = None,
               dt: float = 1.0e-3) -> 'ActuatorModel':
    """Return the ``first_order`` or ``second_order`` model with ``params`` and step ``dt``."""
    if name not in MODEL_NAMES:
        raise ValueError(f'model: must be one of {", ".join(MODEL_NAMES)} (got {name!r})')
    return __getattr__('FirstOrderModel' if name == 'first_order' else 'SecondOrderModel')(
        params, dt)
