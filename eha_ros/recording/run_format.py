"""The eha_ros run-file format: its names, constants and what a run read back holds.

A run file is a rosbag2-compatible MCAP file (a bag directory of split parts or one
file) that ``eha_node`` (``eha_ros.recording.run_recorder``) and ``eha_sim --mcap``
write and ``eha_replay`` re-runs (``eha_ros.sim.replay``). This module names what is in
it: the topics of a run (:func:`run_topics`), the identity (:class:`RunInfo`), the
step table's sources and the metadata records; and what a reader gives (:class:`Run`).
The readers are ``eha_ros.recording.run_file`` (a run at once, its parts and identity)
and ``eha_ros.recording.run_stream`` (a run in windows). The format is described in
docs/run_file.md.
"""

from dataclasses import asdict, dataclass, field
import json
import math
from typing import Dict, List, Optional, Tuple

import numpy as np

from .cdr import CdrDecodeError, decode_float64
from .input_messages import input_topics, InputTopic
from ..model.actuators import Actuators
from ..model.outputs import Output, output_key, OUTPUT_TOPICS, OutputTopic

__all__ = [
    'DIAGNOSTICS_TOPIC', 'EVENT_KINDS', 'EVENT_SOURCES', 'FORMAT_3_INPUTS',
    'FORMAT_3_INPUT_SOURCES', 'FORMAT_VERSION', 'GAP_NAME', 'IDENTITY_PARAMETERS',
    'INPUT_LOSSES_NAME', 'INPUT_SOURCE_BASE', 'InputStream', 'METADATA_NAME',
    'OUTPUT_SOURCE_BASE', 'PARAMETER_EVENTS_TOPIC', 'RECORD_TOPIC_LOSSES_NAME',
    'RELOCATED_NAME', 'RUN_KEY', 'Run',
    'RunFileError', 'RunInfo', 'SOURCE_ACTIVATED', 'SOURCE_COMMAND',
    'SOURCE_COMMAND_UNDECODABLE', 'SOURCE_DEACTIVATED', 'SOURCE_END', 'SOURCE_FAILED',
    'SOURCE_LOAD', 'SOURCE_LOAD_UNDECODABLE', 'SOURCE_MARK', 'SOURCE_PARAMETERS',
    'SOURCE_RESET', 'SOURCE_RESUMED', 'TABLE_PERIOD_S', 'describe_topics', 'output_keys',
    'run_topics', 'steps_topic', 'undecodable_role',
]

FORMAT_VERSION = 4
METADATA_NAME = 'eha_ros'
# Written when the recorder moved the run to a new file (the old one left its path).
RELOCATED_NAME = 'eha_ros_relocated'
RUN_KEY = 'run'  # the key of the identity JSON in the metadata record
PARAMETER_EVENTS_TOPIC = '/parameter_events'
DIAGNOSTICS_TOPIC = '/diagnostics'
TABLE_PERIOD_S = 0.1
SOURCE_COMMAND, SOURCE_LOAD, SOURCE_PARAMETERS = 0, 1, 2
SOURCE_MARK, SOURCE_END = 4, 5  # 3 is format 1's "output run" (aligned by position)
# Format 3: ``(6, count, first)``: steps first .. first + count - 1 failed (no state).
SOURCE_FAILED = 6
# Format 3: an input recorded on its ``undecodable`` channel (not a plain Float64 payload).
SOURCE_COMMAND_UNDECODABLE, SOURCE_LOAD_UNDECODABLE = 7, 8
# Format 4: input topic i of ``RunInfo.input_topic_table()`` has its rows under source
# INPUT_SOURCE_BASE + 2*i, and INPUT_SOURCE_BASE + 2*i + 1 for its undecodable channel.
INPUT_SOURCE_BASE = 1 << 20
# Format 3 and before: the two inputs of the one actuator, and their raw channels.
FORMAT_3_INPUT_SOURCES = {
    SOURCE_COMMAND: ('command', False), SOURCE_LOAD: ('load_torque', False),
    SOURCE_COMMAND_UNDECODABLE: ('command', True), SOURCE_LOAD_UNDECODABLE: ('load_torque', True)}
