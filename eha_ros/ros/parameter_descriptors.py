"""ROS parameter descriptors of the ``eha`` node: every model parameter and the node's own.

Physical parameters (``PARAMETER_INFO``) are doubles, changeable at runtime; their
description carries the unit and the paper's symbol, their ``additional_constraints`` the
library's rules (``parameter_rule``) and their ``FloatingPointRange`` the ends of the
library's interval (``PARAMETER_RANGES``). A ROS range includes its ends: the library's
validation in the node's on-set callback enforces an open end (strict positivity, THM <
pi) and ``TFRd0 <= TFRs0``, and gives the reason of a rejection. In a node of several
actuators each has ``<actuator>.preset`` (read-only) and
``<actuator>.<physical parameter>``. The node's own parameters, their defaults and which
are read-only: docs/node.md, "Parameters".

Names and types: a name the node does not declare is an ``UndeclaredParameterError`` (a
``ParameterNotDeclaredException``) saying which declared name it evidently misspells
(``close_matches``); an integer given for a double parameter is the double it means
(``as_declared_type``).
"""

import difflib
import math
from typing import Dict, Iterable, Optional

from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType)
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.parameter import Parameter

from ..model.faults import FAULT_BOOLEANS, FAULT_CHOICES, FAULT_INFO, FAULT_RANGES, SEED_MAX
from ..model.parameters import PARAMETER_INFO, PARAMETER_RANGES, parameter_rule
from ..recording.bag_directory import split_limit_rule

__all__ = ['as_declared_type', 'close_matches', 'MISSPELLING_CUTOFF',
           'NODE_PARAMETER_DEFAULTS', 'fault_descriptor', 'node_descriptors',
           'physical_descriptor', 'preset_descriptor', 'UndeclaredParameterError']

# difflib's similarity ratio from which an unknown name is taken as a misspelling of a
# declared one: 'kp_a_per_radd' -> 'kp_a_per_rad' (0.96), 'static_friction' ->
# 'static_friction_nm' (0.91), 'modle' -> 'model' (0.8); 'kp' (0.29 to 'kp_a_per_rad')
# or another node's 'frame_id' are not.
MISSPELLING_CUTOFF = 0.8

# In declaration order; the defaults of actuators ([joint_name]) and per_actuator_topics
# (true for one actuator) follow from the parameters before them.
NODE_PARAMETER_DEFAULTS = {
    'model': 'first_order',
    'preset': 'reversible',
    'rate': 1000.0,
    'publish_divider': 1,
    'joint_name': 'eha',
    'actuators': None,
    'per_actuator_topics': None,
    'input_reliability': 'reliable',
    'command_timeout_s': 0.0,
    'on_command_loss': 'hold',
    'record': True,
    'record_dir': 'eha_runs',
    'record_max_duration_s': 600.0,
    'record_max_size_mb': 0.0,
    'record_topics': [],
    'take_name': '',
}


def physical_descriptor(name, full_name=None):
    """Return the ``ParameterDescriptor`` of physical parameter ``name``.

    ``full_name``: the ROS name when it is one actuator's (``left_aileron.<name>``).
    """
    symbol, unit, description = PARAMETER_INFO[name]
    bounds = PARAMETER_RANGES[name]
    return ParameterDescriptor(
        name=full_name or name, type=ParameterType.PARAMETER_DOUBLE,
        description=f'{description} [{unit}], paper symbol {symbol}',
        additional_constraints=f'{parameter_rule(name)}; validated with the model rules, '
                               'applied between two model steps',
        floating_point_range=[FloatingPointRange(
            from_value=bounds.low, to_value=bounds.high, step=0.0)])


