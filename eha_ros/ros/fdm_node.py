"""``eha_fdm``'s node: the JSBSim aircraft flying on the positions ``eha_node`` reports.

Thin: the aircraft, its frames and the hinge loads are ``eha_ros.flight.aircraft``; the
order of one step is the offline loop's (``flight.loop``). It subscribes to
``joint_states`` (the positions the aircraft flies on) and ``autopilot/status``, and
publishes, stamped with the model time:

- ``aircraft/imu`` (``sensor_msgs/Imu``, frame ``base_link``: orientation of FLU in ENU,
  body rates and specific force in FLU), ``aircraft/odometry`` (``nav_msgs/Odometry``,
  frame ``odom`` (ENU, origin at the start), child ``base_link``: position, orientation,
  body-axis velocity and rates), ``aircraft/air_data`` (``std_msgs/Float64MultiArray``,
  ``AIR_DATA_LABELS``): in lock-step at every law step, in real time at every FDM step;
- ``joint_loads`` (``sensor_msgs/JointState``: each actuator's hinge load TLD [N*m] as
  ``effort``), every step.

Two clock modes (docs/flight.md, "The ROS loop"):

- *lock-step*: it owns ``/clock``. It anchors the node's clock at ``ORIGIN_NS``, then for
  each step k: at a law step it publishes the state and waits for the autopilot's status
  answering it (the autopilot publishes it once the node has acknowledged its commands);
  it sets the faults the scenario schedules at step k through the node's
  ``set_parameters`` (applied before the node's next step); it publishes the loads of
  step k and the clock of step k + 1, waits for the node's ``joint_states`` of that step,
  and steps the aircraft on its positions. Deterministic, as fast as the CPU allows.
- *real time*: the node and the autopilot on their own steady clocks, the FDM at
  ``fdm_rate`` on the latest ``joint_states``.
"""

import struct
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from .autopilot_node import INPUT_WRITER_QOS, QOS
from .clock_stepper import ClockStepper
from .diagnostics import CLOCK_LOCKED, CLOCK_STATE_KEY
from .input_subscription import InputWaitSet, TakenSubscription
from .private_node import PrivateNode
from .spin_until import wait_until
from ..flight.aircraft import Aircraft, STATE_INDEX
from ..flight.law import allocation, LAW_OUTPUTS
from ..flight.loop import FlightRun, trim_pitch
from ..flight.scenario import FlightScenario
from ..model.actuators import Actuators
from ..recording.cdr import (decode_float64_multi_array, decode_joint_state_fields,
                             encode_float64_multi_array, encode_imu, encode_odometry,
                             encode_time, joint_state_template)
from ..sim.fault_schedule import FaultSchedule

__all__ = ['AIR_DATA_LABELS', 'FdmNode', 'ORIGIN_NS', 'RECORDED_TOPICS']

# The fields of aircraft/air_data, in order (its layout's label lists them): the model
# time [s], true airspeed [m/s], altitude above sea level [m], alpha and beta [rad],
# dynamic pressure [Pa], Mach number.
AIR_DATA_LABELS = ('time_s', 'airspeed_mps', 'altitude_m', 'alpha_rad', 'beta_rad',
                   'qbar_pa', 'mach')
# Where the law's three deflections are in the autopilot's status (after its stamp).
_DEFLECTIONS = tuple(LAW_OUTPUTS.index(name)
                     for name in ('aileron_rad', 'elevator_rad', 'rudder_rad'))
# What the node records of the flight besides its own topics (``record_topics``): the
# aircraft state this node publishes and the autopilot's references and status, by their
# names relative to the namespace of the flight.
RECORDED_TOPICS = (('aircraft/imu', 'sensor_msgs/msg/Imu'),
                   ('aircraft/odometry', 'nav_msgs/msg/Odometry'),
                   ('aircraft/air_data', 'std_msgs/msg/Float64MultiArray'),
                   ('autopilot/status', 'std_msgs/msg/Float64MultiArray'))
# The sim time of step 0 [ns] (the node's stamps start there).
ORIGIN_NS = 1_000_000_000
_TIMEOUT_S = 10.0
_LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
_MATCH_TIMEOUT_S = 30.0
# The longest one wait set wait [ns]: a Ctrl-C is seen between two.
_WAIT_SLICE_NS = 10_000_000
# The most messages of one subscription taken at once.
_TAKE_LIMIT = 100
_STAMP = struct.Struct('<iI')


