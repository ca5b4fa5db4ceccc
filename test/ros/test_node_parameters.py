"""The eha node's parameter declarations: every model parameter described, ranges, read-only."""

from eha_ros.model.outputs import ACTUATOR_STATES, OUTPUT_TOPICS
from eha_ros.model.parameters import PARAMETER_INFO, ParameterError, preset
from eha_ros.model.second_order import SecondOrderModel
from eha_ros.ros.node import EhaNode
import pytest
import rclpy
from rclpy.parameter import Parameter
import ros_helpers  # noqa: F401  (isolates the session's ROS domain)


def make_node(context, **overrides):
    return EhaNode(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in overrides.items()])


def test_every_model_parameter_is_declared_with_its_unit_symbol_and_default(context):
    node = make_node(context)
    try:
        defaults = preset('reversible').as_dict()
        for name, (symbol, unit, _) in PARAMETER_INFO.items():
            descriptor = node.describe_parameter(name)
            assert f'[{unit}]' in descriptor.description and symbol in descriptor.description
            assert not descriptor.read_only
            assert node.get_parameter(name).value == defaults[name]
        for name in ('model', 'rate', 'preset', 'joint_name'):
            assert node.describe_parameter(name).read_only
        assert not node.describe_parameter('publish_divider').read_only
        efficiency = node.describe_parameter('opposing_efficiency').floating_point_range[0]
        assert (efficiency.from_value, efficiency.to_value) == (0.0, 1.0)
    finally:
        node.destroy_node()


def test_the_preset_supplies_the_efficiencies_unless_given(context):
    node = make_node(context, preset='irreversible', aiding_efficiency=-0.2)
    try:
        params = node.fleet.params[0]
        assert params.opposing_efficiency == preset('irreversible').opposing_efficiency
        assert params.aiding_efficiency == -0.2
    finally:
        node.destroy_node()


def test_the_second_order_model_substeps_below_its_stability_limit(context):
    node = make_node(context, model='second_order', rate=500.0)
    try:
        model = SecondOrderModel(node.fleet.params[0], node.fleet.dt)
        assert model.substep_s < model.params.second_order_dt_limit
        assert node.run_info().substeps == model.substeps > 1
    finally:
        node.destroy_node()


def test_an_invalid_startup_set_names_the_parameter(context):
    with pytest.raises(ParameterError) as raised:
        make_node(context, static_friction_nm=0.5)  # below dynamic_friction_nm 1.0
    assert raised.value.name == 'dynamic_friction_nm'


class ListRecorder:
    """The recorder hook's consumer: keeps every call (its keyword arguments in ``keywords``)."""

    def __init__(self):
        self.calls, self.keywords = [], []

    def __getattr__(self, name):
        if not name.startswith('on_') and name != 'close':
            raise AttributeError(name)

        def call(*args, **keywords):
            self.calls.append((name, args))
            self.keywords.append(keywords)
        return call


def test_the_recorder_hook_gets_inputs_as_received_outputs_and_parameter_changes(context):
    from eha_ros.recording.cdr import decode_float64, encode_float64
    from std_msgs.msg import Float64
    from rclpy.executors import SingleThreadedExecutor
    recorder = ListRecorder()
    node_steps = []
    node = make_node(context)
    node.attach_recorder(recorder)
    sender = rclpy.create_node('sender', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(sender)
    try:
        publisher = sender.create_publisher(Float64, 'command', 10)
        ros_helpers.wait_until(lambda: publisher.get_subscription_count() > 0, 10.0,
                               lambda: executor.spin_once(timeout_sec=0.01), 'matching')
        publisher.publish(Float64(data=0.25))
        ros_helpers.wait_until(lambda: any(c[0] == 'on_input' for c in recorder.calls), 10.0,
                               lambda: executor.spin_once(timeout_sec=0.01), 'the input')
        received = len(recorder.calls)
        ros_helpers.wait_until(lambda: len(recorder.calls) > received + 100, 10.0,
                               lambda: executor.spin_once(timeout_sec=0.01), 'steps after it')
        node.set_parameters([Parameter('kp_a_per_rad', value=0.07)])
        # Accepted now, applied by the next tick (between two steps), recorded then.
        ros_helpers.wait_until(lambda: any(c[0] == 'on_parameters' for c in recorder.calls),
                               10.0, lambda: executor.spin_once(timeout_sec=0.01),
                               'the change applied')
        node.close_recorder()
        node_steps.append(node.fleet.steps)
    finally:
        executor.shutdown()
        sender.destroy_node()
        node.destroy_node()
    names = [name for name, _ in recorder.calls]
    assert names[0] == 'on_start' and names[-1] == 'close'
    info = recorder.calls[0][1][0]
    assert info.model == 'first_order' and info.rate_hz == 1000.0
    assert 'rate' not in info.parameters  # stored once, as rate_hz
    assert info.topics['joint_states'] == '/joint_states'
    (role, data, _, step, age_ns), keywords = next(
        (args, keywords) for (name, args), keywords in zip(recorder.calls, recorder.keywords)
        if name == 'on_input')
    assert role == 'command' and bytes(data)[:12] == encode_float64(0.25)
    assert bytes(keywords['clean']) == encode_float64(0.25)  # as apply_input read it
    assert age_ns >= 0  # how long before it was taken the middleware had it
    assert decode_float64(data) == 0.25
    outputs = [args for name, args in recorder.calls if name == 'on_step']
    # Every step's payloads under the roles of the outputs table (and actuator_states, the
    # one actuator's other outputs in one message), no topic names.
    roles = {t.role for t in OUTPUT_TOPICS} | {ACTUATOR_STATES}
    assert all(set(payloads) == roles for _, _, payloads in outputs)
    steps = [step_ for step_, _, _ in outputs]
    assert steps == list(range(steps[0], steps[0] + len(steps)))  # one per step, in order
    assert 0 <= step < steps[-1]  # it took effect within the recorded steps
    assert steps[-1] <= node_steps[0]
    changes, _, _ = next(args for name, args in recorder.calls if name == 'on_parameters')
    assert changes == {'kp_a_per_rad': 0.07}