def fault_descriptor(name, full_name):
    """Return the descriptor of fault ``name`` (``model.faults``) as parameter ``full_name``.

    Booleans and ``oscillation_mode``/``oscillation_at`` act at once; ``runaway`` and
    ``seed`` are integers; the magnitudes ramp over ``fault.ramp_s``. The range is the
    fault's own; ``runnable.check_runnable`` adds what the model and the step allow.
    """
    unit, rule, description = FAULT_INFO[name]
    shown = f'fault: {description}' + (f' [{unit}]' if unit not in ('', '1', 'bool') else '')
    fields = {'name': full_name, 'description': shown,
              'additional_constraints': f'{rule}; validated, applied between two steps'}
    if name in FAULT_BOOLEANS:
        return ParameterDescriptor(type=ParameterType.PARAMETER_BOOL, **fields)
    if name in FAULT_CHOICES:
        return ParameterDescriptor(type=ParameterType.PARAMETER_STRING, **fields)
    if name in ('runaway', 'seed'):
        low, high = (-1, 1) if name == 'runaway' else (0, SEED_MAX)
        return ParameterDescriptor(
            type=ParameterType.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=low, to_value=high, step=1)], **fields)
    low, high = FAULT_RANGES[name][:2]
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)],
        **fields)


def preset_descriptor(name='preset'):
    """Return the descriptor of a ``preset`` parameter (the node's or an actuator's)."""
    return ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_STRING, read_only=True,
        description='reversible | irreversible: supplies the default parameters (the '
                    'efficiencies EtOJ and EtAJ)',
        additional_constraints='reversible | irreversible')


def node_descriptors():
    """Return ``{name: ParameterDescriptor}`` of the node's own parameters."""
    return {
        'model': ParameterDescriptor(
            name='model', type=ParameterType.PARAMETER_STRING, read_only=True,
            description='actuator model: first_order (degraded, inertia neglected) or '
                        'second_order (reference, sub-stepped)',
            additional_constraints='first_order | second_order'),
        'preset': preset_descriptor(),
        'rate': ParameterDescriptor(
            name='rate', type=ParameterType.PARAMETER_DOUBLE, read_only=True,
            description='model steps per second [Hz]; the model step is 1/rate',
            additional_constraints='> 0, and 1/rate <= 1 s (the model step limit)',
            floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=math.inf, step=0.0)]),
        'publish_divider': ParameterDescriptor(
            name='publish_divider', type=ParameterType.PARAMETER_INTEGER,
            description='publish the outputs every Nth model step',
            additional_constraints='>= 1',
            integer_range=[IntegerRange(from_value=1, to_value=2 ** 31 - 1, step=1)]),
        'joint_name': ParameterDescriptor(
            name='joint_name', type=ParameterType.PARAMETER_STRING, read_only=True,
            description='joint name in the published sensor_msgs/JointState'),
        'actuators': ParameterDescriptor(
            name='actuators', type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description='the actuator names, in the order of the Float64MultiArray inputs; '
                        'default [joint_name]; several: parameters <name>.<parameter>, '
                        'topics <name>/<topic>',
            additional_constraints='unique names of a letter, then letters, digits or '
                                   'underscores'),
        'per_actuator_topics': ParameterDescriptor(
            name='per_actuator_topics', type=ParameterType.PARAMETER_BOOL, read_only=True,
            description="also publish each actuator's outputs on its own topics "
                        '(friction/torque, ...); default true for one actuator, false for '
                        'several (joint_states and actuator_states carry them all)'),
        'input_reliability': ParameterDescriptor(
            name='input_reliability', type=ParameterType.PARAMETER_STRING, read_only=True,
            description='QoS of the input subscriptions: reliable (delivers and '
                        'acknowledges every input of a reliable publisher; best-effort '
                        'publishers cannot connect) or best_effort (matches every publisher, '
                        'no retransmission)',
            additional_constraints='reliable | best_effort'),
        'command_timeout_s': ParameterDescriptor(
            name='command_timeout_s', type=ParameterType.PARAMETER_DOUBLE,
            description='command watchdog [s]: an actuator with no accepted command for '
                        'this long goes to on_command_loss until the next command; 0: off',
            additional_constraints='>= 0 [s]; counted in model steps',
            floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=math.inf, step=0.0)]),
        'on_command_loss': ParameterDescriptor(
            name='on_command_loss', type=ParameterType.PARAMETER_STRING,
            description='the safe state on command loss: hold (command = measured angle), '
                        'bypass (mode valve open: the surface floats), center (command 0)',
            additional_constraints='hold | bypass | center'),
        'record': ParameterDescriptor(
            name='record', type=ParameterType.PARAMETER_BOOL, read_only=True,
            description='record the run (inputs, outputs, parameters) to an MCAP file in '
                        'record_dir; eha_replay re-runs it'),
        'record_dir': ParameterDescriptor(
            name='record_dir', type=ParameterType.PARAMETER_STRING, read_only=True,
            description='directory of the runs (created if missing; relative to the '
                        'working directory); a bag directory per run, '
                        '<namespace>_<node>_<start time>/',
            additional_constraints='not empty'),
        'record_max_duration_s': ParameterDescriptor(
            name='record_max_duration_s', type=ParameterType.PARAMETER_DOUBLE, read_only=True,
            description="a new part of the run's bag directory every this many seconds of "
                        "log time [s] (rosbag2's max_bagfile_duration); 0: no limit",
            additional_constraints=split_limit_rule('record_max_duration_s'),
            floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=math.inf, step=0.0)]),
        'record_max_size_mb': ParameterDescriptor(
            name='record_max_size_mb', type=ParameterType.PARAMETER_DOUBLE, read_only=True,
            description='a new part when the open one reaches this size [MB] '
                        "(rosbag2's max_bagfile_size); 0: no limit",
            additional_constraints=split_limit_rule('record_max_size_mb'),
            floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=math.inf, step=0.0)]),
        'record_topics': ParameterDescriptor(
            name='record_topics', type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description="other nodes' topics recorded into the run's bag as they come, "
                        "each 'TOPIC:TYPE' (/aircraft/imu:sensor_msgs/msg/Imu); not inputs: "
                        'replay lists them and does not apply them',
            additional_constraints="absolute topic names, each once, none of the node's own "
                                   'recorded topics; installed message types (pkg/msg/Type)'),
        'take_name': ParameterDescriptor(
            name='take_name', type=ParameterType.PARAMETER_STRING,
            description='the bag directory in record_dir of the next take (~/start_take); '
                        'empty: take_<n>, the first free n',
            additional_constraints='a directory name, not a path'),
    }


