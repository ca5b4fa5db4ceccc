"""The actuators of one node: their names, parameter names and topic names.

A node runs one actuator or several, named by its ``actuators`` parameter (default: one,
named by ``joint_name``). With one actuator every name is today's: parameters
``static_friction_nm``, topics ``command``, ``friction/torque``. With several, each
actuator's own parameters and topics carry its name: parameter
``left_aileron.static_friction_nm`` (nested under ``left_aileron:`` in a params file),
topics ``left_aileron/command``, ``left_aileron/friction/torque``. The node-level
parameters are then the defaults every actuator starts from. Faults are per actuator:
``fault.jam``, or ``left_aileron.fault.jam`` (``model.faults.FAULT_INFO``), healthy by
default.

An actuator name is a ROS name token (a letter, then letters, digits and underscores),
so that it is valid in both a parameter name and a topic name, and names are unique.

Pure data: no rclpy, no numpy.
"""

import re
from typing import Dict, Iterable, Mapping, Tuple

from .faults import FAULT_INFO, Faults, HEALTHY
from .outputs import output_key
from .parameters import (EhaParameters, PARAMETER_INFO, ParameterError,
                         preset as make_preset, PRESETS)

__all__ = ['Actuators', 'check_actuator_names', 'FAULT_PREFIX']

FAULT_PREFIX = 'fault.'  # a fault's parameters: fault.jam, <actuator>.fault.jam

_TOKEN = re.compile(r'[A-Za-z][A-Za-z0-9_]*\Z')


def check_actuator_names(names: Iterable[str]) -> Tuple[str, ...]:
    """Return ``names`` as a tuple once they are valid actuator names.

    :raises ParameterError: (``actuators``) if there is none, one is not a ROS name token,
        or one repeats.
    """
    names = tuple(names)
    if not names:
        raise ParameterError('actuators', 'at least one actuator name', list(names))
    for name in names:
        if not isinstance(name, str) or not _TOKEN.match(name):
            raise ParameterError('actuators', 'names of a letter then letters, digits or '
                                 'underscores (usable in topic and parameter names)', name)
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ParameterError('actuators', 'names that do not repeat', repeated)
    return names


