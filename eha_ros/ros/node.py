"""The ``eha`` node: the actuators of one fleet stepped on a clock over ROS topics.

``EhaNode`` declares and validates its parameters, takes its inputs straight from their
subscriptions, steps the fleet on the steady clock (a thread of its own) or on
``/clock``, publishes the outputs as CDR bytes, reports on ``/diagnostics`` and hands
every input, parameter change and step to an optional recorder. It is a lifecycle node:
managed, it waits for ``~/change_state`` (configure, activate, deactivate, cleanup);
unmanaged, it configures and activates itself at start. Its services reset the actuators,
clear their faults and record takes (a bag directory per test case). What it publishes
and takes, its parameters, QoS, stepping, states, services and diagnostics:
docs/node.md; the recorder hook and the path of one command through it:
docs/architecture.md.
"""

import collections
import math
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import ListParameters
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException, ParameterNotDeclaredException
from rclpy.guard_condition import GuardCondition
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from .clock_stepper import ClockStepper
from .diagnostics import (actuator_status, ActuatorCounters, input_status, InputCounters,
                          timing_status)
from .input_process import lower_other_threads, OTHER_THREADS_NICE
from .input_subscription import InputWaitSet, messages_waiting, TakenSubscription
from .log_throttle import LogThrottle
from .message_types import message_class
from .parameter_descriptors import (as_declared_type, close_matches, fault_descriptor,
                                    node_descriptors, NODE_PARAMETER_DEFAULTS,
                                    physical_descriptor, preset_descriptor,
                                    UndeclaredParameterError)
from .rclpy_private import (declare_empty_string_array, message_lost_event,
                            parameter_overrides, RCLError, StepLogger)
from .sim_clock import SimClock
from .. import __version__, MODEL_NAMES
from ..model.actuators import Actuators, FAULT_PREFIX
from ..model.command_watchdog import arrival_steps_done, check_watchdog, CommandWatchdog
from ..model.faults import HEALTHY
from ..model.fleet import ActuatorFleet, SATURATION_FLAGS
from ..model.parameters import PARAMETER_INFO, ParameterError
from ..model.reset import reset_actuators
from ..model.runnable import check_runnable, MODELS
from ..recording.bag_directory import check_split_limit, SPLIT_LIMITS
from ..recording.cdr import encode_diagnostic_array
from ..recording.input_messages import apply_input, COMMAND, input_topics, max_payload_size
from ..recording.output_messages import FleetEncoder, node_output_topics, run_output_topics
from ..recording.record_topics import parse_record_topics
from ..recording.run_format import describe_topics, IDENTITY_PARAMETERS, run_topics, RunInfo
from ..recording.run_recorder import RunRecorder
from ..recording.takes import check_take_name, RecorderTee, TakeRecorder

__all__ = ['EhaNode', 'INPUT_QOS', 'OUTPUT_QOS']

# What a sender of inputs uses: reliable, the ROS default (eha_scenario, the tests).
INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
_INPUT_RELIABILITY = {'best_effort': ReliabilityPolicy.BEST_EFFORT,
                      'reliable': ReliabilityPolicy.RELIABLE}
DIAGNOSTICS_PERIOD_S = 1.0
TAKE_LIMIT = 1000  # the most messages a tick takes from one input
# At the stop: how long the queued inputs are recorded, and how often a take that found
# nothing is tried again while the wait set says a message waits (_drain_inputs).
DRAIN_RECORD_S = 0.5
DRAIN_RETRIES = 5
# The part of a step period a tick may spend taking inputs (beyond one message per input).
INPUT_BUDGET_OF_STEP = 0.5
INPUT_REFRESH_S = 0.1  # how often the real-time node looks for input topics in use
WARN_THROTTLE_S = 1.0
SPIN_TIMEOUT_S = 0.1  # the longest a stop request waits when nothing else wakes the node
INACTIVE_PERIOD_S = 0.1  # how often an inactive node takes (and drops) its inputs
# Under sim time: the longest the stepping thread waits for /clock before it looks at its
# stop, its diagnostics and the services' requests (a request or a stop also wakes it).
SIM_WAIT_S = 0.1
# Under sim time, while nothing steps: how often the node's clock takes /clock.
CLOCK_FOLLOW_S = 0.1
# The longest a service waits for the stepping thread to act between two steps.
BETWEEN_STEPS_TIMEOUT_S = 2.0
_NS = 10 ** 9
# Node parameters a tick applies (recorded as changes; replay applies them too).
_RUNTIME_NODE_PARAMETERS = ('publish_divider', 'command_timeout_s', 'on_command_loss')
# The step counter of each row of ActuatorFleet.saturation_flags.
_FLAG_COUNTERS = tuple(flag + '_steps' for flag in SATURATION_FLAGS)
# The node name the graph gives an endpoint discovered before its node's own graph entry.
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
USE_SIM_TIME_READ_ONLY = (
    'use_sim_time is read-only at runtime: the clock (steady or /clock) is chosen at start; '
    'restart the node with -p use_sim_time:=true|false')


def _type_of(name):
    """Return the type a physical parameter is declared with (others: left to rclpy)."""
    if name.rpartition('.')[2] in PARAMETER_INFO:
        return ParameterType.PARAMETER_DOUBLE
    return ParameterType.PARAMETER_NOT_SET


def _node_of(info):
    """Return the fully qualified name of the node of a graph endpoint (``TopicEndpointInfo``)."""
    return f'{info.node_namespace.rstrip("/")}/{info.node_name}'


class _BetweenSteps:
    """An action a service hands the stepping thread, to run between two steps."""

    def __init__(self, action):
        self.action, self.result, self.error = action, None, None
        self.done, self.cancelled, self.lock = threading.Event(), False, threading.Lock()

    def run(self):
        with self.lock:
            if self.cancelled:
                return
            try:
                self.result = self.action()
            except ValueError as error:
                self.error = error
            self.done.set()


