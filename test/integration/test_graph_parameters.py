"""
Parameters of running node processes, changed through the ROS services.

The hybrid controller (namespace ``/p``) and the feedforward compensator
(namespace ``/q``) run as processes in lockstep; this process feeds their
inputs, records their outputs and calls their ``set_parameters`` services:
a change takes effect on the next sample, a bad value is refused with a
reason and the running value stays. Bad start-up parameters end a node with
exit code 1 and one error line. ``-p name:=value`` after the package's
params files overrides them, as a ROS user expects.

ROS domain: this module's own (see ``ros_test_env``); discovery stays on
this host.
"""

from pathlib import Path
import signal

from hvi_ros.core.feedforward import PaperFeedforward
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, PAPER_PRINTED_HYSTERESIS
from hvi_ros.nodes import feedforward_compensator
from hvi_ros.ros.graph_processes import NodeProcess, ros_environment
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
CONFIG = Path(__file__).resolve().parents[2] / 'config'
TIMEOUT = scaled(60.0)
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
REST = K_V * INITIAL_VOLTAGE + Y0


class Client:
    """Inputs, outputs and parameter services of one running node."""

    def __init__(self, context, executor, namespace, node_name, outputs):
        self.node = TopicRecorder(f'client_{node_name}', context=context, namespace=namespace)
        self.executor = executor
        executor.add_node(self.node)
        self.service = f'{namespace}/{node_name}'
        self.outputs = {topic: self.node.record(topic) for topic in outputs}
        self._publishers = {}

    def publish(self, topic, value):
        if topic not in self._publishers:
            self._publishers[topic] = self.node.create_publisher(Float64, topic,
                                                                 LOOP_PUBLISHER_QOS)
        self._publishers[topic].publish(Float64(data=float(value)))

    def step(self, inputs, output):
        """Publish one sample's inputs and return the output it gives."""
        values = self.outputs[output]
        count = len(values)
        for topic, value in inputs:
            self.publish(topic, value)
        assert spin_until(self.executor, lambda: len(values) > count, TIMEOUT)
        return values[count]

    def _call(self, kind, suffix, request):
        client = self.node.create_client(kind, f'{self.service}/{suffix}')
        try:
            assert spin_until(self.executor, client.service_is_ready, TIMEOUT)
            future = client.call_async(request)
            assert spin_until(self.executor, future.done, TIMEOUT)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, **values):
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        return self._call(SetParameters, 'set_parameters', request).results

    def set_parameters_atomically(self, **values):
        request = SetParametersAtomically.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        return self._call(SetParametersAtomically, 'set_parameters_atomically', request).result

    def get_parameter(self, name):
        response = self._call(GetParameters, 'get_parameters', GetParameters.Request(names=[name]))
        return parameter_value_to_python(response.values[0])


@pytest.fixture(scope='module')
def ros(context):
    executor = SingleThreadedExecutor(context=context)
    env = ros_environment(DOMAIN_ID)
    lockstep = {'time_mode': 'lockstep'}
    processes = {
        'hybrid_controller': NodeProcess('hybrid_controller', env, namespace='/p',
                                         parameters=lockstep),
        'feedforward_compensator': NodeProcess('feedforward_compensator', env,
                                               namespace='/q', parameters=lockstep),
    }
    clients = {
        'hybrid_controller': Client(context, executor, '/p', 'hybrid_controller',
                                    ['drive_voltage']),
        'feedforward_compensator': Client(context, executor, '/q',
                                          'feedforward_compensator',
                                          ['feedforward_voltage']),
    }
    try:
        yield clients, processes, context, executor
    finally:
        for process in processes.values():
            process.close()
        for client in clients.values():
            executor.remove_node(client.node)
            client.node.destroy_node()


def _sample(setpoint, feedforward, measurement=None):
    inputs = [('displacement_setpoint', setpoint), ('feedforward_voltage', feedforward)]
    if measurement is not None:
        inputs.append(('measured_displacement', measurement))
    return inputs


def test_mode_change_takes_effect_and_bad_values_are_refused(ros):
    controller = ros[0]['hybrid_controller']
    assert controller.step(_sample(REST, 20.0, REST), 'drive_voltage') == 20.0
    (result,) = controller.set_parameters(mode='feedforward')
    assert result.successful
    # Feedforward mode needs no measurement and outputs the feedforward voltage.
    assert controller.step(_sample(REST, 25.0), 'drive_voltage') == 25.0

    refused = {
        'mode': ('fast', 'mode must be one of'),
        'p': (-1.0, 'out of range'),
        'v_min': (200.0, 'v_min < v_max'),
        'time_mode': ('realtime', 'read-only'),
    }
    for name, (value, reason) in refused.items():
        (result,) = controller.set_parameters(**{name: value})
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert controller.get_parameter('mode') == 'feedforward'
    assert controller.get_parameter('v_min') == 0.0
    assert controller.step(_sample(REST, 26.0), 'drive_voltage') == 26.0


def test_integer_values_of_doubles_are_stored_as_doubles(ros):
    controller = ros[0]['hybrid_controller']
    (result,) = controller.set_parameters(p=1)
    assert result.successful
    value = controller.get_parameter('p')
    assert value == 1.0 and isinstance(value, float)


