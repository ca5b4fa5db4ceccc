"""The ``eha`` node: the actuator model run in real time (or sim time) over ROS topics.

Run as ``eha_node --ros-args --params-file config/eha.yaml`` (``ros2 run eha_ros eha_node``).
Every topic is relative, so ``--ros-args -r __ns:=/left_tab`` moves a whole actuator.

Topics and QoS (every one KEEP_LAST, VOLATILE: a late joiner wants the live stream, not
history):

====================  =====================  ===========  =====  ==========================
topic                 type                   reliability  depth  why
====================  =====================  ===========  =====  ==========================
command (in)          std_msgs/Float64 [rad]  RELIABLE     10     a command sent once (a
                                                                 step) must not be lost;
                                                                 matches the default
                                                                 publisher QoS; the latest
                                                                 value wins
load_torque (in)      std_msgs/Float64 [N*m]  RELIABLE     10     as command
joint_states          sensor_msgs/JointState  RELIABLE     10     the ROS default: matches
                                                                 both reliable and
                                                                 best-effort subscribers;
                                                                 KEEP_LAST never blocks the
                                                                 model on a slow reader
friction/torque,      std_msgs/Float64        RELIABLE     10     as joint_states
servo/current,
valve/spool_position,
valve/pressure
friction/stuck,       std_msgs/Bool           RELIABLE     10     as joint_states
friction/aiding
/diagnostics          diagnostic_msgs/        RELIABLE     10     what diagnostic_aggregator
                      DiagnosticArray                            and rqt_robot_monitor use
====================  =====================  ===========  =====  ==========================

Positive ``load_torque`` resists positive rotation. ``joint_states`` carries position =
angle theta [rad], velocity omega [rad/s], effort = hydraulic motor torque T12 [N*m];
its stamp is the model time of the step expressed in ROS time (start time + n/rate), so
catch-up steps carry their own times. ``/diagnostics`` (absolute, by convention) is
published at 1 Hz of the steady clock, also under sim time.

Stepping: a timer at ``rate`` runs, at each tick, exactly the steps that are due from the
clock (``eha_ros.ros.clock_stepper``): rclpy drops late ticks, the next tick catches up, and
model time stays within one step of the clock over any run length. Real time uses the
steady clock; with ``use_sim_time`` the model advances in lock-step with ``/clock`` from
its first message (a paused clock pauses the model; a clock that jumps back is counted
and the model continues from its state). ``use_sim_time`` is read-only at runtime (a
set is refused with the reason: the clock is chosen at start). The timing status on
``/diagnostics`` says whether the clock lock is anchored in its ``clock_state`` value
(``waiting`` | ``locked``, ``eha_ros.ros.diagnostics``). Inputs take effect at the next
model step; parameter changes are validated with the library's rules and applied between two steps
(the executor is single-threaded). Outputs are published as exact CDR bytes
(``eha_ros.recording.cdr``): cheaper than rclpy message conversion, and what a recorder stores.

Outputs: one publisher per topic of the outputs table (``eha_ros.outputs.OUTPUT_TOPICS``),
each step's messages encoded from the model state by
``eha_ros.recording.output_messages.StepEncoder``; a new output is a row of that table.

Step count: ``model.steps`` is the one count of steps done. The clock lock
(``ClockStepper.due(now, done=model.steps)``) hands out the steps due beyond it, and
every step number the node publishes, logs or records is derived from it; a step that
failed (non-finite state refused) is counted by the model as a step done.

Recorder hook (for MCAP logging): ``EhaNode(recorder=obj)`` or ``attach_recorder(obj)``,
none by default. ``obj`` provides::

    on_start(info)                                # RunInfo (eha_ros.recording.run_file):
                                                  #   the run's identity and parameters
    on_input(role, data, receive_time_ns, step)   # every input as received, role
                                                  #   ``command`` or ``load_torque`` (raw
                                                  #   CDR, accepted or not); it is first
                                                  #   used by step ``step + 1``
    on_step(step, time_ns, payloads)              # the messages published for step
                                                  #   ``step``: {output topic role: CDR
                                                  #   bytes}, published at ``time_ns``
    on_step_failed(step, time_ns)                 # step ``step`` was refused (counted,
                                                  #   no state, nothing published)
    on_steps_done(steps, time_ns)                 # after each tick's steps: the count
                                                  #   of steps done (``model.steps``)
    on_diagnostics(data, time_ns, step)           # every /diagnostics message published
    on_parameters(changes, time_ns, step)         # {name: value} applied; effective as for
                                                  #   on_input
    close()                                       # at shutdown
    diagnostic_status()                           # optional: a status dict for
                                                  #   /diagnostics (``eha_ros.ros.diagnostics``);
                                                  #   the node logs it when not OK

``step`` is always a step count (``model.steps``): steps done for inputs, parameters and
diagnostics, the step just run for outputs. Times are ROS time [ns] (sim time under
``use_sim_time``). Everything is called from the executor thread; a call must be quick
(queue and write elsewhere).

``main`` records every run with ``eha_ros.recording.run_recorder.RunRecorder`` unless the parameter
``record`` is false: one MCAP file per run in ``record_dir`` (default ``eha_runs`` in the
working directory), named ``<namespace>_<node>_<start time>.mcap``; format in
``docs/run_file.md`` (``eha_ros.recording.run_file``). A recording failure (unwritable
directory, full disk) never stops the emulation: ``/diagnostics`` reports ``<node>:
logging`` ERROR.
"""

