"""eha_ros: a real-time electro-hydraulic flight-control actuator emulator.

The physics (this package's modules other than the ROS layers) never imports rclpy.
"""

from typing import Optional

from .model.actuator import ActuatorModel, InputError
from .model.first_order import FirstOrderModel
from .model.parameters import EhaParameters, ParameterError, preset, PRESETS
from .model.second_order import SecondOrderModel
from .model.state import ActuatorState

__all__ = [
    'ActuatorModel', 'ActuatorState', 'EhaParameters', 'FirstOrderModel', 'InputError',
    'MODEL_NAMES', 'ParameterError', 'PRESETS', 'SecondOrderModel', 'make_model', 'preset',
]

__version__ = '0.1.0'

_MODELS = {m.name: m for m in (FirstOrderModel, SecondOrderModel)}
MODEL_NAMES = tuple(_MODELS)


def make_model(name: str, params: Optional[EhaParameters] = None,
               dt: float = 1.0e-3) -> ActuatorModel:
    """Return the ``first_order`` or ``second_order`` model with ``params`` and step ``dt``."""
    if name not in _MODELS:
        raise ValueError(f'model: must be one of {", ".join(_MODELS)} (got {name!r})')
    return _MODELS[name](params, dt)