FORMAT_3_INPUTS = (InputTopic('command', 'command', 'std_msgs/msg/Float64', 'command', 0),
                   InputTopic('load_torque', 'load_torque', 'std_msgs/msg/Float64', 'load', 0))
# Output topic i of ``RunInfo.output_topics`` has its rows under source 16 + i.
OUTPUT_SOURCE_BASE = 16
# Node parameters the identity states as its own fields, so ``parameters`` omits them.
IDENTITY_PARAMETERS = {'model': 'model', 'preset': 'preset', 'rate': 'rate_hz',
                       'use_sim_time': 'sim_time'}
# ``(9, gap, step)``: the recording resumed after gap number ``gap`` (counted from 1) with
# ``step`` steps done; the steps after the last mark before it up to ``step`` are not
# recorded (docs/run_file.md, "Gaps").
SOURCE_RESUMED = 9
# ``(10, time_ns, step)``, ``(11, ...)``, ``(12, ...)``: the node reset its actuators
# (``model.reset``), deactivated (every actuator to the watchdog's safe state, stepping
# stops, inputs not applied until the next activation) or activated, with ``step`` steps
# done. Each acts after the input rows before it in the table and before those after it.
SOURCE_RESET, SOURCE_DEACTIVATED, SOURCE_ACTIVATED = 10, 11, 12
EVENT_SOURCES = {SOURCE_RESET: 'reset', SOURCE_DEACTIVATED: 'deactivate',
                 SOURCE_ACTIVATED: 'activate'}
EVENT_KINDS = {kind: source for source, kind in EVENT_SOURCES.items()}
# A part that begins a recording again after a gap holds the record ``eha_ros_gap_<gap>``
# (``reason``, ``previous_part``), and so does every later part.
GAP_NAME = 'eha_ros_gap'
# The node's cumulative input losses (``totals``: JSON ``{'<role>/<kind>': count}``,
# ``step``, ``time_ns``), written again at every change; the last one counts.
INPUT_LOSSES_NAME = 'eha_ros_input_losses'
# The same for the recorded extras (``record_topics``): ``{'<topic>/<kind>': count}``.
RECORD_TOPIC_LOSSES_NAME = 'eha_ros_record_topic_losses'

_UINT8_ARRAY = 'std_msgs/msg/UInt8MultiArray'
_JOINT_STATE = 'sensor_msgs/msg/JointState'


class RunFileError(ValueError):
    """A file is missing, not an MCAP run file, or corrupt; the message says which."""


def _resolve(namespace, relative):
    return namespace.rstrip('/') + '/' + relative


def steps_topic(node: str) -> str:
    """Return the step table's topic for the node ``node`` (fully qualified name)."""
    return node.rstrip('/') + '/record/steps'


def undecodable_role(role: str) -> str:
    """Return the role of the raw channel of input ``role`` (its undecodable payloads)."""
    return role + '_undecodable'