class UndeclaredParameterError(ParameterNotDeclaredException):
    """Parameter names the node does not declare, each with the declared name it misspells.

    A ``ParameterNotDeclaredException``, so rclpy's parameter services answer a set with
    it as a failed result whose reason is this message.
    """

    def __init__(self, node: str, names: Dict[str, Optional[str]]) -> None:
        """Hold ``{name: declared name it evidently misspells, or None}`` of ``node``."""
        super().__init__(list(names))
        self.node = node
        self.names = dict(names)

    def __str__(self) -> str:
        """Return one line naming every undeclared name and what it likely meant."""
        return '; '.join(
            f'{name!r} is not a parameter of {self.node}'
            + (f' (did you mean {meant!r}?)' if meant else '')
            for name, meant in self.names.items())


def close_matches(names: Iterable[str], declared: Iterable[str],
                  cutoff: float = MISSPELLING_CUTOFF) -> Dict[str, Optional[str]]:
    """Return ``{name: the declared name it evidently misspells, or None}``.

    Case is ignored in the comparison (``Rate`` means ``rate``); the empty name matches
    nothing.
    """
    by_lower = {}
    for name in declared:
        by_lower.setdefault(name.lower(), name)
    matches = {}
    for name in names:
        found = difflib.get_close_matches(name.lower(), by_lower, n=1, cutoff=cutoff)
        matches[name] = by_lower[found[0]] if found else None
    return matches


def as_declared_type(parameter: Parameter, declared_type: int) -> Parameter:
    """Return ``parameter`` as the double it means if it is an integer for a double.

    :param declared_type: the ``ParameterType`` the parameter is declared with.
    """
    if (declared_type == ParameterType.PARAMETER_DOUBLE
            and parameter.type_ == Parameter.Type.INTEGER):
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    return parameter