import importlib
import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import ListParameters
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from .clock_stepper import ClockStepper
from .diagnostics import (actuator_status, ActuatorCounters, input_status, InputCounters,
                          timing_status)
from .parameter_descriptors import (as_declared_type, close_matches, node_descriptors,
                                    NODE_PARAMETER_DEFAULTS, physical_descriptor,
                                    UndeclaredParameterError)
from .. import __version__, make_model, MODEL_NAMES
from ..model.parameters import (EhaParameters, PARAMETER_INFO, ParameterError,
                                preset as make_preset, PRESETS)
from ..model.runnable import check_runnable
from ..outputs import OUTPUT_TOPICS
from ..recording.cdr import CdrDecodeError, decode_float64, encode_diagnostic_array
from ..recording.output_messages import StepEncoder
from ..recording.run_file import IDENTITY_PARAMETERS, RunInfo

__all__ = ['EhaNode', 'INPUT_QOS', 'OUTPUT_QOS']

INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS_PERIOD_S = 1.0
WARN_THROTTLE_S = 1.0
SPIN_TIMEOUT_S = 0.1  # the longest a stop request waits when nothing else wakes the node
_NS = 10 ** 9
_EFFICIENCIES = ('opposing_efficiency', 'aiding_efficiency')
USE_SIM_TIME_READ_ONLY = (
    'use_sim_time is read-only at runtime: the clock (steady or /clock) is chosen at start; '
    'restart the node with -p use_sim_time:=true|false')