def run_topics(node: str, names: Optional[Dict[str, str]] = None,
               output_topics=OUTPUT_TOPICS,
               inputs: Tuple[InputTopic, ...] = ()) -> Dict[str, Tuple[str, str]]:
    """
    Return ``{role: (topic, type)}`` of every topic of a run of node ``node``.

    Roles: each input topic's of ``inputs`` (default ``command`` and ``load_torque``),
    their raw channels (``undecodable_role``: the input's topic + ``/undecodable``), the
    role of each output topic (``joint_states``, ``friction_torque`` ...), ``diagnostics``,
    ``parameter_events`` and ``steps``. Topic names are the node's default names resolved
    in its namespace, unless ``names`` (``{role: topic}``, the node's actual, possibly
    remapped, names) says otherwise.
    """
    namespace = node.rsplit('/', 1)[0] or '/'
    inputs = inputs or FORMAT_3_INPUTS
    topics = {topic.role: (_resolve(namespace, topic.topic), topic.msg_type)
              for topic in inputs}
    for topic in output_topics:
        topics[topic.role] = (_resolve(namespace, topic.topic), topic.msg_type)
    topics['diagnostics'] = (DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
    topics['parameter_events'] = (PARAMETER_EVENTS_TOPIC, 'rcl_interfaces/msg/ParameterEvent')
    topics['steps'] = (steps_topic(node), 'std_msgs/msg/UInt64MultiArray')
    names = names or {}
    for role, topic in names.items():
        if role in topics:
            topics[role] = (topic, topics[role][1])
    for topic in inputs:
        raw_role = undecodable_role(topic.role)
        topics[raw_role] = (names.get(raw_role, topics[topic.role][0] + '/undecodable'),
                            _UINT8_ARRAY)
    return topics


def describe_topics(output_topics) -> List[dict]:
    """Return the ``RunInfo.output_topics`` entries of ``outputs.OutputTopic`` rows."""
    return [{'role': t.role, 'topic': t.topic, 'type': t.msg_type, 'actuator': t.actuator,
             'outputs': [{'name': o.name, 'unit': o.unit, 'attribute': o.attribute,
                          'field': o.field} for o in t.outputs]} for t in output_topics]


@dataclass
class RunInfo:
    """What identifies a run, stored once as JSON in the file's ``eha_ros`` metadata.

    ``node`` (fully qualified name), ``version`` (of eha_ros), ``model``, ``preset``,
    ``rate_hz`` (model steps per second), ``dt_s`` (the model step the model used, as
    the float it was), ``substeps`` (second-order sub-steps per step), ``sim_time``
    (the node followed ``/clock``), ``start_time_ns`` (ROS time when recording began; 0
    under sim time before the first ``/clock``), ``topics`` (``{role: topic}`` of every
    topic actually used, so remapped names are found), ``output_topics`` (the output
    topics in step-table order: role, type, actuator and the quantities each carries,
    from ``eha_ros.outputs``), ``parameters`` (every parameter at start except those
    stated above: ``IDENTITY_PARAMETERS``), ``actuators`` (the node's actuator names in
    order; empty before format 4: one actuator, ``joint_name``), ``record_topics`` (the
    other nodes' topics recorded as they came, ``[{'topic', 'type'}]``: not inputs, not
    replayed; none in a file without the key), ``source`` (``eha_node`` or ``eha_sim``)
    and ``format`` (:data:`FORMAT_VERSION`).
    """

    node: str
    version: str
    model: str
    preset: str
    rate_hz: float
    dt_s: float
    substeps: int
    sim_time: bool
    parameters: Dict[str, object]
    start_time_ns: int = 0
    topics: Dict[str, str] = field(default_factory=dict)
    output_topics: List[dict] = field(default_factory=lambda: describe_topics(OUTPUT_TOPICS))
    actuators: List[str] = field(default_factory=list)
    record_topics: List[dict] = field(default_factory=list)
    source: str = 'eha_node'
    format: int = FORMAT_VERSION  # noqa: A003  (the JSON key)

    def to_json(self) -> str:
        """Return the identity as the JSON text the file stores."""
        return json.dumps(asdict(self), sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> 'RunInfo':
        """Read the identity back, checking every field's type.

        :raises ValueError: if the text is not JSON or a field is missing or mistyped.
        """
        data = json.loads(text)
        if not isinstance(data, dict):
            raise ValueError('the identity is not a JSON object')
        types = {'node': str, 'version': str, 'model': str, 'preset': str,
                 'rate_hz': (int, float), 'dt_s': (int, float), 'substeps': int,
                 'sim_time': bool, 'parameters': dict, 'start_time_ns': int,
                 'topics': dict, 'output_topics': list, 'source': str, 'format': int}
        for key, kind in types.items():
            if not isinstance(data.get(key), kind) or (
                    kind is int and isinstance(data.get(key), bool)):
                raise ValueError(f'identity field {key!r}: missing or not a '
                                 f'{getattr(kind, "__name__", "number")}')
        known = {key: data[key] for key in types}
        actuators = data.get('actuators', [])
        if not (isinstance(actuators, list) and all(isinstance(a, str) for a in actuators)):
            raise ValueError("identity field 'actuators': not a list of names")
        known['actuators'] = actuators
        extras = data.get('record_topics', [])
        if not (isinstance(extras, list) and all(
                isinstance(e, dict) and isinstance(e.get('topic'), str)
                and isinstance(e.get('type'), str) for e in extras)):
            raise ValueError("identity field 'record_topics': not a list of {topic, type}")
        known['record_topics'] = [{'topic': e['topic'], 'type': e['type']} for e in extras]
        known['rate_hz'], known['dt_s'] = float(known['rate_hz']), float(known['dt_s'])
        return cls(**known)

    def all_parameters(self) -> Dict[str, object]:
        """Return every parameter at start, the identity's own fields included."""
        return {**{name: getattr(self, key) for name, key in IDENTITY_PARAMETERS.items()},
                **self.parameters}

    def actuator_set(self) -> Actuators:
        """Return the run's ``Actuators`` (before format 4: the one ``joint_name``)."""
        return Actuators(self.actuators or [self.parameters.get('joint_name', 'eha')])

    def input_topic_table(self) -> Tuple[InputTopic, ...]:
        """Return the run's input topics (before format 4: ``command``, ``load_torque``)."""
        if self.format < 4:
            return FORMAT_3_INPUTS
        return input_topics(self.actuator_set())

    def output_topic_table(self) -> Tuple[OutputTopic, ...]:
        """Return the file's output topics as ``eha_ros.outputs.OutputTopic`` rows.

        ``topic`` is the node's relative name (``topics`` holds the names it used).
        """
        defaults = {topic.role: topic.topic for topic in OUTPUT_TOPICS}  # before format 4
        rows = []
        for entry in self.output_topics:
            topic = entry.get('topic', defaults.get(entry['role'], entry['role']))
            outputs = tuple(Output(o['name'], o['unit'], o['attribute'], topic, entry['type'],
                                   o['field']) for o in entry['outputs'])
            rows.append(OutputTopic(entry['role'], topic, entry['type'], outputs,
                                    entry.get('actuator', '')))
        return tuple(rows)


# -- reading a run ------------------------------------------------------------------------

@dataclass
class InputStream:
    """One input role: per message its receive time [ns], steps done then, raw CDR.

    ``receive_time_ns``: when the node took it; ``age_ns``: how long before that it arrived
    (the message's log time less its publish time). ``data`` is the payload exactly as the
    node received it; ``undecodable`` says, per message, that it was recorded on the
    role's ``undecodable`` channel (not a plain ``Float64`` payload; the node decoded it
    as it decodes any payload, and most such payloads are rejected).
    """

    receive_time_ns: list = field(default_factory=list)
    steps_done: list = field(default_factory=list)
    data: list = field(default_factory=list)
    undecodable: list = field(default_factory=list)
    age_ns: list = field(default_factory=list)

    def values(self) -> list:
        """Return (value or None when rejected) per message of a ``Float64`` input."""
        decoded = []
        for data in self.data:
            try:
                value = decode_float64(data)
            except CdrDecodeError:
                value = None
            decoded.append(value if value is not None and math.isfinite(value) else None)
        return decoded


@dataclass
class Run:
    """A run file loaded for replay.

    ``info``: the :class:`RunInfo`; ``parameters``: every parameter at start
    (``RunInfo.all_parameters``); ``parameter_changes``: ``(steps_done, time_ns, {name:
    value})`` in order, each first used by step ``steps_done + 1``; ``inputs``:
    ``{'command': InputStream, 'load_torque': InputStream}`` (only the messages whose
    step is known); ``output_steps``: the steps every output topic has a message of
    (int64 array, increasing); ``outputs``: ``{quantity: array}`` for the quantities of
    the file's output topics (one element per output step), plus ``output_time_ns``
    (log time of the first output topic's message) and ``stamp_ns`` (the JointState
    stamp); ``steps``: the last step the file describes completely; ``complete``: the
    file had its index (False: read by scanning a cut file); ``closed``: the recorder
    closed it cleanly (its end row is present); ``topics``: ``{role: topic}``
    (``run_topics``); ``failed_steps``: the steps the node's model refused (int64 array,
    up to ``steps``); ``node_steps``: the steps the node ran in all, when the file knows
    it (format 3, closed), else None; ``relocated``: the ``eha_ros_relocated`` record
    (``previous_path``, ``reason``, ``step``) when the recorder moved the run to this
    file, else None; ``disagreements``: ``{output key: outputs}`` where two topics carrying
    the same quantity of the same step differ (none in a sound file); ``first_step``: the
    steps before the first this holds (0: the run from its start; a window of
    ``iter_run`` holds steps ``first_step + 1`` to ``steps``).

    What the node did not do as asked, known once the file is read to its end (the last window
    of ``iter_run``; the others leave them empty): ``input_losses``, the node's cumulative
    ``{'<role>/<kind>': count}`` of inputs it lost (``lost``: reported lost by the middleware
    on the way; ``oversized``: refused on their size, unread; the non-zero ones), as last
    recorded; ``skipped_steps``, the steps the node's clock lock skipped (clock leaps), as its
    last recorded timing status says; ``gaps``, the recording gaps, each ``{'first_step',
    'last_step', 'reason'}``: steps not recorded because the recorder could not write (a full
    disk), after which it resumed in a new part. The run is then the steps before the first gap
    (``steps``), the only ones whose model state the file determines; ``recorded_steps`` is the
    last mark of the whole file (the steps recorded after the last gap included), None without
    a gap.

    ``record_topics``: the messages of each recorded extra in the file, ``{topic: count}``
    (of the identity's ``record_topics``; counted as the file is read, so known on the last
    window), and ``record_topic_losses`` its losses as last recorded
    (``{'<topic>/<kind>': count}``, the non-zero ones).

    ``events``: the node's resets and lifecycle transitions, ``(steps done, kind, time_ns,
    inputs before)`` in order, ``kind`` one of ``EVENT_SOURCES``' (``reset``,
    ``deactivate``, ``activate``), ``inputs before`` the input messages of the run (in the
    node's order, ``sim.replay.input_events``) taken before it.

    Output keys are the quantities' names in a one-actuator run, ``<actuator>/<quantity>``
    in a run of several (``outputs.output_key``); ``inputs`` has a stream per input topic
    of the run (``RunInfo.input_topic_table``).
    """

    path: str
    info: RunInfo
    parameters: dict
    parameter_changes: list
    inputs: dict
    output_steps: np.ndarray
    outputs: dict
    steps: int
    complete: bool
    closed: bool
    topics: dict
    failed_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    node_steps: Optional[int] = None
    relocated: Optional[dict] = None
    disagreements: Dict[str, int] = field(default_factory=dict)
    first_step: int = 0
    input_losses: Dict[str, int] = field(default_factory=dict)
    gaps: List[dict] = field(default_factory=list)
    recorded_steps: Optional[int] = None
    skipped_steps: int = 0
    events: List[Tuple[int, str, int, int]] = field(default_factory=list)
    record_topics: Dict[str, int] = field(default_factory=dict)
    record_topic_losses: Dict[str, int] = field(default_factory=dict)


def output_keys(topic: OutputTopic, actuators: Actuators) -> List[str]:
    """Return the output keys the messages of ``topic`` carry in a run of ``actuators``."""
    if topic.actuator or topic.msg_type != _JOINT_STATE:
        return [output_key(topic.actuator, row.name) for row in topic.outputs]
    return [actuators.key(i, row.name) for i in range(len(actuators)) for row in topic.outputs]
