"""The emulator's outputs: one table of every quantity a step reports, and where it goes.

Each row of :data:`OUTPUTS` is one quantity of the model's ``ActuatorState`` after a
step: its name, unit, the state attribute it is read from, the (relative) ROS topic and
message type that carry it, the message field, and whether ``eha_sim`` writes it as a CSV
column. Everything that handles outputs reads this table: the node (publishers and
encoding), the run recorder and the run-file reader (``eha_ros.recording``), replay and
its report, ``eha_sim``'s ``SimulationResult`` and CSV columns, and the tests. A new
output is one new row here.

Several quantities may share a topic (``joint_states`` carries the measured angle,
velocity and motor torque in ``position``, ``velocity`` and ``effort``);
:data:`OUTPUT_TOPICS` groups the rows by topic, in the order of their first row: the
topics of one actuator. A topic's *role*,
the key the recorder and the run file use for it, is the name of its only quantity, or
its relative topic name when it carries several (``joint_states``).

A node with several actuators publishes every actuator in two messages per step: the
rows on ``joint_states`` in one ``JointState`` (a joint per actuator), and every other
row on ``actuator_states`` (:data:`ACTUATOR_STATES`: a ``JointState`` whose names are
``<actuator>/<quantity>`` and whose positions are the values, flags 0/1). Which rows
go there follows from the table (:data:`INTERNAL_OUTPUTS`).

Pure data: no rclpy, no numpy.
"""

from dataclasses import dataclass
from typing import Dict, Tuple

__all__ = ['ACTUATOR_STATES', 'BOOL', 'FLOAT64', 'INTERNAL_OUTPUTS', 'JOINT_OUTPUTS',
           'JOINT_STATE', 'JOINT_STATES', 'Output', 'OUTPUT_NAMES', 'OUTPUT_TOPICS', 'OUTPUTS',
           'OutputTopic', 'output', 'output_key']

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_STATES = 'joint_states'  # the topic of every actuator's position, velocity, effort
ACTUATOR_STATES = 'actuator_states'  # the topic of every actuator's other outputs
FLOAT64 = 'std_msgs/msg/Float64'
BOOL = 'std_msgs/msg/Bool'


@dataclass(frozen=True)
class Output:
    """One output quantity.

    ``name``: the quantity (as in the run file and replay reports); ``unit``: SI unit,
    ``0/1`` for a flag; ``attribute``: the ``ActuatorState`` attribute; ``topic``: the
    ROS topic relative to the node's namespace; ``msg_type``: its message type;
    ``field``: the message field (``data``, or a ``JointState`` sequence); ``csv``:
    whether ``eha_sim --csv`` writes it as a column.
    """

    name: str
    unit: str
    attribute: str
    topic: str
    msg_type: str
    field: str
    csv: bool = True

    @property
    def is_bool(self) -> bool:
        """True for a flag (a ``std_msgs/Bool``)."""
        return self.msg_type == BOOL


OUTPUTS: Tuple[Output, ...] = (
    # What the position sensor reads (the loop's feedback; theta unless a sensor fault).
    Output('measured_angle', 'rad', 'measured_angle', 'joint_states', JOINT_STATE,
           'position'),
    Output('velocity', 'rad/s', 'velocity', 'joint_states', JOINT_STATE, 'velocity'),
    Output('motor_torque', 'N*m', 'motor_torque', 'joint_states', JOINT_STATE, 'effort'),
    Output('friction_torque', 'N*m', 'friction_torque', 'friction/torque', FLOAT64, 'data'),
    Output('stuck', '0/1', 'stuck', 'friction/stuck', BOOL, 'data'),
    Output('aiding', '0/1', 'aiding', 'friction/aiding', BOOL, 'data', csv=False),
    Output('spool_position', 'm', 'spool_position', 'valve/spool_position', FLOAT64, 'data'),
    Output('pressure', 'Pa', 'pressure', 'valve/pressure', FLOAT64, 'data'),
    Output('current', 'A', 'current', 'servo/current', FLOAT64, 'data'),
    # The true output angle theta, apart from what the sensor reads.
    Output('angle', 'rad', 'angle', 'truth/angle', FLOAT64, 'data'),
    # The command and the load the step was given (the latest the node had taken when
    # it ran the step): what a monitor's twin follows. Not CSV columns: the CSV's
    # command and load_torque are the same values.
    Output('applied_command', 'rad', 'applied_command', 'applied/command', FLOAT64, 'data',
           csv=False),
    Output('applied_load', 'N*m', 'applied_load', 'applied/load', FLOAT64, 'data',
           csv=False),
)

OUTPUT_NAMES: Tuple[str, ...] = tuple(o.name for o in OUTPUTS)
# The rows on joint_states, and the others (on actuator_states for all actuators).
JOINT_OUTPUTS: Tuple[Output, ...] = tuple(o for o in OUTPUTS if o.topic == JOINT_STATES)
INTERNAL_OUTPUTS: Tuple[Output, ...] = tuple(o for o in OUTPUTS if o.topic != JOINT_STATES)


@dataclass(frozen=True)
class OutputTopic:
    """One output topic: its role, relative name, message type and the quantities on it.

    ``actuator``: the actuator a topic of one actuator's quantities belongs to in a node
    of several (its name); empty for a node's only actuator and for the topics of all
    actuators (``joint_states``, ``actuator_states``), whose messages name the actuators.
    """

    role: str
    topic: str
    msg_type: str
    outputs: Tuple[Output, ...]
    actuator: str = ''


def _group(outputs):
    topics: Dict[str, list] = {}
    for row in outputs:
        topics.setdefault(row.topic, []).append(row)
    groups = []
    for topic, rows in topics.items():
        if len({row.msg_type for row in rows}) != 1:
            raise ValueError(f'outputs table: topic {topic} has more than one message type')
        role = rows[0].name if len(rows) == 1 else topic
        groups.append(OutputTopic(role, topic, rows[0].msg_type, tuple(rows)))
    return tuple(groups)


OUTPUT_TOPICS: Tuple[OutputTopic, ...] = _group(OUTPUTS)


def output_key(actuator: str, quantity: str) -> str:
    """Return the key of one actuator's quantity: ``quantity``, or ``actuator/quantity``.

    A node's only actuator has no prefix (``actuator`` empty), so a one-actuator run's
    outputs keep the table's names.
    """
    return f'{actuator}/{quantity}' if actuator else quantity


def output(name: str) -> Output:
    """Return the row of quantity ``name``.

    :raises KeyError: if there is no such output.
    """
    for row in OUTPUTS:
        if row.name == name:
            return row
    raise KeyError(name)