class FdmNode:
    """The aircraft as a node on a context of its own (``fly_lock_step``, ``fly_real_time``).

    ``node``: the emulator node's fully qualified name, whose ``set_parameters`` takes the
    scenario's faults. ``recorded``: the node records the state topics
    (``RECORDED_TOPICS``): the flight waits for its subscriptions to them too.
    """

    def __init__(self, scenario: FlightScenario, aircraft: Aircraft, lock_step: bool = True,
                 node: str = '/eha', recorded: bool = False) -> None:
        """Create the node's publishers and subscriptions (the clock in lock-step)."""
        self.scenario = scenario
        self.aircraft = aircraft
        self.lock_step = lock_step
        config = scenario.config
        # Default heartbeats: this node never waits for an acknowledgement.
        self._ros = PrivateNode('eha_fdm')
        ros = self.node = self._ros.node
        self._recorded = recorded
        # The state as the node's inputs are written (a deep history): the node recording
        # it receives every message even when its CPU is starved for a while.
        self._imu = ros.create_publisher(Imu, 'aircraft/imu', INPUT_WRITER_QOS)
        self._odometry = ros.create_publisher(Odometry, 'aircraft/odometry', INPUT_WRITER_QOS)
        self._air_data = ros.create_publisher(Float64MultiArray, 'aircraft/air_data',
                                              INPUT_WRITER_QOS)
        self._loads = ros.create_publisher(JointState, 'joint_loads', INPUT_WRITER_QOS)
        self._clock = ros.create_publisher(Clock, '/clock', QOS) if lock_step else None
        self._positions = None
        self._stamp_ns = -1
        self._status = {}
        self._locked = False
        self._timing = node + ': timing'
        # (late ticks, steps) of the node's last timing report on /diagnostics, or None.
        self.node_timing = None
        # The inputs are taken by the flight loop itself, no executor: in lock-step it waits
        # on a wait set of these three alone; in real time the node publishes at its
        # rate, the FDM steps at its own and takes the latest positions at each step (a
        # history of one: the newest) and whatever else came.
        self._subscriptions = (
            (TakenSubscription(ros, JointState, 'joint_states', QOS if lock_step else _LATEST),
             self._on_joint_states),
            (TakenSubscription(ros, Float64MultiArray, 'autopilot/status', QOS),
             lambda data: self._on_status(decode_float64_multi_array(data))),
            (TakenSubscription(ros, DiagnosticArray, '/diagnostics', QOS),
             lambda data: self._on_diagnostics(deserialize_message(data, DiagnosticArray))))
        self._wait_set = InputWaitSet([s for s, _ in self._subscriptions], self._ros.context)
        self._parameters = ros.create_client(SetParameters, node + '/set_parameters')
        self._names = list(config.actuator_names)
        # joint_loads as CDR bytes: a template whose stamp and efforts each step fills in.
        self._loads_template, fields = joint_state_template(self._names,
                                                            (0, 0, len(self._names)))
        self._loads_at = fields[0][0]
        self._loads_packer = struct.Struct('<%dd' % len(self._names))
        self._actuators = Actuators(self._names)
        self._allocation = allocation(config)
        self._stepper = ClockStepper(config.rate_hz)
        self._stepper.start(0)

    def _on_joint_states(self, data):
        stamp, names, positions, velocities, efforts = decode_joint_state_fields(data)
        if list(names) == self._names:
            self._stamp_ns = stamp
            self._positions = (np.array(positions), np.array(velocities), np.array(efforts))

    def _on_status(self, data):
        self._status[int(data[0])] = list(data[1:])

    def _on_diagnostics(self, message):
        for status in message.status:
            if status.name != self._timing:
                continue
            values = {value.key: value.value for value in status.values}
            if values.get(CLOCK_STATE_KEY) == CLOCK_LOCKED:
                self._locked = True
            if 'late_ticks' in values and 'steps' in values:
                self.node_timing = (int(values['late_ticks']), int(values['steps']))

    def _take(self):
        """Take every message waiting on the three subscriptions; hand each to its handler."""
        for subscription, handle in self._subscriptions:
            for data, _ in subscription.take_all(_TAKE_LIMIT):
                handle(data)

    def _wait(self, condition, what, timeout_s=_TIMEOUT_S, retry=None, retry_period_s=0.1):
        """Take the inputs until ``condition()``, waiting on their wait set between takes.

        ``retry()`` every ``retry_period_s``. :raises TimeoutError: past ``timeout_s``.
        """
        def wait_and_take():
            self._wait_set.wait(_WAIT_SLICE_NS)
            self._take()

        self._take()
        wait_until(condition, timeout_s, what, wait_and_take, retry=retry,
                   retry_period_s=retry_period_s)

    def _spin(self, condition, what, timeout_s=_TIMEOUT_S):
        """Spin the executor (a service's answer) until ``condition()``, within ``timeout_s``."""
        self._ros.spin_until(condition, timeout_s, what, spin_s=0.01, error=TimeoutError)

    def _publish_state(self, state, stamp_ns):
        s = dict(zip(STATE_INDEX, state.tolist()))
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        orientation = (s['qx'], s['qy'], s['qz'], s['qw'])
        rates = (s['p_flu'], s['q_flu'], s['r_flu'])
        self._imu.publish(encode_imu(sec, nanosec, 'base_link', orientation, rates,
                                     (s['ax_flu'], s['ay_flu'], s['az_flu'])))
        self._odometry.publish(encode_odometry(
            sec, nanosec, 'odom', 'base_link', (s['east_m'], s['north_m'], s['up_m']),
            orientation, (s['u_flu'], s['v_flu'], s['w_flu']), rates))
        self._air_data.publish(encode_float64_multi_array(
            [s[name] for name in AIR_DATA_LABELS], ','.join(AIR_DATA_LABELS)))

    def _publish_loads(self, loads, stamp_ns):
        message = bytearray(self._loads_template)
        _STAMP.pack_into(message, 4, *divmod(stamp_ns, 1_000_000_000))
        self._loads_packer.pack_into(message, self._loads_at, *loads.tolist())
        self._loads.publish(bytes(message))

    def _publish_clock(self, time_ns):
        self._clock.publish(encode_time(*divmod(time_ns, 1_000_000_000)))

    def _prime_parameters(self):
        """Wait until the node's ``set_parameters`` answers this client.

        A service found (``service_is_ready``) may not have discovered the client's
        response reader yet, and a response sent then is lost: an empty request, which
        changes nothing, is sent until one is answered.
        """
        self._spin(self._parameters.service_is_ready, "the node's set_parameters",
                   _MATCH_TIMEOUT_S)
        deadline = time.monotonic() + _MATCH_TIMEOUT_S
        while True:
            future = self._parameters.call_async(SetParameters.Request())
            try:
                self._spin(future.done, "the node's set_parameters", 1.0)
                return
            except TimeoutError:
                if time.monotonic() > deadline:
                    raise

    def _set_faults(self, changes):
        """Set ``{parameter: value}`` on the node; wait for its answer; refuse a refusal."""
        request = SetParameters.Request()
        request.parameters = [Parameter(name, value=value).to_parameter_msg()
                              for name, value in changes]
        future = self._parameters.call_async(request)
        self._spin(future.done, 'the node to set the faults')
        for (name, _), result in zip(changes, future.result().results):
            if not result.successful:
                raise RuntimeError(f'the node refused {name}: {result.reason}')

    def _fault_changes(self, i, events):
        """Return the parameter changes of actuator ``i``'s fault ``events`` (in order)."""
        changes = []
        for event in events:
            if event.name != 'ramp_s':
                changes.append((self._actuators.fault_parameter(i, 'ramp_s'),
                                float(event.ramp_s)))
            changes.append((self._actuators.fault_parameter(i, event.name), event.value))
        return changes

    def _match(self):
        """Wait for the node and the autopilot to be on the graph.

        A node recording the state subscribes to every state topic (the Imu then has two
        subscribers), and no state message may precede its subscription.
        """
        matches = [(self._loads, 1, 'the node on joint_loads'),
                   (self._imu, 1, 'the autopilot on aircraft/imu')]
        if self._recorded:
            matches += [(self._imu, 2, 'the autopilot and the node on aircraft/imu'),
                        (self._odometry, 1, 'the node on aircraft/odometry'),
                        (self._air_data, 1, 'the node on aircraft/air_data')]
        for publisher, count, what in matches:
            self._wait(lambda p=publisher, n=count: p.get_subscription_count() >= n, what,
                       _MATCH_TIMEOUT_S)
        if any(self.scenario.faults.values()):
            self._prime_parameters()

    def fly_lock_step(self) -> FlightRun:
        """Fly the scenario in lock-step with the node and the autopilot; return the run.

        ``true_angle`` is left NaN: the node's recording holds it (``eha_flight`` fills it).

        :raises TimeoutError: the node or the autopilot stopped answering (named).
        """
        scenario, aircraft = self.scenario, self.aircraft
        config = scenario.config
        divider = config.law_divider()
        # The scenario's faults as the node's parameter changes, by step. Faults the
        # actuators file sets the node reads from that file itself (the offline loop too).
        events = {}
        for i, name in enumerate(self._names):
            schedule = scenario.faults.get(name, FaultSchedule())
            for step, at_step in schedule.by_step(config.dt).items():
                events.setdefault(step, []).extend(self._fault_changes(i, at_step))
        self._wait(lambda: self._clock.get_subscription_count() > 0, 'a /clock subscriber',
                   _MATCH_TIMEOUT_S)
        self._match()
        self._publish_clock(ORIGIN_NS)
        self._wait(lambda: self._locked, 'the node to take /clock', _MATCH_TIMEOUT_S,
                   retry=lambda: self._publish_clock(ORIGIN_NS))
        steps = scenario.steps()
        n = len(self._names)
        state = aircraft.state
        run = FlightRun(scenario, steps, n, trim_pitch(state))
        run.state[0] = state
        run.true_angle[:] = np.nan
        reported = np.zeros(n)
        law, commands = [0.0] * len(LAW_OUTPUTS), np.zeros(n)
        step_time = self._stepper.step_time_ns
        began = time.perf_counter()
        for k in range(steps):
            now_ns = ORIGIN_NS + step_time(k)
            if k % divider == 0:
                self._publish_state(state, now_ns)
                # Repeated until answered: the first one may precede the autopilot's
                # subscription (the graph can still list a stopped autopilot's).
                self._wait(lambda: now_ns in self._status,
                           f'the autopilot to answer the state of step {k}',
                           retry=lambda: self._publish_state(state, now_ns))
                law = self._status.pop(now_ns)
                commands = self._allocation @ np.array([law[i] for i in _DEFLECTIONS])
            if k in events:
                self._set_faults(events[k])
            loads = aircraft.loads(reported)
            self._publish_loads(loads, now_ns)
            target = ORIGIN_NS + step_time(k + 1)
            self._publish_clock(target)
            self._wait(lambda: self._stamp_ns >= target, f'the node to publish step {k + 1}',
                       retry=lambda: self._publish_clock(target))
            reported, velocity, effort = self._positions
            aircraft.step(reported)
            if (k + 1) % divider == 0 or k + 1 == steps:
                state = aircraft.read_state()
                run.state[(k + divider) // divider] = state
            run.command[k], run.load[k], run.angle[k] = commands, loads, reported
            run.velocity[k], run.motor_torque[k] = velocity, effort
            run.law[k] = law
        run.wall_time_s = time.perf_counter() - began
        return run

    def fly_real_time(self) -> FlightRun:
        """Fly the scenario in real time: the FDM at its own rate on the latest positions.

        The run's rows are the FDM's steps (``dt`` = 1/``fdm_rate``); the faults are set
        at their times on the FDM's clock. Returns the run (``law`` from the latest status).
        """
        scenario, aircraft = self.scenario, self.aircraft
        dt = aircraft.dt
        steps = int(round(scenario.duration_s / dt))
        n = len(self._names)
        self._match()
        self._wait(lambda: self._take_positions() is not None, 'joint_states',
                   _MATCH_TIMEOUT_S)
        run = FlightRun(scenario, steps, n, trim_pitch(aircraft.state))
        run.dt = dt
        run.t = (np.arange(steps) + 1.0) * dt
        run.state = np.empty((steps + 1, len(STATE_INDEX)))
        run.state_t = np.arange(steps + 1) * dt
        run.state[0] = state = aircraft.state
        run.true_angle[:] = np.nan
        pending = sorted((event.time_s, i, event) for i, name in enumerate(self._names)
                         for event in scenario.faults.get(name, FaultSchedule()).events)
        law = [0.0] * len(LAW_OUTPUTS)
        period_ns = round(dt * 1e9)
        began = time.monotonic_ns()
        for k in range(steps):
            due = began + k * period_ns
            early_ns = due - time.monotonic_ns()
            if early_ns > 0:
                time.sleep(early_ns * 1e-9)
            t_s = k * dt
            while pending and pending[0][0] <= t_s:
                _, i, event = pending.pop(0)
                self._set_faults(self._fault_changes(i, [event]))
            now_ns = ORIGIN_NS + k * period_ns
            self._publish_state(state, now_ns)
            reported, velocity, effort = self._take_positions()
            loads = aircraft.loads(reported)
            self._publish_loads(loads, now_ns)
            aircraft.step(reported)
            state = aircraft.read_state()
            run.state[k + 1] = state
            if self._status:
                law = self._status[max(self._status)]
                self._status.clear()
            run.command[k] = self._allocation @ np.array([law[i] for i in _DEFLECTIONS])
            run.load[k], run.angle[k] = loads, reported
            run.velocity[k], run.motor_torque[k] = velocity, effort
            run.law[k] = law
        run.wall_time_s = (time.monotonic_ns() - began) * 1e-9
        return run

    def _take_positions(self):
        """Take the inputs waiting (real time); return the latest positions, or None."""
        self._take()
        return self._positions

    def close(self) -> None:
        """Destroy the subscriptions, the node and its context."""
        for subscription, _ in self._subscriptions:
            subscription.destroy()
        self._ros.close()