def test_inverse_refuses_the_printed_set_and_the_observer_takes_it(ros):
    compensator = ros[0]['feedforward_compensator']
    # The inverse of the model at rest is the rest voltage.
    assert compensator.step([('displacement_setpoint', REST)],
                            'feedforward_voltage') == pytest.approx(INITIAL_VOLTAGE, rel=1e-12)
    printed = PAPER_PRINTED_HYSTERESIS.to_dict()
    result = compensator.set_parameters_atomically(**printed)
    assert not result.successful and 'not monotone' in result.reason
    assert compensator.get_parameter('k_v') == K_V
    result = compensator.set_parameters_atomically(method='paper', **printed)
    assert result.successful
    # The observer starts from the inverse's last state: rest at the start
    # voltage, with the rest setpoint in the prediction's history (the node
    # predicts by default, horizon and order as below).
    specs = feedforward_compensator.FeedforwardCompensator.all_params()
    (horizon,) = [spec.default for spec in specs if spec.name == 'prediction_samples']
    (order,) = [spec.default for spec in specs if spec.name == 'prediction_order']
    expected = PaperFeedforward(PAPER_PRINTED_HYSTERESIS, prediction_samples=horizon,
                                prediction_order=order)
    expected.reset(v=INITIAL_VOLTAGE)
    expected.step(REST)
    setpoint = REST + 1e-6
    assert compensator.step([('displacement_setpoint', setpoint)], 'feedforward_voltage') == (
        pytest.approx(expected.step(setpoint), rel=1e-9))


def test_sigint_ends_the_nodes_cleanly(ros):
    processes = ros[1]
    codes = {name: process.stop(signal.SIGINT) for name, process in processes.items()}
    logs = {name: process.stderr() for name, process in processes.items()}
    assert codes == dict.fromkeys(processes, 0), logs
    assert not any('Traceback' in log for log in logs.values()), logs


@pytest.mark.parametrize('node, options, reason', [
    ('hybrid_controller', {'parameters': {'v_min': 200.0}}, 'need v_min < v_max'),
    ('feedforward_compensator', {'params_files': [CONFIG / 'paper_printed.yaml'],
                                 'parameters': {'method': 'inverse'}}, 'not monotone'),
    ('plant_simulator', {'parameters': {'initial_voltage': 160.0}}, 'initial_voltage'),
])
def test_bad_start_up_parameters_exit_with_one_error_line(start_process, node, options, reason):
    process = start_process(node, ros_environment(DOMAIN_ID), namespace='/startup', **options)
    code, log = process.wait(TIMEOUT), process.stderr()
    assert code == 1, log
    lines = [line for line in log.splitlines() if line.strip()]
    assert len(lines) == 1 and 'invalid parameters' in lines[0] and reason in lines[0], log


IDENTIFIED = '/**:\n  ros__parameters:\n    k_v: 2.9e-07\n    y0: 1.0e-08\n'
"""A params file as hvi-identify writes it: one ``/**`` key."""


@pytest.mark.parametrize('node, files, values', [
    ('hybrid_controller', ['hvi_sim.yaml'],
     {'k_v': 3.0e-07, 'mode': 'pi', 'time_mode': 'realtime', 'sample_rate_hz': 2000.0}),
    ('hybrid_controller', ['hvi_sim.yaml', 'identified'], {'k_v': 3.1e-07}),
    ('plant_simulator', ['hvi_sim.yaml', 'paper_printed.yaml', 'calibrated_plant.yaml'],
     {'k_v': 2.0e-07, 'steps': 5, 'time_mode': 'realtime'}),
    ('feedforward_compensator', ['hvi_sim.yaml', 'paper_printed.yaml'],
     {'beta': 100.0, 'method': 'paper'}),
    ('reference_generator', ['paper_printed.yaml'], {'amplitude_m': 1.0e-06}),
    # The platform's files are for its managed controller (rest_voltage,
    # fault_timeout_s): the unmanaged one starts on them only when told to.
    ('hybrid_controller', ['platform/common.yaml', 'platform/leg_a.yaml'],
     {'p': 0.5, 'sample_rate_hz': 200.0, 'k_v': 2.5e-07, 'allow_undeclared_parameters': True}),
    ('displacement_sensor', ['hvi_sim.yaml'], {'noise_rms_m': 0.0, 'follow_clock': False}),
])
def test_p_after_the_params_files_overrides_them(ros, tmp_path, node, files, values):
    """Every ``-p`` value, given after the files, is the value the running node has."""
    _, _, context, executor = ros
    (tmp_path / 'identified.yaml').write_text(IDENTIFIED)
    paths = [tmp_path / 'identified.yaml' if name == 'identified' else CONFIG / name
             for name in files]
    # A namespace of its own: a killed node's services stay known for a while.
    namespace = f'/{tmp_path.name}'
    process = NodeProcess(node, ros_environment(DOMAIN_ID), namespace=namespace,
                          params_files=paths, parameters=values)
    client = Client(context, executor, namespace, node, [])
    try:
        assert '--params-file' in process.command and process.command.index('-p') > max(
            index for index, arg in enumerate(process.command) if arg == '--params-file')
        for name, value in values.items():
            assert client.get_parameter(name) == value, (name, process.stderr()[-2000:])
        # Where no -p says otherwise, the files hold.
        if 'identified' in files:
            assert client.get_parameter('y0') == 1.0e-08
        if 'hvi_sim.yaml' in files and 'time_mode' not in values:
            assert client.get_parameter('time_mode') == 'lockstep'
    finally:
        executor.remove_node(client.node)
        client.node.destroy_node()
        process.close()