class EhaNode(LifecycleNode):
    """Emulated EHAs: parameters, inputs, clock-locked stepping of all actuators, outputs.

    Unmanaged (the default), it configures and activates itself: it raises
    ``ParameterError`` (naming the parameter) or an rclpy ``ParameterException`` when the
    start-up parameters are invalid, and in real time the stepping thread starts with
    ``start`` (at construction unless ``autostart`` is False, so that a recorder can be
    attached first); ``stop`` or ``destroy_node`` ends it. ``managed``: a lifecycle node
    that starts unconfigured, its transitions through ``~/change_state``;
    ``on_configure(node)`` is called at each successful configure (the command line
    attaches its recorder there). A misspelt parameter name raises at construction
    either way.
    """

    def __init__(self, recorder=None, autostart: bool = True, managed: bool = False,
                 on_configure=None, other_threads_nice: int = OTHER_THREADS_NICE,
                 **node_kwargs) -> None:
        """Declare the parameters; unmanaged, configure and activate (see the class).

        ``other_threads_nice``: the nice the real-time stepping thread gives the
        process's threads that Python did not make, the middleware's
        (``input_process.lower_other_threads``; 0, the default: none).
        """
        super().__init__('eha', enable_communication_interface=managed, **node_kwargs)
        self._managed = managed
        self._other_threads_nice = int(other_threads_nice)
        self._on_configure = on_configure
        self._run_recorder = self._take = self._recorder = None
        self._thread = None
        self._stopping = threading.Event()
        self._configured = self._active = self._reanchor = False
        self._between_steps = collections.deque()
        self._parameter_requests = 0
        self._sim_clock = self._wake = None
        self._declare_parameters()
        self._check_overrides()
        self._add_parameter_callbacks()
        if self.get_parameter('use_sim_time').value:
            self._take_clock()
        self._diagnostics = self.create_publisher(
            DiagnosticArray, '/diagnostics', OUTPUT_QOS,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self._create_services()
        if managed:
            self._guard_change_state()
            self._configure_error = ''
            self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_unconfigured_status,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info('managed: unconfigured until ~/change_state configures it')
            return
        self._configure()
        if recorder is not None:
            self.attach_recorder(recorder)
        self._active = True
        self._log_configuration()
        if autostart:
            self.start()

    def _configure(self):
        """Validate the parameters, build the actuators, create the topics and timers."""
        self._read_node_parameters()
        self._build_actuators(self._values())
        self._create_counters()
        self._create_outputs()
        self._create_inputs()
        self._create_recorded()
        self._create_timers()
        self._configured = True

    def _log_configuration(self):
        names = ', '.join(self.actuators.names)
        self.get_logger().info(
            f'{self._model_name} model at {self._rate_hz:g} Hz, {len(self.actuators)} '
            f'actuator(s) ({names}), '
            f'{"sim time (/clock)" if self._sim_time else "steady clock"}, '
            f'inputs {self._input_reliability}, publishing every {self._publish_divider} '
            'step(s)')

    def _build_actuators(self, values):
        """Build the fleet and its command watchdog from the start-up ``values``.

        Each actuator's set and faults are refused, naming the parameter, where the
        model cannot step them.
        """
        self._pending = collections.deque()  # accepted parameter sets, for the next tick
        sets = self.actuators.parameter_sets(values)
        faults = self.actuators.fault_sets(values)
        dt = 1.0 / self._rate_hz
        for i, params in enumerate(sets):
            self._check_runnable(i, params, dt, faults[i])
        # The sets in use once the pending ones are applied.
        self._accepted, self._accepted_faults = list(sets), list(faults)
        self.fleet = ActuatorFleet(self._model_name, sets, dt=dt)
        n = len(self.actuators)
        self._watchdog_config = (values['command_timeout_s'], values['on_command_loss'])
        check_watchdog(*self._watchdog_config)
        self.watchdog = CommandWatchdog(n, dt, *self._watchdog_config)
        for i, injected in enumerate(faults):
            if injected != HEALTHY:
                self.fleet.set_faults(i, injected)
        self._commands = np.zeros(n)
        self._loads = np.zeros(n)
        self.stepper = ClockStepper(self._rate_hz)
        self._sim_time = self.get_parameter('use_sim_time').value
        self._log_substeps(range(n))

    def _create_counters(self):
        """Start the counters /diagnostics reports and the throttles of the warnings."""
        n = len(self.actuators)
        self._worst_steps_behind = 0
        self.inputs = InputCounters()
        # The stepping thread's warnings, at most one per WARN_THROTTLE_S each, logged
        # without rclpy's search for the caller (StepLogger).
        self._step_log = StepLogger(self.get_logger().name)
        self._rejected_input_log = LogThrottle(WARN_THROTTLE_S)
        self._oversized_log = LogThrottle(WARN_THROTTLE_S)
        self._lost_log = LogThrottle(WARN_THROTTLE_S)
        self._failed_step_log = LogThrottle(WARN_THROTTLE_S)
        self._refused_parameters_log = LogThrottle(WARN_THROTTLE_S)
        self.actuator_counters = [ActuatorCounters() for _ in range(n)]
        self._flag_steps = np.zeros((len(_FLAG_COUNTERS), n), dtype=np.int64)
        self._failed_steps = np.zeros(n, dtype=np.int64)
        self.failed_steps = 0  # steps in which every actuator failed
        self._parameter_requests = 0
        self._ros_offset_ns = 0
        self._next_diagnostics_ns = 0
        # The messages lost, by '<input role>/<kind>' (what the recorder is told).
        self._losses = collections.Counter()
        self._reported_losses = {}

    def _create_outputs(self):
        """Create the output publishers (from the outputs table) and their encoder.

        Managed, they are lifecycle publishers (enabled while active); either way only
        the stepping publishes on them, so nothing is published while inactive.
        """
        self._output_topics = node_output_topics(self.actuators, self._per_actuator_topics)
        no_events = PublisherEventCallbacks(use_default_callbacks=False)
        create = self.create_lifecycle_publisher if self._managed else self.create_publisher
        self._outputs = {topic.role: create(
            message_class(topic.msg_type), topic.topic, OUTPUT_QOS,
            event_callbacks=no_events) for topic in self._output_topics}
        # The bytes straight to rcl (what Publisher.publish does for bytes, without its
        # type check and handle guard: the publishers live until the stepping thread ends).
        self._publish = [publisher.handle.publish_raw for publisher in self._outputs.values()]
        self._encode = FleetEncoder(self.actuators, self._output_topics)

    def _create_inputs(self):
        """Create the input subscriptions the stepping thread takes from, and their bounds."""
        reliability = self.get_parameter('input_reliability').value
        self._input_reliability = reliability
        # The queues keep every message until a tick takes it (KEEP_ALL, up to the
        # middleware's resource limit): a reliable sender's message is acknowledged once
        # it is in the queue, and while the queue is full the sender keeps it and retries,
        # so what is lost is lost at the sender, and the middleware reports it.
        input_qos = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                               reliability=_INPUT_RELIABILITY[reliability],
                               durability=DurabilityPolicy.VOLATILE)
        self._input_topics = input_topics(self.actuators)
        self._takers = [(topic, TakenSubscription(self, message_class(topic.msg_type),
                                                  topic.topic, input_qos))
                        for topic in self._input_topics]
        n = len(self.actuators)
        self._size_limits = {topic.role: max_payload_size(topic, n)
                             for topic in self._input_topics}
        self._input_budget_ns = round(INPUT_BUDGET_OF_STEP * 1e9 / self._rate_hz)
        # The inputs a tick takes from: all of them, except in real time in a node of
        # several actuators: the topics of all actuators, and each actuator's own while it
        # has a publisher or a message waiting (refreshed every INPUT_REFRESH_S), so that a
        # node of many actuators does not poll 2 empty topics per actuator every tick.
        # (Under sim time every input must be taken at its step; a one-actuator node has
        # 6 topics.)
        self._live_takers = list(self._takers)
        self._drained = False  # the queues are drained once, at the stop (_drain_inputs)

    def _create_recorded(self):
        """Subscribe to the recorded extras (``record_topics``), raw, on the executor.

        Their callbacks hand each message to the recorder, off the stepping thread; the
        queues keep every message until the executor takes it (KEEP_ALL, as the inputs'),
        so what is lost is lost at the sender, and the middleware reports it.
        """
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                         reliability=_INPUT_RELIABILITY[self._input_reliability],
                         durability=DurabilityPolicy.VOLATILE)
        self._recorded = []
        for topic, msg_type in self._record_topics:
            subscription = self.create_subscription(
                message_class(msg_type), topic,
                lambda data, info, topic=topic: self._on_recorded(topic, data, info), qos,
                raw=True)
            self._recorded.append((topic, subscription, message_lost_event(subscription.handle)))
        self._record_losses = collections.Counter()  # '<topic>/<kind>' -> messages
        self._reported_record_losses = {}

    def _on_recorded(self, topic, data, info):
        """Record a recorded extra's message, then every message their queues hold.

        The executor's callback: a burst (the state topics of one step) costs it one wake,
        not one per message (the other subscriptions' wakes then find their queue empty).
        """
        self._record_taken(topic, data, info)
        for other, subscription, _ in self._recorded:
            for _ in range(TAKE_LIMIT):
                taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                self._record_taken(other, *taken)

    def _record_taken(self, topic, data, info):
        """Hand a recorded extra's message to the recorder."""
        recorder = self._recorder
        if recorder is not None:
            age_ns = 0 if self._sim_time else max(0, time.time_ns() - info['received_timestamp'])
            recorder.on_record_message(topic, data, self.get_clock().now().nanoseconds, age_ns)

    def _count_recorded_lost(self):
        """Add the recorded extras' messages the middleware reported lost since the last look."""
        for topic, _, lost in self._recorded:
            total = lost.take_event().total_count
            key = f'{topic}/lost'
            if total > self._record_losses[key]:
                if self._lost_log():
                    self.get_logger().warning(
                        f'{topic}: {total - self._record_losses[key]} message(s) lost on the '
                        'way (recorded topic)')
                self._record_losses[key] = total

    def _report_record_losses(self):
        """Hand the recorded extras' loss totals to the recorder when they changed."""
        losses = {key: count for key, count in self._record_losses.items() if count}
        report = getattr(self._recorder, 'on_record_losses', None)
        if report is not None and losses != self._reported_record_losses:
            report(losses, self.get_clock().now().nanoseconds, self.fleet.steps)
            self._reported_record_losses = losses

    def _drain_recorded(self):
        """Record the recorded extras' messages still queued at the stop, for a while.

        As the inputs' drain (``_drain_inputs``): what had arrived when it began, recorded
        for ``DRAIN_RECORD_S``, the rest counted (``<topic>/unrecorded_at_shutdown``).
        """
        recorder = self._recorder
        began_ns = time.time_ns()
        record_until = time.monotonic() + DRAIN_RECORD_S
        for topic, subscription, _ in self._recorded:
            for _ in range(TAKE_LIMIT * 100):
                taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                data, info = taken
                if recorder is not None and time.monotonic() < record_until:
                    self._record_taken(topic, data, info)
                elif recorder is not None:
                    self._record_losses[f'{topic}/unrecorded_at_shutdown'] += 1
                if info['received_timestamp'] > began_ns:
                    break
        self._count_recorded_lost()

    def _destroy_recorded(self):
        for _, subscription, lost in self._recorded:
            lost.destroy_when_not_in_use()
            self.destroy_subscription(subscription)
        self._recorded = []

    def _add_parameter_callbacks(self):
        self.add_pre_set_parameters_callback(self._on_parameter_request)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._accept_parameters)

    def _take_clock(self):
        """Under sim time: /clock taken by the node itself (``SimClock``), not the executor.

        While the stepping thread runs it takes /clock and ticks on it; while nothing steps
        (before the start, inactive, unconfigured) a steady timer keeps the node's clock on
        /clock. The guard condition ends the thread's wait for a service's request or the
        stop.
        """
        self._sim_clock = SimClock(self)
        self._wake = GuardCondition(None, None, context=self.context)
        self.create_timer(CLOCK_FOLLOW_S, self._follow_clock,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _follow_clock(self):
        """While nothing steps: the node's clock set to the /clock samples received."""
        if self._thread is None:
            self._sim_clock.take()

    def _create_timers(self):
        """Create the graph look and, in real time, the live-input refresh."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # What the graph look finds (each swapped whole: the stepping thread reports it).
        self._unmatched, self._wrong_type, self._duplicate_nodes = [], [], 0
        timers = self._own_timers = [
            self.create_timer(DIAGNOSTICS_PERIOD_S, self._check_graph, clock=steady)]
        if not self._sim_time and self.actuators.prefixed:
            self._refresh_live_takers()
            timers.append(self.create_timer(INPUT_REFRESH_S, self._refresh_live_takers,
                                            clock=steady))
        if self._managed:
            timers.append(self.create_timer(INACTIVE_PERIOD_S, self._on_inactive_tick,
                                            clock=steady))
        self._previous_report = None

    # -- start and stop -----------------------------------------------------------------

    def start(self) -> None:
        """Start stepping: the stepping thread, on the steady clock or on /clock."""
        if not self._active or self._thread is not None:
            return
        self._stopping.clear()
        self._thread = threading.Thread(
            target=self._run_sim_time if self._sim_time else self._run_real_time,
            name='eha_steps', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the stepping thread (within one step period) and wait for it."""
        self._stopping.set()
        if self._wake is not None:
            self._wake.trigger()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join()
            self._thread = None

    def destroy_node(self) -> None:
        """Stop stepping, count the inputs left unread, destroy the subscriptions, the node."""
        self.stop()
        if self._configured:
            self._drain_inputs()
            self._destroy_inputs()
            self._destroy_recorded()
        if self._sim_clock is not None:
            self._sim_clock.destroy()
            self._wake.destroy()
            self._sim_clock = None
        super().destroy_node()

    def _destroy_inputs(self):
        for _, taker in self._takers:
            taker.destroy()
        self._takers = self._live_takers = []

    # -- lifecycle ----------------------------------------------------------------------

    def on_configure(self, state) -> TransitionCallbackReturn:
        """Configure: validate the parameters, build the actuators, open the run file.

        A refused parameter leaves the node unconfigured, the reason logged (ERROR) and
        on /diagnostics.
        """
        try:
            self._configure()
        except (ParameterError, ParameterException) as error:
            self._configure_error = 'configure refused: ' + ' '.join(str(error).split())
            self.get_logger().error(self._configure_error)
            self._publish_unconfigured_status()
            return TransitionCallbackReturn.FAILURE
        self._configure_error = ''
        if self._on_configure is not None:
            self._on_configure(self)
        self._log_configuration()
        return TransitionCallbackReturn.SUCCESS

    def _guard_change_state(self):
        """Answer a ``~/change_state`` request rcl cannot carry out as refused, not raise.

        rclpy lets rcl's error on an unknown transition (id 0, a label of no transition
        from the state) out of the service callback, which ends the executor's spin.
        """
        service = self._service_change_state
        change = service.callback

        def guarded(request, response):
            try:
                return change(request, response)
            except (RCLError, RuntimeError) as error:
                state = self._state_machine.current_state[1]
                self.get_logger().warning(
                    f'transition {request.transition.label or request.transition.id!r} '
                    f'refused in state {state}: ' + ' '.join(str(error).split()))
                response.success = False
                return response
        service.callback = guarded

    def _publish_unconfigured_status(self):
        """While unconfigured: the lifecycle status on /diagnostics (why, if refused)."""
        if self._configured:
            return
        node = self.get_fully_qualified_name()
        now = self.get_clock().now().nanoseconds
        self._diagnostics.publish(encode_diagnostic_array(*divmod(now, _NS), [
            {'level': 2 if self._configure_error else 0, 'name': f'{node}: lifecycle',
             'hardware_id': node, 'message': self._configure_error or 'unconfigured',
             'values': [('lifecycle_state', 'unconfigured')]}]))

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Activate: the outputs enabled, stepping from the clock's next reading."""
        result = super().on_activate(state)
        if result == TransitionCallbackReturn.SUCCESS:
            self._record_event('activate')
            self.get_logger().info(f'active: stepping from step {self.fleet.steps + 1}')
            self._active = True
            self._reanchor = True
            self.start()
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Deactivate: stepping stops, every actuator in the command watchdog's safe state."""
        self._deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Clean up: the run file closed complete, the topics and timers destroyed."""
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Shut down from any state: deactivated and cleaned up, the run file complete."""
        if self._active:
            self._deactivate()
        if self._configured:
            self._teardown()
        return super().on_shutdown(state)

    def on_error(self, state) -> TransitionCallbackReturn:
        """After a transition raised: cleaned up, back to unconfigured."""
        self.on_shutdown(state)
        return TransitionCallbackReturn.SUCCESS

    def _deactivate(self):
        """Stop stepping; what arrived before is taken (recorded, applied); the safe state."""
        self.stop()
        self._take_inputs()
        self._apply_pending()
        self._active = False
        self.watchdog.engage_all(self._commands, self.fleet)
        self._record_event('deactivate')
        self.get_logger().info(
            f'inactive after step {self.fleet.steps}: the actuators in the safe state '
            f'({self.watchdog.action}), inputs taken and dropped until activated')

    def _teardown(self):
        self.close_recorder()
        self._destroy_inputs()
        self._destroy_recorded()
        for publisher in self._outputs.values():
            if self._managed:
                self.destroy_lifecycle_publisher(publisher)
            else:
                self.destroy_publisher(publisher)
        self._outputs, self._publish = {}, []
        for timer in self._own_timers:
            self.destroy_timer(timer)
        self._configured = False

    def _on_inactive_tick(self):
        """While inactive: take and drop the inputs, apply parameters and service actions."""
        if self._active:
            return
        self._drop_inputs()
        self._apply_pending()
        self._run_between_steps()
        if self._recorder is not None:
            self._recorder.on_steps_done(self.fleet.steps, self.get_clock().now().nanoseconds)
        now = time.monotonic_ns()
        if now >= self._next_diagnostics_ns:
            self._next_diagnostics_ns = now + int(DIAGNOSTICS_PERIOD_S * _NS)
            self._publish_diagnostics()

    def _drop_inputs(self):
        """Take every queued input and count it, applying and recording none (inactive)."""
        for topic, taker in self._takers:
            limit = self._size_limits[topic.role]
            for data, _ in taker.take_all(TAKE_LIMIT * 100):
                if len(data) > limit:
                    self._refuse_oversized(topic, taker.topic_name, len(data), limit)
                else:
                    self.inputs.taken_inactive += 1
        self._count_lost()

    def _record_event(self, kind):
        if self._recorder is not None:
            self._recorder.on_event(kind, self.get_clock().now().nanoseconds, self.fleet.steps)

    # -- services: reset, clear faults, takes -------------------------------------------

    def _create_services(self):
        for name, callback in (('~/reset', self._on_reset),
                               ('~/clear_faults', self._on_clear_faults),
                               ('~/start_take', self._on_start_take),
                               ('~/stop_take', self._on_stop_take)):
            self.create_service(Trigger, name, callback)

    def _run_on_stepping(self, action):
        """Run ``action()`` between two steps; return its result (raise its ValueError).

        Where nothing steps (inactive) at once, else handed to the stepping thread's
        next tick (under sim time also run between two /clock ticks: the request wakes
        the thread).
        """
        request = _BetweenSteps(action)
        if self._thread is None:
            request.run()
        else:
            self._between_steps.append(request)
            if self._wake is not None:
                self._wake.trigger()
            if not request.done.wait(BETWEEN_STEPS_TIMEOUT_S):
                with request.lock:
                    if not request.done.is_set():
                        request.cancelled = True
                        raise ValueError('the stepping thread did not take the request within '
                                         f'{BETWEEN_STEPS_TIMEOUT_S:g} s')
        if request.error is not None:
            raise request.error
        return request.result

    def _run_between_steps(self):
        while self._between_steps:
            self._between_steps.popleft().run()

    def _answer(self, response, action):
        """Fill a Trigger ``response`` from ``action()``: its message, or the refusal's."""
        if not self._configured:
            response.success, response.message = False, 'not configured'
            return response
        try:
            response.message = action()
            response.success = True
        except ValueError as error:
            response.success, response.message = False, str(error)
        level = self.get_logger().info if response.success else self.get_logger().warning
        level(response.message)
        return response

    def _on_reset(self, request, response):
        """``~/reset``: the actuators back at their initial conditions (``model.reset``)."""
        return self._answer(response, lambda: self._run_on_stepping(self._reset))

    def _reset(self):
        reset_actuators(self.fleet, self.watchdog, self._commands, self._loads)
        self._record_event('reset')
        return (f'reset: every actuator at its initial conditions from step '
                f'{self.fleet.steps + 1}')

    def _on_clear_faults(self, request, response):
        """``~/clear_faults``: every fault parameter of every actuator set healthy."""
        def clear():
            parameters = [Parameter(self.actuators.fault_parameter(i, name), value=healthy)
                          for i in range(len(self.actuators))
                          for name, healthy in HEALTHY.as_dict().items()]
            result = self.set_parameters_atomically(parameters)
            if not result.successful:
                raise ValueError(f'faults not cleared: {result.reason}')
            return 'faults cleared: every actuator healthy from the next step'
        return self._answer(response, clear)

    def _on_start_take(self, request, response):
        """``~/start_take``: reset, then record a take in ``record_dir/<take_name>``."""
        def start():
            if self._take is not None:
                raise ValueError(f'a take is being recorded: {self._take.path}')
            path = self._take_path()
            return self._run_on_stepping(lambda: self._start_take(path))
        return self._answer(response, start)

    def _take_path(self):
        directory = self.get_parameter('record_dir').value
        name = self.get_parameter('take_name').value
        if name:
            path = os.path.join(directory, check_take_name(name))
            if os.path.exists(path):
                raise ValueError(f'take {path} exists: set take_name to a new name')
            return path
        n = 1
        while os.path.exists(os.path.join(directory, f'take_{n}')):
            n += 1
        return os.path.join(directory, f'take_{n}')

    def _start_take(self, path):
        """Reset and attach a take's recorder (between two steps)."""
        self._reset()
        value = self.get_parameter
        take = TakeRecorder(RunRecorder(path, max_duration_s=value('record_max_duration_s').value,
                                        max_size_mb=value('record_max_size_mb').value),
                            self.fleet.steps, self._losses, self._record_losses)
        take.on_start(self.run_info())
        if take.error is not None:
            take.close()
            raise ValueError(f'take not recorded: {take.error}')
        self._take = take
        self._hook_recorders()
        return f'take {path}: recording from step {self.fleet.steps + 1}'

    def _on_stop_take(self, request, response):
        """``~/stop_take``: the take's file closed complete; the node steps on."""
        def stop():
            take = self._run_on_stepping(self._detach_take)
            take.close()
            if take.error is not None:
                raise ValueError(f'take {take.path}: {take.error}')
            return f'take {take.path}: closed after step {self.fleet.steps}'
        return self._answer(response, stop)

    def _detach_take(self):
        take = self._take
        if take is None:
            raise ValueError('no take is being recorded')
        losses = {key: count for key, count in self._losses.items() if count}
        now = self.get_clock().now().nanoseconds
        take.on_input_losses(losses, now, self.fleet.steps)
        take.on_record_losses({key: count for key, count in self._record_losses.items()
                               if count}, now, self.fleet.steps)
        take.on_steps_done(self.fleet.steps, now)
        self._take = None
        self._hook_recorders()
        return take

    def _hook_recorders(self):
        """Hand the hooks to the whole run's recorder and the take's, when there is one."""
        run, take = self._run_recorder, self._take
        self._recorder = run if take is None else RecorderTee(run, take)

    # -- parameters ---------------------------------------------------------------------

    def _declare_parameters(self):
        self._own_names = []
        descriptors = node_descriptors()
        for name, default in NODE_PARAMETER_DEFAULTS.items():
            if name == 'actuators':
                default = [self.get_parameter('joint_name').value]
            elif name == 'per_actuator_topics':
                default = len(self.get_parameter('actuators').value) == 1
            elif name == 'record_topics':
                declare_empty_string_array(self, name, descriptors[name])
                self._own_names.append(name)
                continue
            self._declare(name, default, descriptors[name])
        self.actuators = Actuators(self.get_parameter('actuators').value)
        # Every physical parameter's default follows from the values given (the rule of
        # Actuators.parameter_values, which eha_sim applies to a params file too).
        given = {name: as_declared_type(override, _type_of(name)).value
                 for name, override in parameter_overrides(self).items()}
        defaults = self.actuators.parameter_values(given)
        for name in PARAMETER_INFO:
            self._declare(name, defaults[name], physical_descriptor(name))
        for i, actuator in enumerate(self.actuators.names if self.actuators.prefixed else ()):
            name = f'{actuator}.preset'
            self._declare(name, defaults[name], preset_descriptor(name))
            for physical in PARAMETER_INFO:
                full = self.actuators.parameter(i, physical)
                self._declare(full, defaults[full], physical_descriptor(physical, full))
        for i in range(len(self.actuators)):
            for name, healthy in HEALTHY.as_dict().items():
                full = self.actuators.fault_parameter(i, name)
                self._declare(full, healthy, fault_descriptor(name, full))

    def _declare(self, name, default, descriptor):
        """Declare one parameter; an integer override of a double is the double it means.

        The overrides (``-p``, params files, ``parameter_overrides``) are rclpy's
        (``rclpy_private.parameter_overrides``); the declaration takes its value from there
        and checks its type against the default's.
        """
        overrides = parameter_overrides(self)
        override = overrides.get(name)
        if override is not None:
            overrides[name] = as_declared_type(override, descriptor.type)
        self.declare_parameter(name, default, descriptor)
        self._own_names.append(name)

    def _declared_names(self):
        return self.list_parameters([], ListParameters.Request.DEPTH_RECURSIVE).names

    def _values(self):
        """Return ``{name: value}`` of every parameter the node declares itself."""
        return {name: self.get_parameter(name).value for name in self._own_names}

    def _check_overrides(self):
        """Name every parameter override aimed at this node that it does not declare.

        An evident misspelling of a declared name raises ``UndeclaredParameterError``
        saying which name was meant: the actuator would otherwise run with the default the
        user meant to change. Any other name is logged (WARN) and ignored: a shared ``/**``
        params file may carry other nodes' parameters.
        """
        unknown = [name for name in parameter_overrides(self) if not self.has_parameter(name)]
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
        self._per_actuator_topics = value('per_actuator_topics').value
        self._preset = value('preset').value
        if value('input_reliability').value not in _INPUT_RELIABILITY:
            raise ParameterError('input_reliability', 'reliable or best_effort',
                                 value('input_reliability').value)
        for name in SPLIT_LIMITS:
            check_split_limit(name, value(name).value)
        if not value('record_dir').value.strip():
            raise ParameterError('record_dir', 'a directory, not empty',
                                 value('record_dir').value)
        self._record_topics = self._read_record_topics(value('record_topics').value)

    def _read_record_topics(self, entries):
        """Return ``[(topic, type)]`` of ``record_topics``; refuse a bad entry, naming it."""
        own = run_topics(self.get_fully_qualified_name(),
                         output_topics=run_output_topics(self.actuators),
                         inputs=input_topics(self.actuators))
        rule = ('absolute TOPIC:TYPE entries of installed message types, each topic once and '
                'none the node records itself')
        try:
            parsed = parse_record_topics(
                entries, {self.resolve_topic_name(topic) for topic, _ in own.values()})
            for _, msg_type in parsed:
                try:
                    message_class(msg_type)
                except (ImportError, AttributeError):
                    raise ValueError(f'no Python module of the message type {msg_type}')
        except ValueError as error:
            raise ParameterError('record_topics', f'{rule}: {error}') from None
        return parsed

    def _check_runnable(self, i, params, dt, faults):
        """Refuse actuator ``i``'s set and faults as the model would, naming the parameter."""
        try:
            check_runnable(self._model_name, params, dt, faults=faults)
        except ParameterError as error:
            if error.name == 'dt':
                # The model's rule on its step dt = 1/rate, said of the node's parameter.
                raise ParameterError('rate', f'a rate whose model step 1/rate is {error.rule}',
                                     self._rate_hz) from None
            if error.name in PARAMETER_INFO or error.name.startswith(FAULT_PREFIX):
                raise self.actuators.renamed(i, error) from None
            raise

    def set_parameters_atomically(self, parameter_list):
        """Set the parameters as rclpy does; log a refused set with its reason (throttled).

        The parameter services set each request through here, and ``set_parameters`` does
        too: every refusal passes here, whoever refused it (the callbacks below or rclpy's
        descriptor checks: read-only, type, range).
        """
        try:
            result = super().set_parameters_atomically(parameter_list)
        except ParameterNotDeclaredException as error:
            self._log_refused_parameters(parameter_list, str(error))
            raise
        if not result.successful:
            self._log_refused_parameters(parameter_list, result.reason)
        return result

    def set_parameters(self, parameter_list):
        """Set the parameters one by one, as rclpy does, each by ``set_parameters_atomically``."""
        return [self.set_parameters_atomically([parameter]) for parameter in parameter_list]

    def _log_refused_parameters(self, parameters, reason):
        """Log a refused set (WARN), at most once per ``WARN_THROTTLE_S``; not an empty one."""
        if parameters and self._refused_parameters_log():
            names = ', '.join(p.name for p in parameters)
            self.get_logger().warning(
                f'parameter set refused ({names}): {reason} (more in the next '
                f'{WARN_THROTTLE_S:g} s are counted in parameters_rejected on /diagnostics, '
                'not logged)')

    def _on_parameter_request(self, parameters):
        """Pre-set: count every request, refuse undeclared names, take integers as doubles.

        Requests minus applied sets = rejected ones. A name the node does not declare, the
        empty name included (rclpy's own check lets ``''`` through and would set it),
        raises ``UndeclaredParameterError``: a ``ParameterNotDeclaredException``, as rclpy
        raises for undeclared names, which the parameter services answer as a failed set
        with its reason. An integer for a double parameter (``ros2 param set /eha
        kp_a_per_rad 1``) is set as the double it means. An empty set (what a client may
        send to check the service answers) changes nothing and is not counted.
        """
        if parameters:
            self._parameter_requests += 1
        undeclared = [p.name for p in parameters if not self.has_parameter(p.name)]
        if undeclared:
            raise UndeclaredParameterError(self.get_fully_qualified_name(),
                                           close_matches(undeclared, self._declared_names()))
        return [as_declared_type(p, self.describe_parameter(p.name).type) for p in parameters]

    def _changes(self, parameters):
        """Return what a request changes: ``({i: params}, {i: faults}, watchdog or None)``.

        Each value is checked against its own rule here (``ParameterError`` named as the
        ROS parameter); whether the model can run the result is ``_validate_parameters``'s.
        """
        named = {p.name: p.value for p in parameters}
        physical, injected = self.actuators.split_changes(named)
        sets, faults = {}, {}
        for changes, accepted, into in ((physical, self._accepted, sets),
                                        (injected, self._accepted_faults, faults)):
            for i, named in changes.items():
                try:
                    into[i] = accepted[i].replace(**named)
                except ParameterError as error:
                    raise self.actuators.renamed(i, error) from None
        watchdog = None
        if 'command_timeout_s' in named or 'on_command_loss' in named:
            watchdog = (named.get('command_timeout_s', self._watchdog_config[0]),
                        named.get('on_command_loss', self._watchdog_config[1]))
            check_watchdog(*watchdog)
        return sets, faults, watchdog

    def _validate_parameters(self, parameters):
        """On-set: accept only a set the library validates; the reason names the rule.

        ``use_sim_time`` is refused here, before rclpy's own time source would switch the
        clock under a running clock lock; so are the node-level physical parameters of a
        node of several actuators (they were the actuators' defaults at start).
        """
        for p in parameters:
            if p.name == 'use_sim_time':
                return SetParametersResult(successful=False, reason=USE_SIM_TIME_READ_ONLY)
            if self.actuators.prefixed and p.name in PARAMETER_INFO:
                return SetParametersResult(successful=False, reason=(
                    f"{p.name} is the actuators' default at start, read-only at runtime: "
                    f'set <actuator>.{p.name} ({", ".join(self.actuators.names)})'))
        if not self._configured:
            return SetParametersResult(successful=True)  # configure checks them all
        try:
            sets, faults, _ = self._changes(parameters)
            for i in set(sets) | set(faults):
                self._check_runnable(i, sets.get(i, self._accepted[i]), self.fleet.dt,
                                     faults.get(i, self._accepted_faults[i]))
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _accept_parameters(self, parameters):
        """Post-set: queue the validated set; the next tick applies it between two steps."""
        if not parameters or not self._configured:
            return
        self.inputs.parameters_applied += 1
        sets, faults, watchdog = self._changes(parameters)
        for i, params in sets.items():
            self._accepted[i] = params
        for i, injected in faults.items():
            self._accepted_faults[i] = injected
        if watchdog is not None:
            self._watchdog_config = watchdog
        changes = {p.name: p.value for p in parameters if p.name in _RUNTIME_NODE_PARAMETERS
                   or self.actuators.split_parameter(p.name)[0] >= 0
                   or self.actuators.split_fault(p.name)[0] >= 0}
        if changes:
            self._pending.append((changes, sets, faults, watchdog))

    def _apply_pending(self):
        """Apply the parameter sets accepted since the last tick (before its steps)."""
        while self._pending:
            changes, sets, faults, watchdog = self._pending.popleft()
            for i, params in sets.items():
                self.fleet.set_params(i, params)
            for i, injected in faults.items():
                self.watchdog.set_faults(self.fleet, i, injected)
            if watchdog is not None:
                self.watchdog.configure(*watchdog)
            if 'publish_divider' in changes:
                self._publish_divider = changes['publish_divider']
            shown = ', '.join(f'{name}={value!r}' for name, value in changes.items())
            self.get_logger().info(
                f'parameters applied from step {self.fleet.steps + 1}: {shown}')
            self._log_substeps(sets)
            if self._recorder is not None:
                self._recorder.on_parameters(changes, self.get_clock().now().nanoseconds,
                                             self.fleet.steps)

    def _log_substeps(self, actuators):
        """Log the second-order sub-steps of ``actuators`` (indices)."""
        if self._model_name != 'second_order':
            return
        for i in actuators:
            params = self.fleet.params[i]
            facts = MODELS[self._model_name].checked_row(params, self.fleet.dt)[1]
            self.get_logger().info(
                f'{self.actuators.names[i]}: second_order model: {facts["substeps"]} '
                f'sub-step(s) of {facts["substep_s"] * 1e6:.2f} us per '
                f'{1e3 / self._rate_hz:g} ms step (stability limit 2*J/Ceq = '
                f'{params.second_order_dt_limit * 1e6:.2f} us)')

    # -- inputs -------------------------------------------------------------------------

    def _take_inputs(self):
        """Take the inputs received since the last tick, record them and apply them.

        Oldest first, within the tick's input budget (``INPUT_BUDGET_OF_STEP`` of a step
        period, and at least one message per input topic): under a flood the rest stays
        queued for the next ticks, so that no tick outlasts the clock lock.
        """
        recorder = self._recorder
        steps = self.fleet.steps
        index = self.actuators.index
        counters = self.inputs
        deadline_ns = time.monotonic_ns() + self._input_budget_ns
        for topic, taker in self._live_takers:
            limit = self._size_limits[topic.role]
            for data, arrived_ns in taker.take_all(TAKE_LIMIT):
                if len(data) > limit:
                    self._refuse_oversized(topic, taker.topic_name, len(data), limit)
                    if time.monotonic_ns() >= deadline_ns:
                        break
                    continue
                # How long ago it arrived (the backlog a tick takes late is not fresh);
                # under sim time every input is taken at its step.
                age_ns = 0 if self._sim_time else max(0, time.time_ns() - arrived_ns)
                command = topic.quantity == COMMAND
                explain = self._rejected_input_log.due()  # the reason is logged
                result = apply_input(topic, data, index,
                                     self._commands if command else self._loads, explain)
                if recorder is not None:  # what apply_input read of it, not read again
                    recorder.on_input(topic.role, data, self.get_clock().now().nanoseconds,
                                      steps, age_ns, clean=result.clean)
                if command:
                    if result.actuators:
                        self.watchdog.commanded(
                            result.actuators, int(arrival_steps_done(steps, age_ns,
                                                                     self.fleet.dt)),
                            self.fleet, self._commands, steps)
                    counters.commands += result.accepted
                    counters.commands_rejected += result.rejected
                else:
                    counters.loads += result.accepted
                    counters.loads_rejected += result.rejected
                counters.malformed += result.malformed
                if result.rejected and self._rejected_input_log():
                    self._step_log.warning(
                        f'{topic.topic}: {result.rejected} value(s) rejected: {result.reason}; '
                        'keeping the last good value (more in the next '
                        f'{WARN_THROTTLE_S:g} s are counted on /diagnostics, not logged)')
                if time.monotonic_ns() >= deadline_ns:
                    break

    def _refuse_oversized(self, topic, name, size, limit):
        """Count and log (throttled) a message of ``topic`` (``name``) refused on its size."""
        self.inputs.oversized += 1
        self._losses[f'{topic.role}/oversized'] += 1
        if self._oversized_log():
            self._step_log.warning(
                f'{name}: a message of {size} bytes refused unread: a node of '
                f'{len(self.actuators)} actuator(s) takes at most {limit} bytes there '
                f'(more in the next {WARN_THROTTLE_S:g} s are counted on /diagnostics, '
                'not logged)')

    def _count_lost(self):
        """Add the messages the middleware reported lost since the last look."""
        for topic, taker in self._takers:
            lost = taker.lost()
            key = f'{topic.role}/lost'
            rise = lost - self._losses[key]
            if rise > 0:
                self._losses[key] = lost
                self.inputs.lost += rise
                if self._lost_log():
                    self._step_log.warning(
                        f'{taker.topic_name}: {rise} message(s) lost on the way (the '
                        'sender could not keep them while the queue was full)')

    def _report_losses(self):
        """Hand the loss totals to the recorder when they changed."""
        losses = {key: count for key, count in self._losses.items() if count}
        report = getattr(self._recorder, 'on_input_losses', None)
        if report is not None and losses != self._reported_losses:
            report(losses, self.get_clock().now().nanoseconds, self.fleet.steps)
            self._reported_losses = losses

    def _drain_inputs(self):
        """Record the messages still queued once stepping has stopped: never applied.

        They arrived after the last step, so they act on no step; the run file keeps them
        (at the last step count, where a reader finds nothing after them) and
        ``unread_at_shutdown`` counts them. Once, and only what had arrived when it began
        (the first message of each topic that arrived later ends that topic's drain), so
        that a sender still flooding does not hold the shutdown up; and those taken after
        ``DRAIN_RECORD_S`` are counted, not recorded (a full queue of the largest message
        takes seconds to record on a busy machine): ``<role>/unrecorded_at_shutdown`` in
        the loss totals the run file keeps.
        """
        if self._drained:
            return
        self._drained = True
        recorder, steps = self._recorder, self.fleet.steps
        began_ns = time.time_ns()  # the arrival times' clock (take_all)
        record_until = time.monotonic() + DRAIN_RECORD_S
        taken_ns = self.get_clock().now().nanoseconds
        for topic, taker in self._takers:
            limit, unread, unrecorded = self._size_limits[topic.role], 0, 0
            for data, arrived_ns in self._drain_taker(taker):
                if len(data) > limit:
                    self._refuse_oversized(topic, taker.topic_name, len(data), limit)
                else:
                    unread += 1
                    if recorder is not None and time.monotonic() < record_until:
                        recorder.on_input(topic.role, data, taken_ns, steps)
                    elif recorder is not None:
                        unrecorded += 1
                if arrived_ns > began_ns:
                    break
            if unread:
                self.inputs.unread_at_shutdown += unread
                self.get_logger().info(
                    f'{taker.topic_name}: {unread} message(s) received after the last step, '
                    + ('recorded, ' if recorder is not None and not unrecorded else '')
                    + (f'{unrecorded} of them not recorded (counted), ' if unrecorded else '')
                    + 'not applied')
            if unrecorded:
                self._losses[f'{topic.role}/unrecorded_at_shutdown'] += unrecorded
        self._count_lost()

    def _drain_taker(self, taker):
        """Yield the queued messages of ``taker`` as ``take_all`` does, to the queue's end.

        A take returns nothing once the queue is empty; a message that arrived between
        that take and the wait set's look is taken on the next pass, a few times over.
        """
        for _ in range(DRAIN_RETRIES):
            yield from taker.take_all(TAKE_LIMIT * 100)
            if not messages_waiting([taker], self.context)[0]:
                return

    def _refresh_live_takers(self):
        """Keep the inputs of all actuators, and those with a publisher or a message waiting.

        (The list is swapped whole.) A message can only come from a matched publisher,
        and one whose publisher matched and left since the last refresh is seen waiting:
        no message is left untaken.
        """
        waiting = messages_waiting([taker for _, taker in self._takers], self.context)
        self._live_takers = [
            (topic, taker) for (topic, taker), queued in zip(self._takers, waiting)
            if topic.actuator < 0 or queued or taker.publisher_count()]

    def _check_graph(self):
        """Look in the graph for what no input message shows: deaf inputs, namesakes.

        The publishers of the inputs and of the recorded topics that the subscriptions
        cannot match (best effort, reliable), those of another message type than their
        topic's, and the other nodes of this node's
        fully qualified name. Each finding is logged (WARN) when it changes, and reported
        on ``/diagnostics`` as long as it lasts.
        """
        unmatched, wrong_type = [], []
        # The inputs, and the recorded extras (whose subscriptions have the inputs' QoS).
        topics = [(taker.topic_name, topic.msg_type) for topic, taker in self._takers]
        for name, msg_type in topics + self._record_topics:
            for info in self.get_publishers_info_by_topic(name):
                if info.node_name == UNKNOWN_NODE_NAME:
                    continue  # reported by its node's name at a later look
                publisher = f'{name} from {_node_of(info)}'
                if (self._input_reliability == 'reliable' and info.qos_profile.reliability
                        == ReliabilityPolicy.BEST_EFFORT):
                    unmatched.append(f'{publisher} (best effort)')
                if info.topic_type != msg_type:
                    wrong_type.append(f'{publisher} ({info.topic_type}, not {msg_type})')
        logger = self.get_logger()
        if unmatched and unmatched != self._unmatched:
            logger.warning(
                'publishers that cannot connect to the reliable inputs: '
                + ', '.join(unmatched) + '; restart with -p input_reliability:=best_effort')
        if wrong_type and wrong_type != self._wrong_type:
            logger.warning('publishers of the wrong message type on the inputs or recorded '
                           'topics (none of their messages arrives): ' + ', '.join(wrong_type))
        self._unmatched, self._wrong_type = unmatched, wrong_type
        me = (self.get_name(), self.get_namespace())
        duplicates = max(0, self.get_node_names_and_namespaces().count(me) - 1)
        if duplicates and duplicates != self._duplicate_nodes:
            logger.warning(
                f'{duplicates} other node(s) named {self.get_fully_qualified_name()} in the '
                'graph, on the same topics, parameters and services as this one; '
                'give each node its own name or namespace (-r __node:=NAME, -r __ns:=/NS)')
        self._duplicate_nodes = duplicates

    # -- stepping -----------------------------------------------------------------------

    def _lower_other_threads(self):
        """Give the process's threads that Python did not make ``other_threads_nice``.

        The middleware's reception and event threads (which copy a flood into the
        subscriptions' queues) then yield the CPU to the stepping thread; Python's own
        threads (this one, the main thread that runs the executor and the stop, the
        recorders' writers) keep their priority (``input_process``).
        """
        if self._other_threads_nice > 0:
            lower_other_threads({thread.native_id for thread in threading.enumerate()},
                                self._other_threads_nice)

    def _run_real_time(self):
        """Tick at the due time of each step until ``stop`` (the stepping thread)."""
        self._lower_other_threads()
        now = time.monotonic_ns()
        self._ros_offset_ns = self.get_clock().now().nanoseconds - now
        self.stepper.start(now, self.fleet.steps)
        self._next_diagnostics_ns = now + int(DIAGNOSTICS_PERIOD_S * _NS)
        while not self._stopping.is_set():
            delay = self.stepper.step_time_ns(self.fleet.steps + 1) - time.monotonic_ns()
            if delay > 0:
                time.sleep(delay * 1e-9)
            now = time.monotonic_ns()
            self._tick(now)
            if now >= self._next_diagnostics_ns:
                self._next_diagnostics_ns = now + int(DIAGNOSTICS_PERIOD_S * _NS)
                self._publish_diagnostics()

    def _run_sim_time(self):
        """Tick at every change of /clock until ``stop`` (the stepping thread, sim time).

        It waits on /clock itself, takes every sample received, sets the node's clock to
        it and ticks at once; between two samples (at least every ``SIM_WAIT_S``, and as
        soon as a request or the stop wakes it) it runs the services' requests and, once
        a second of the steady clock, ``/diagnostics``.
        """
        sim_clock = self._sim_clock
        wait_set = InputWaitSet([sim_clock.subscription], self.context, [self._wake])
        wait_ns = int(SIM_WAIT_S * _NS)
        self._next_diagnostics_ns = time.monotonic_ns() + int(DIAGNOSTICS_PERIOD_S * _NS)
        while not self._stopping.is_set():
            wait_set.wait(wait_ns)
            for now in sim_clock.take():
                self._on_clock(now)
            self._run_between_steps()
            steady = time.monotonic_ns()
            if steady >= self._next_diagnostics_ns:
                self._next_diagnostics_ns = steady + int(DIAGNOSTICS_PERIOD_S * _NS)
                self._publish_diagnostics()

    def _on_clock(self, now):
        """Sim-time tick at /clock ``now`` [ns]: anchor at the first reading, then follow it."""
        if not self.stepper.started or self._reanchor:
            if now <= 0:
                return
            self._reanchor = False
            self.stepper.start(now, self.fleet.steps)
            self.get_logger().info(f'/clock started at {now * 1e-9:.9f} s')
            return
        jumps = self.stepper.counters.clock_jumps_back
        self._tick(now)
        if self.stepper.counters.clock_jumps_back != jumps:
            self.get_logger().warning(
                f'/clock jumped back to {now * 1e-9:.9f} s; the model continues from its '
                'state at the new time')

    def _tick(self, now):
        """One tick, its effects in order: inputs, parameters, the due steps, the lock."""
        self._take_inputs()
        self._apply_pending()
        self._run_between_steps()
        self._run_steps(self.stepper.due(now, self.fleet.steps))
        behind = self.stepper.steps_at(now) - self.fleet.steps
        if behind > self._worst_steps_behind:
            self._worst_steps_behind = behind

    def _run_steps(self, count):
        if not count:
            return
        fleet = self.fleet
        recorder = self._recorder
        publish_time = self.get_clock().now().nanoseconds if recorder is not None else 0
        flags, flag_steps = fleet.saturation_flags, self._flag_steps
        watchdog = self.watchdog
        for _ in range(count):
            step = fleet.steps + 1
            engaged = watchdog.before_step(step - 1, self._commands, fleet)
            if engaged:
                self._step_log.warning(
                    f'step {step}: no command for {watchdog.timeout_s:g} s: '
                    + ', '.join(self.actuators.names[i] for i in engaged)
                    + f' to the safe state ({watchdog.action}) until the next command')
            try:
                fleet.step(self._commands, self._loads)
            except FloatingPointError as error:
                self._failed_steps += fleet.failed
                if self._failed_step_log():
                    self._step_log.error(f'step {step}: {error}')
                if fleet.failed.all():
                    self.failed_steps += 1
                    if recorder is not None:
                        recorder.on_step_failed(step, publish_time)
                    continue
            flag_steps += flags != 0
            if step % self._publish_divider:
                continue
            payloads = self._encode(fleet.state_arrays,
                                    self._ros_offset_ns + self.stepper.step_time_ns(step))
            for publish, data in zip(self._publish, payloads.values()):
                publish(data)
            if recorder is not None:
                recorder.on_step(step, publish_time, payloads)
        if recorder is not None:
            recorder.on_steps_done(fleet.steps, publish_time)

    # -- diagnostics --------------------------------------------------------------------

    def _publish_diagnostics(self):
        self._count_lost()
        self._report_losses()
        self._count_recorded_lost()
        self._report_record_losses()
        now_steady = time.monotonic_ns()
        timing = self.stepper.counters.as_dict()
        inputs = self.inputs.as_dict()
        inputs['parameters_rejected'] = self._parameter_requests - inputs['parameters_applied']
        previous = self._previous_report
        window_s = ((now_steady - previous['steady_ns']) * 1e-9 if previous
                    else DIAGNOSTICS_PERIOD_S)
        node = self.get_fully_qualified_name()
        fleet = self.fleet
        statuses = [
            timing_status(
                node, timing, previous and previous['timing'], window_s,
                model=self._model_name, rate_hz=self._rate_hz, substeps=max(self.fleet.substeps),
                sim_time=self._sim_time, started=self.stepper.started,
                failed_steps=self.failed_steps,
                previous_failed_steps=previous['failed_steps'] if previous else 0,
                model_steps=fleet.steps, worst_steps_behind=self._worst_steps_behind,
                active=self._active),
            input_status(node, inputs, previous and previous['inputs'], self._unmatched,
                         self._wrong_type, self._duplicate_nodes),
        ]
        for i, counters in enumerate(self.actuator_counters):
            for row, counter in enumerate(_FLAG_COUNTERS):
                setattr(counters, counter, int(self._flag_steps[row, i]))
            counters.failed_steps = int(self._failed_steps[i])
            statuses.append(actuator_status(
                node, counters.as_dict(), end_stop=int(fleet.end_stop[i]),
                current_saturated=int(fleet.current_saturated[i]),
                spool_on_stop=int(fleet.spool_on_stop[i]),
                pressure_saturated=int(fleet.pressure_saturated[i]),
                actuator=self.actuators.label(i), faults=fleet.faults[i].active(),
                command_lost=self.watchdog.action if self.watchdog.engaged[i] else ''))
        if self._recorder is not None and hasattr(self._recorder, 'diagnostic_status'):
            status = self._recorder.diagnostic_status()
            if status is not None:
                statuses.append(status)
                self._log_recorder_problem(status)
        self.stepper.reset_recent()
        self._previous_report = {'steady_ns': now_steady, 'timing': timing, 'inputs': inputs,
                                 'failed_steps': self.failed_steps}
        now_ros = self.get_clock().now().nanoseconds
        sec, nanosec = divmod(now_ros, _NS)
        data = encode_diagnostic_array(sec, nanosec, statuses)
        self._diagnostics.publish(data)
        if self._recorder is not None:
            self._recorder.on_diagnostics(data, now_ros, fleet.steps)

    # -- recorder -----------------------------------------------------------------------

    def attach_recorder(self, recorder) -> None:
        """Hand every input, output and parameter change from now on to ``recorder``."""
        recorder.on_start(self.run_info())
        self._run_recorder = recorder
        self._hook_recorders()

    def close_recorder(self) -> None:
        """Stop stepping, then detach and close the recorder, if any (at shutdown).

        A problem the recorder met up to its close (its status not OK) is logged, and
        where the run file is.
        """
        self.stop()
        if not self._configured:
            return
        self._drain_inputs()
        self._report_losses()
        self._drain_recorded()
        self._report_record_losses()
        if self._take is not None:
            self._detach_take().close()
        recorder, self._run_recorder, self._recorder = self._run_recorder, None, None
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
        topics = {topic.role: taker.topic_name for topic, taker in self._takers}
        topics.update({role: publisher.topic_name for role, publisher in self._outputs.items()})
        topics['diagnostics'] = self._diagnostics.topic_name
        return RunInfo(
            node=self.get_fully_qualified_name(), version=__version__,
            model=self._model_name, preset=self._preset, rate_hz=self._rate_hz,
            dt_s=self.fleet.dt, substeps=max(self.fleet.substeps), sim_time=self._sim_time,
            start_time_ns=self.get_clock().now().nanoseconds, topics=topics,
            output_topics=describe_topics(run_output_topics(self.actuators)),
            actuators=list(self.actuators.names),
            record_topics=[{'topic': topic, 'type': msg_type}
                           for topic, msg_type in self._record_topics],
            parameters={name: value for name, value in self._values().items()
                        if name not in IDENTITY_PARAMETERS})