class Actuators:
    """The ordered actuator names of a node and the names derived from them.

    ``names``: the actuators in ``actuators`` order (the order of every array and of the
    ``Float64MultiArray`` inputs); ``prefixed``: whether per-actuator names carry the
    actuator's name (a node of several actuators).
    """

    def __init__(self, names: Iterable[str]) -> None:
        """Check and keep ``names`` (``check_actuator_names``)."""
        self.names = check_actuator_names(names)
        self.prefixed = len(self.names) > 1
        self.index: Dict[str, int] = {name: i for i, name in enumerate(self.names)}

    def __len__(self) -> int:
        """Return the number of actuators."""
        return len(self.names)

    def parameter(self, i: int, name: str) -> str:
        """Return the ROS name of actuator ``i``'s parameter ``name``."""
        return f'{self.names[i]}.{name}' if self.prefixed else name

    def topic(self, i: int, relative: str) -> str:
        """Return the relative topic name of actuator ``i``'s topic ``relative``."""
        return f'{self.names[i]}/{relative}' if self.prefixed else relative

    def label(self, i: int) -> str:
        """Return actuator ``i``'s prefix in output keys: its name, empty when alone."""
        return self.names[i] if self.prefixed else ''

    def key(self, i: int, quantity: str) -> str:
        """Return the output key of actuator ``i``'s ``quantity`` (``outputs.output_key``)."""
        return output_key(self.label(i), quantity)

    def fault_parameter(self, i: int, name: str) -> str:
        """Return the ROS name of actuator ``i``'s fault ``name`` (``[<actuator>.]fault.x``)."""
        return self.parameter(i, FAULT_PREFIX + name)

    def split_fault(self, name: str) -> Tuple[int, str]:
        """Return ``(actuator index, fault)`` of a fault parameter's name, or (-1, name)."""
        actuator, dot, rest = name.partition('.') if self.prefixed else ('', '.', name)
        if dot and (actuator in self.index or not self.prefixed) and \
                rest.startswith(FAULT_PREFIX) and rest[len(FAULT_PREFIX):] in FAULT_INFO:
            return self.index.get(actuator, 0), rest[len(FAULT_PREFIX):]
        return -1, name

    def fault_sets(self, values: Mapping[str, object]) -> Tuple[Faults, ...]:
        """Return each actuator's ``Faults`` from ``{parameter name: value}`` (healthy if absent).

        :raises ParameterError: named as the ROS parameter (``rudder.fault.jam``).
        """
        sets = []
        for i in range(len(self.names)):
            given = {name: values[self.fault_parameter(i, name)] for name in FAULT_INFO
                     if self.fault_parameter(i, name) in values}
            try:
                sets.append(HEALTHY.replace(**given))
            except ParameterError as error:
                raise self.renamed(i, error) from None
        return tuple(sets)

    def renamed(self, i: int, error: ParameterError) -> ParameterError:
        """Return ``error`` (of a physical parameter or ``fault.<name>``) named for actuator i."""
        return ParameterError(self.parameter(i, error.name), error.rule, error.value)

    def split_parameter(self, name: str) -> Tuple[int, str]:
        """Return ``(actuator index, physical parameter)`` of a parameter name, or (-1, name).

        ``left_aileron.static_friction_nm`` gives (its index, ``static_friction_nm``); in a
        one-actuator node a physical parameter's own name gives (0, name).
        """
        if self.prefixed:
            actuator, dot, rest = name.partition('.')
            if dot and actuator in self.index and rest in PARAMETER_INFO:
                return self.index[actuator], rest
        elif name in PARAMETER_INFO:
            return 0, name
        return -1, name

    def split_changes(self, changes: Mapping[str, object]) -> Tuple[Dict[int, dict],
                                                                    Dict[int, dict]]:
        """Return ``({i: {physical: value}}, {i: {fault: value}})`` of ``{ROS name: value}``.

        Names of neither kind (``publish_divider``...) are left out.
        """
        physical, faults = {}, {}
        for name, value in changes.items():
            i, parameter = self.split_parameter(name)
            if i >= 0:
                physical.setdefault(i, {})[parameter] = value
                continue
            i, fault = self.split_fault(name)
            if i >= 0:
                faults.setdefault(i, {})[fault] = value
        return physical, faults

    def parameter_values(self, given: Mapping[str, object]) -> Dict[str, object]:
        """Return the preset and every physical parameter of the node and each actuator.

        ``given``: the values set explicitly (a params file, ``-p``) by ROS name: ``preset``
        and the physical parameters at node level, ``<actuator>.preset`` and
        ``<actuator>.<parameter>``. The rule: the node's preset is ``preset`` (default
        ``reversible``); a node-level parameter is its given value, else its preset's; an
        actuator's is its own given value, else the node-level value if that was given,
        else its own preset's (``<actuator>.preset``, default the node's).

        :raises ParameterError: naming a preset that does not exist.
        """
        node_preset = self._preset(given, 'preset', 'reversible')
        values = {'preset': node_preset}
        defaults = make_preset(node_preset).as_dict()
        for name in PARAMETER_INFO:
            values[name] = given.get(name, defaults[name])
        if self.prefixed:
            for i, actuator in enumerate(self.names):
                own_preset = self._preset(given, f'{actuator}.preset', node_preset)
                values[f'{actuator}.preset'] = own_preset
                own = make_preset(own_preset).as_dict()
                for name in PARAMETER_INFO:
                    full = self.parameter(i, name)
                    values[full] = given.get(full, given.get(name, own[name]))
        return values

    @staticmethod
    def _preset(given, name, default):
        value = given.get(name, default)
        if value not in PRESETS:
            raise ParameterError(name, 'one of ' + ', '.join(PRESETS), value)
        return value

    def parameter_sets(self, values: Mapping[str, object]) -> Tuple[EhaParameters, ...]:
        """Return each actuator's ``EhaParameters`` from ``{parameter name: value}``.

        :raises ParameterError: if a set breaks the library's rules (named as the ROS
            parameter, e.g. ``left_aileron.static_friction_nm``).
        """
        sets = []
        for i in range(len(self.names)):
            try:
                sets.append(EhaParameters(**{name: values[self.parameter(i, name)]
                                             for name in PARAMETER_INFO}))
            except ParameterError as error:
                raise self.renamed(i, error) from None
        return tuple(sets)