def _message_class(msg_type):
    """Return the rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msg_type.split('/')
    return getattr(importlib.import_module(package + '.msg'), name)


class EhaNode(Node):
    """One emulated EHA: parameters, input subscriptions, clock-locked stepping, outputs.

    Raises ``ParameterError`` (naming the parameter) or an rclpy ``ParameterException``
    when the start-up parameters are invalid.
    """

    def __init__(self, recorder=None, **node_kwargs) -> None:
        """Declare and validate the parameters, build the model, wire topics and timers."""
        super().__init__('eha', **node_kwargs)
        self._recorder = None
        self._declare_parameters()
        self._check_overrides()
        self._read_node_parameters()
        params = self._read_physical_parameters()
        try:
            check_runnable(self._model_name, params, 1.0 / self._rate_hz)
            self.model = make_model(self._model_name, params, 1.0 / self._rate_hz)
        except ParameterError as error:
            if error.name != 'dt':
                raise
            # The model's rule on its step dt = 1/rate, said of the node's parameter.
            raise ParameterError('rate', f'a rate whose model step 1/rate is {error.rule}',
                                 self._rate_hz) from None
        self.stepper = ClockStepper(self._rate_hz)
        self._worst_steps_behind = 0
        self.inputs = InputCounters()
        self.actuator = ActuatorCounters()
        self._command_rad = 0.0
        self._load_nm = 0.0
        self._parameter_requests = 0
        self._ros_offset_ns = 0
        self._sim_time = self.get_parameter('use_sim_time').value
        self._log_substeps()

        self._outputs = {topic.role: self.create_publisher(
            _message_class(topic.msg_type), topic.topic, OUTPUT_QOS) for topic in OUTPUT_TOPICS}
        self._publish = [(role, publisher.publish) for role, publisher in self._outputs.items()]
        self._encode = StepEncoder(self._joint_names, OUTPUT_TOPICS)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', OUTPUT_QOS)
        self._command_sub = self.create_subscription(
            Float64, 'command', self._on_command, INPUT_QOS, raw=True)
        self._load_sub = self.create_subscription(
            Float64, 'load_torque', self._on_load, INPUT_QOS, raw=True)

        self.add_pre_set_parameters_callback(self._on_parameter_request)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self._sim_time:
            # Every /clock update wakes a guard condition: its callback runs after the
            # callbacks already ready (inputs received before that /clock), as a timer would,
            # and sees the very first /clock (an rcl ROS-time timer misses it).
            self._sim_wake = self.create_guard_condition(self._on_tick_sim_time)
            self._clock_jumps = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1),
                              min_backward=Duration(nanoseconds=-1), on_clock_change=True),
                post_callback=lambda jump: self._sim_wake.trigger())
        else:
            self._tick_timer = self.create_timer(1.0 / self._rate_hz, self._on_tick,
                                                 clock=steady)
        self._diagnostics_timer = self.create_timer(
            DIAGNOSTICS_PERIOD_S, self._publish_diagnostics, clock=steady)
        self._previous_report = None
        if recorder is not None:
            self.attach_recorder(recorder)
        self.get_logger().info(
            f'{self._model_name} model at {self._rate_hz:g} Hz, preset {self._preset}, '
            f'{"sim time (/clock)" if self._sim_time else "steady clock"}, '
            f'publishing every {self._publish_divider} step(s)')

    # -- parameters ---------------------------------------------------------------------

    def _declare_parameters(self):
        descriptors = node_descriptors()
        for name, default in NODE_PARAMETER_DEFAULTS.items():
            self._declare(name, default, descriptors[name])
        preset_name = self.get_parameter('preset').value
        if preset_name not in PRESETS:
            raise ParameterError('preset', 'one of ' + ', '.join(PRESETS), preset_name)
        defaults = make_preset(preset_name).as_dict()
        for name in PARAMETER_INFO:
            self._declare(name, defaults[name], physical_descriptor(name))

    def _declare(self, name, default, descriptor):
        """Declare one parameter; an integer override of a double is the double it means.

        The overrides (``-p``, params files, ``parameter_overrides``) are rclpy's
        ``_parameter_overrides``; the declaration takes its value from there and checks its
        type against the default's.
        """
        override = self._parameter_overrides.get(name)
        if override is not None:
            self._parameter_overrides[name] = as_declared_type(override, descriptor.type)
        self.declare_parameter(name, default, descriptor)

    def _declared_names(self):
        return self.list_parameters([], ListParameters.Request.DEPTH_RECURSIVE).names

    def _check_overrides(self):
        """Name every parameter override aimed at this node that it does not declare.

        An evident misspelling of a declared name raises ``UndeclaredParameterError``
        saying which name was meant: the actuator would otherwise run with the default the
        user meant to change. Any other name is logged (WARN) and ignored: a shared ``/**``
        params file may carry other nodes' parameters.
        """
        unknown = [name for name in self._parameter_overrides if not self.has_parameter(name)]
        meant = close_matches(unknown, self._declared_names())
        misspelt = {name: match for name, match in meant.items() if match is not None}
        if misspelt:
            raise UndeclaredParameterError(self.get_fully_qualified_name(), misspelt)
        for name in unknown:
            self.get_logger().warning(
                f'parameter {name!r} ignored: {self.get_fully_qualified_name()} does not '
                'declare it (a parameter of another node, in a shared params file?)')

    def _read_node_parameters(self):
        value = self.get_parameter
        self._model_name = value('model').value
        if self._model_name not in MODEL_NAMES:
            raise ParameterError('model', 'one of ' + ', '.join(MODEL_NAMES), self._model_name)
        self._rate_hz = value('rate').value
        if not (math.isfinite(self._rate_hz) and self._rate_hz > 0.0):
            raise ParameterError('rate', 'a finite number > 0 [Hz]', self._rate_hz)
        self._publish_divider = value('publish_divider').value
        self._preset = value('preset').value
        self._joint_names = [value('joint_name').value]
        if not value('record_dir').value.strip():
            raise ParameterError('record_dir', 'a directory, not empty',
                                 value('record_dir').value)

    def _read_physical_parameters(self):
        return EhaParameters(**{name: self.get_parameter(name).value
                                for name in PARAMETER_INFO})

    def _on_parameter_request(self, parameters):
        """Pre-set: count every request, refuse undeclared names, take integers as doubles.

        Requests minus applied sets = rejected ones. A name the node does not declare, the
        empty name included (rclpy's own check lets ``''`` through and would set it),
        raises ``UndeclaredParameterError``: a ``ParameterNotDeclaredException``, as rclpy
        raises for undeclared names, which the parameter services answer as a failed set
        with its reason. An integer for a double parameter (``ros2 param set /eha
        kp_a_per_rad 1``) is set as the double it means. An empty set (no parameter at all,
        what a client may send to check the service answers) changes nothing and is not
        counted.
        """
        if parameters:
            self._parameter_requests += 1
        undeclared = [p.name for p in parameters if not self.has_parameter(p.name)]
        if undeclared:
            raise UndeclaredParameterError(self.get_fully_qualified_name(),
                                           close_matches(undeclared, self._declared_names()))
        return [as_declared_type(p, self.describe_parameter(p.name).type) for p in parameters]

    def _validate_parameters(self, parameters):
        """On-set: accept only a set the library validates; the reason names the rule.

        ``use_sim_time`` is refused here, before rclpy's own time source would switch the
        clock under a running clock lock.
        """
        if any(p.name == 'use_sim_time' for p in parameters):
            return SetParametersResult(successful=False, reason=USE_SIM_TIME_READ_ONLY)
        changes = {p.name: p.value for p in parameters if p.name in PARAMETER_INFO}
        if changes:
            try:
                check_runnable(self._model_name, self.model.params.replace(**changes),
                               self.model.dt)
            except ParameterError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        """Post-set: swap the validated parameter set in; the next step uses it."""
        if not parameters:
            return
        self.inputs.parameters_applied += 1
        changes = {p.name: p.value for p in parameters if p.name in PARAMETER_INFO}
        if changes:
            self.model.params = self.model.params.replace(**changes)
            shown = ', '.join(f'{name}={value!r}' for name, value in changes.items())
            self.get_logger().info(
                f'parameters applied from step {self.model.steps + 1}: {shown}')
            if any(name == 'inertia_kg_m2' or name in _DAMPING for name in changes):
                self._log_substeps()
        for p in parameters:
            if p.name == 'publish_divider':
                self._publish_divider = p.value
                changes[p.name] = p.value
        if changes and self._recorder is not None:
            self._recorder.on_parameters(changes, self.get_clock().now().nanoseconds,
                                         self.model.steps)

    def _log_substeps(self):
        substeps = getattr(self.model, 'substeps', 1)
        if self._model_name == 'second_order':
            self.get_logger().info(
                f'second_order model: {substeps} sub-step(s) of '
                f'{self.model.substep_s * 1e6:.2f} us per {1e3 / self._rate_hz:g} ms step '
                f'(stability limit 2*J/Ceq = '
                f'{self.model.params.second_order_dt_limit * 1e6:.2f} us)')

    # -- inputs -------------------------------------------------------------------------

    def _receive_input(self, data, name):
        """Record a raw Float64 input; return its finite value, or None (rejected, warned)."""
        if self._recorder is not None:
            self._recorder.on_input(name, data, self.get_clock().now().nanoseconds,
                                    self.model.steps)
        try:
            value = decode_float64(data)
        except CdrDecodeError as error:
            reason = str(error)
        else:
            if math.isfinite(value):
                return value
            reason = f'{value!r} is not finite'
        self.get_logger().warning(
            f'{name} rejected: {reason}; keeping the last good value',
            throttle_duration_sec=WARN_THROTTLE_S)
        return None

    def _on_command(self, data):
        value = self._receive_input(data, 'command')
        if value is None:
            self.inputs.commands_rejected += 1
        else:
            self.inputs.commands += 1
            self._command_rad = value

    def _on_load(self, data):
        value = self._receive_input(data, 'load_torque')
        if value is None:
            self.inputs.loads_rejected += 1
        else:
            self.inputs.loads += 1
            self._load_nm = value

    # -- stepping -----------------------------------------------------------------------

    def _on_tick(self):
        """Steady-clock tick: anchor on the timer's grid at the first one, then step."""
        until_next = self._tick_timer.time_until_next_call()
        now = time.monotonic_ns()
        if not self.stepper.started:
            self._ros_offset_ns = self.get_clock().now().nanoseconds - now
            self.stepper.start(now + until_next - self.stepper.period_ns, self.model.steps)
        self._run_steps(self.stepper.due(now, self.model.steps))
        self._check_lock(now)

    def _on_tick_sim_time(self):
        """Sim-time tick: anchor at the first /clock reading, then follow it."""
        now = self.get_clock().now().nanoseconds
        if not self.stepper.started:
            if now <= 0:
                return
            self.stepper.start(now, self.model.steps)
            self.get_logger().info(f'/clock started at {now * 1e-9:.9f} s')
            return
        jumps = self.stepper.counters.clock_jumps_back
        self._run_steps(self.stepper.due(now, self.model.steps))
        self._check_lock(now)
        if self.stepper.counters.clock_jumps_back != jumps:
            self.get_logger().warning(
                f'/clock jumped back to {now * 1e-9:.9f} s; the model continues from its '
                'state at the new time')

    def _check_lock(self, now):
        """After a tick: how far the model is behind the clock (0 when every step ran)."""
        behind = self.stepper.steps_at(now) - self.model.steps
        if behind > self._worst_steps_behind:
            self._worst_steps_behind = behind

    def _run_steps(self, count):
        if not count:
            return
        model = self.model
        actuator = self.actuator
        command, load = self._command_rad, self._load_nm
        recorder = self._recorder
        publish_time = self.get_clock().now().nanoseconds if recorder is not None else 0
        for _ in range(count):
            step = model.steps + 1
            try:
                s = model.step(command, load)
            except FloatingPointError as error:
                actuator.failed_steps += 1
                self.get_logger().error(f'step {step}: {error}',
                                        throttle_duration_sec=WARN_THROTTLE_S)
                if model.steps < step:
                    break  # a model that does not count a refused step: due at next tick
                if recorder is not None:
                    recorder.on_step_failed(step, publish_time)
                continue
            if s.end_stop:
                actuator.end_stop_steps += 1
            if s.current_saturated:
                actuator.current_saturated_steps += 1
            if s.spool_on_stop:
                actuator.spool_on_stop_steps += 1
            if s.pressure_saturated:
                actuator.pressure_saturated_steps += 1
            if step % self._publish_divider:
                continue
            payloads = self._encode(s, self._ros_offset_ns + self.stepper.step_time_ns(step))
            for role, publish in self._publish:
                publish(payloads[role])
            if recorder is not None:
                recorder.on_step(step, publish_time, payloads)
        if recorder is not None:
            recorder.on_steps_done(model.steps, publish_time)

    # -- diagnostics --------------------------------------------------------------------

    def _publish_diagnostics(self):
        now_steady = time.monotonic_ns()
        timing = self.stepper.counters.as_dict()
        inputs = self.inputs.as_dict()
        inputs['parameters_rejected'] = self._parameter_requests - inputs['parameters_applied']
        previous = self._previous_report
        window_s = ((now_steady - previous['steady_ns']) * 1e-9 if previous
                    else DIAGNOSTICS_PERIOD_S)
        node = self.get_fully_qualified_name()
        s = self.model.state
        statuses = [
            timing_status(
                node, timing, previous and previous['timing'], window_s,
                model=self._model_name, rate_hz=self._rate_hz,
                substeps=getattr(self.model, 'substeps', 1), sim_time=self._sim_time,
                started=self.stepper.started, failed_steps=self.actuator.failed_steps,
                previous_failed_steps=previous['failed_steps'] if previous else 0,
                model_steps=self.model.steps, worst_steps_behind=self._worst_steps_behind),
            input_status(node, inputs, previous and previous['inputs']),
            actuator_status(node, self.actuator.as_dict(), end_stop=s.end_stop,
                            current_saturated=s.current_saturated,
                            spool_on_stop=s.spool_on_stop,
                            pressure_saturated=s.pressure_saturated),
        ]
        if self._recorder is not None and hasattr(self._recorder, 'diagnostic_status'):
            status = self._recorder.diagnostic_status()
            if status is not None:
                statuses.append(status)
                self._log_recorder_problem(status)
        self.stepper.reset_recent()
        self._previous_report = {'steady_ns': now_steady, 'timing': timing, 'inputs': inputs,
                                 'failed_steps': self.actuator.failed_steps}
        now_ros = self.get_clock().now().nanoseconds
        sec, nanosec = divmod(now_ros, _NS)
        data = encode_diagnostic_array(sec, nanosec, statuses)
        self._diagnostics.publish(data)
        if self._recorder is not None:
            self._recorder.on_diagnostics(data, now_ros, self.model.steps)

    # -- recorder -----------------------------------------------------------------------

    def attach_recorder(self, recorder) -> None:
        """Hand every input, output and parameter change from now on to ``recorder``."""
        recorder.on_start(self.run_info())
        self._recorder = recorder

    def close_recorder(self) -> None:
        """Detach and close the recorder, if any (called at shutdown).

        A problem the recorder met up to its close (its status not OK) is logged, and
        where the run file is.
        """
        recorder, self._recorder = self._recorder, None
        if recorder is None:
            return
        recorder.close()
        if hasattr(recorder, 'diagnostic_status'):
            status = recorder.diagnostic_status()
            if status is not None:
                self._log_recorder_problem(status)
                path = getattr(recorder, 'path', None)
                if path is not None and getattr(recorder, 'error', None) is None:
                    self.get_logger().info(f'run file closed: {path}')

    def _log_recorder_problem(self, status) -> None:
        """Log the recorder's status when it is not OK and says something new."""
        if status['level'] != 0 and status['message'] != getattr(
                self, '_logged_recorder_problem', None):
            self._logged_recorder_problem = status['message']
            self.get_logger().error(status['message'])

    def run_info(self) -> RunInfo:
        """Return what identifies this run: node, version, model, rate, topics, parameters.

        ``parameters`` holds every parameter once: those the identity states as fields
        (model, preset, rate, use_sim_time) are not repeated in it.
        """
        names = (*NODE_PARAMETER_DEFAULTS, *PARAMETER_INFO)
        return RunInfo(
            node=self.get_fully_qualified_name(), version=__version__,
            model=self._model_name, preset=self._preset, rate_hz=self._rate_hz,
            dt_s=self.model.dt, substeps=getattr(self.model, 'substeps', 1),
            sim_time=self._sim_time, start_time_ns=self.get_clock().now().nanoseconds,
            topics={'command': self._command_sub.topic_name,
                    'load_torque': self._load_sub.topic_name,
                    'diagnostics': self._diagnostics.topic_name,
                    **{role: publisher.topic_name
                       for role, publisher in self._outputs.items()}},
            parameters={name: self.get_parameter(name).value for name in names
                        if name not in IDENTITY_PARAMETERS})


_DAMPING = ('motor_damping_nm_s_per_rad', 'pressure_gain_pa_per_m', 'flow_gain_m2_per_s',
            'displacement_m3_per_rad')
