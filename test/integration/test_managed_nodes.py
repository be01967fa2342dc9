"""
Managed controller and compensator driven through their lifecycle services over DDS.

The graph is real processes in real time at 200 Hz: ``plant_simulator``,
``displacement_sensor``, and ``feedforward_compensator`` and
``hybrid_controller`` with ``autostart`` false. This process publishes a constant setpoint,
records the two voltages with the lifecycle state it saw them in, listens to
both nodes' ``~/transition_event`` and calls ``~/change_state``,
``~/get_state`` and ``~/reset`` as a supervisor would. One scenario runs
once per module (every phase in order) and the tests check its record:

1. unconfigured, then a configure refused for a bad ``rest_voltage`` and
   accepted once it is fixed: nothing published before activation;
2. activation from the held ``initial_voltage``: the first drive is that
   voltage exactly, then every step is within the slew limit;
3. deactivation: a ramp to ``rest_voltage`` at the slew limit, ending on it
   exactly, before the service answers; nothing after it;
4. activation again, from the held ``rest_voltage``; ``~/reset`` clears the
   integral without a jump;
5. a fault: the sensor process is stopped, the controller parks the drive
   at rest through error processing and ends unconfigured; the compensator
   rejects non-finite setpoints until it does the same.

No wall-clock time is asserted; waits are on conditions with deadlines.
"""

import math
import signal

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.ros.graph_processes import NodeProcess, ros_environment
from hvi_ros.ros.lifecycle_client import LifecycleClient
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
from lifecycle_msgs.msg import TransitionEvent
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
NAMESPACE = '/managed'
RATE = 200.0
SLEW = 500.0
STEP = SLEW / RATE
INITIAL, REST = 15.0, 30.0
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
SETPOINT = K_V * 50.0 + Y0
SHARED = {'time_mode': 'realtime', 'sample_rate_hz': RATE, 'diagnostics_period_s': 0.2}
MANAGED = {'initial_voltage': INITIAL, 'rest_voltage': REST, 'max_slew_rate': SLEW,
           'fault_timeout_s': 0.5, 'autostart': False}
NODES = {
    'plant_simulator': SHARED,
    'displacement_sensor': SHARED,
    'feedforward_compensator': {**SHARED, **MANAGED},
    'hybrid_controller': {**SHARED, **MANAGED, 'p': 0.3, 'i': 20.0},
}
CONTROLLER = f'{NAMESPACE}/hybrid_controller'
COMPENSATOR = f'{NAMESPACE}/feedforward_compensator'


class Supervisor(TopicRecorder):
    """Feeds the setpoint, records the voltages and the transitions, calls the services."""

    def __init__(self, **kwargs):
        super().__init__('supervisor', namespace=NAMESPACE, **kwargs)
        self.setpoint = SETPOINT
        self.ticks = 0
        self.phase = 'start'
        self.samples = {'drive_voltage': [], 'feedforward_voltage': []}
        self.transitions = {CONTROLLER: [], COMPENSATOR: []}
        for topic, samples in self.samples.items():
            self.create_subscription(Float64, topic, lambda msg, samples=samples: samples.append(
                (self.phase, msg.data)), subscription_qos('realtime'))
        for target, events in self.transitions.items():
            self.create_subscription(
                TransitionEvent, f'{target}/transition_event',
                lambda msg, events=events: events.append(
                    (msg.start_state.label, msg.goal_state.label)), 10)
        self.lifecycle = {target: LifecycleClient(self, target)
                          for target in (CONTROLLER, COMPENSATOR)}
        self._setpoint_publisher = self.create_publisher(Float64, 'displacement_setpoint',
                                                         LOOP_PUBLISHER_QOS)
        self._set_parameters = self.create_client(SetParameters,
                                                  f'{CONTROLLER}/set_parameters')
        self._reset = self.create_client(Trigger, f'{CONTROLLER}/reset')
        self.create_timer(1.0 / RATE, self._on_timer)

    def _on_timer(self):
        self.ticks += 1
        self._setpoint_publisher.publish(Float64(data=self.setpoint))

    def call(self, executor, client, request):
        assert spin_until(executor, client.service_is_ready, TIMEOUT), client.srv_name
        future = client.call_async(request)
        assert spin_until(executor, future.done, TIMEOUT), client.srv_name
        return future.result()

    def set_controller_parameter(self, executor, name, value):
        request = SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(executor, self._set_parameters, request).results[0]

    def reset(self, executor):
        return self.call(executor, self._reset, Trigger.Request())


def _voltages(record, topic, phase):
    return [value for seen, value in record['samples'][topic] if seen == phase]


@pytest.fixture(scope='module')
def record(context):
    env = ros_environment(DOMAIN_ID)
    supervisor = Supervisor(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(supervisor)
    processes = {name: NodeProcess(name, env, namespace=NAMESPACE, parameters=parameters)
                 for name, parameters in NODES.items()}
    result = {'answers': {}, 'states': {}}

    def wait_ticks(count):
        start = supervisor.ticks
        assert spin_until(executor, lambda: supervisor.ticks >= start + count, TIMEOUT)

    def change(target, transition):
        return supervisor.lifecycle[target].change_state(executor, transition, TIMEOUT)

    def state(target):
        return supervisor.lifecycle[target].get_state(executor, TIMEOUT)

    def wait_parked(topic):
        # The ramp's samples may still be in flight when the service answers.
        samples = supervisor.samples[topic]
        assert spin_until(executor, lambda: samples and samples[-1][1] == REST, TIMEOUT), (
            topic, samples[-5:], supervisor.transitions, result['answers'])

    def wait_out_the_fault(target, transitions, topic, after):
        # Error processing has run once the target has made that many transitions;
        # its state then is recorded under the name of the phase that follows.
        assert spin_until(executor, lambda: len(supervisor.transitions[target]) >= transitions,
                          TIMEOUT), supervisor.transitions
        result['states'][after] = state(target)
        wait_parked(topic)
        supervisor.phase = after
        wait_ticks(40)

    try:
        answers = result['answers']
        supervisor.phase = 'unconfigured'
        result['states']['start'] = (state(CONTROLLER), state(COMPENSATOR))
        answers['bad rest_voltage set'] = supervisor.set_controller_parameter(
            executor, 'rest_voltage', 200.0).successful
        answers['configure with bad rest_voltage'] = change(CONTROLLER, 'configure')
        result['states']['after refused configure'] = state(CONTROLLER)
        answers['rest_voltage fixed'] = supervisor.set_controller_parameter(
            executor, 'rest_voltage', REST).successful
        supervisor.phase = 'inactive'
        answers['configure'] = (change(COMPENSATOR, 'configure'), change(CONTROLLER, 'configure'))
        wait_ticks(40)
        supervisor.phase = 'active'
        answers['activate'] = (change(COMPENSATOR, 'activate'), change(CONTROLLER, 'activate'))
        wait_ticks(100)
        supervisor.phase = 'deactivating'
        answers['deactivate'] = change(CONTROLLER, 'deactivate')
        wait_parked('drive_voltage')
        supervisor.phase = 'inactive again'
        wait_ticks(40)
        supervisor.phase = 'active again'
        answers['activate again'] = change(CONTROLLER, 'activate')
        wait_ticks(60)
        supervisor.phase = 'reset'
        reset = supervisor.reset(executor)
        answers['reset'] = (reset.success, reset.message)
        wait_ticks(40)
        supervisor.phase = 'sensor lost'
        result['sensor exit'] = processes['displacement_sensor'].stop(signal.SIGTERM)
        wait_out_the_fault(CONTROLLER, 13, 'drive_voltage', 'after fault')
        supervisor.phase = 'nan setpoints'
        supervisor.setpoint = math.nan
        wait_out_the_fault(COMPENSATOR, 7, 'feedforward_voltage', 'compensator after fault')
    finally:
        result['codes'] = {name: process.stop(signal.SIGINT)
                           for name, process in processes.items()}
        result['logs'] = {name: process.stderr() for name, process in processes.items()}
        for process in processes.values():
            process.close()
        executor.remove_node(supervisor)
        supervisor.destroy_node()
    result['samples'] = supervisor.samples
    result['transitions'] = supervisor.transitions
    yield result


def test_unconfigured_and_refused_configure_publish_nothing(record):
    assert record['states']['start'] == ('unconfigured', 'unconfigured')
    # Unconfigured, a value is checked by its own spec only; configure checks them together.
    assert record['answers']['bad rest_voltage set']
    assert not record['answers']['configure with bad rest_voltage']
    assert record['states']['after refused configure'] == 'unconfigured'
    assert 'configure refused: rest_voltage 200.0 V is outside' in record['logs'][
        'hybrid_controller']
    assert record['answers']['rest_voltage fixed']
    assert record['answers']['configure'] == (True, True)
    for topic in ('drive_voltage', 'feedforward_voltage'):
        assert _voltages(record, topic, 'unconfigured') == []
        assert _voltages(record, topic, 'inactive') == []


def _assert_slew_limited(drive):
    steps = [abs(b - a) for a, b in zip(drive, drive[1:])]
    assert max(steps) <= STEP * (1.0 + 1e-9), steps


def test_activation_starts_from_the_held_initial_voltage(record):
    assert record['answers']['activate'] == (True, True)
    drive = _voltages(record, 'drive_voltage', 'active')
    assert len(drive) > 50
    assert drive[0] == pytest.approx(INITIAL, abs=1e-9)
    _assert_slew_limited(drive)
    # It then follows the setpoint, 50 V of the linear part away.
    assert drive[-1] > 45.0


def _ramp_tail(samples):
    """Return the tail of samples that steps down by exactly the slew limit, then lands."""
    start = len(samples) - 1
    while start > 0 and samples[start - 1] - samples[start] == pytest.approx(STEP, abs=1e-9):
        start -= 1
    return samples[start:]


def test_deactivation_ramps_to_rest_at_the_slew_limit_then_stops(record):
    assert record['answers']['deactivate']
    # Samples in flight when the phase changed arrive in the next phase: the
    # active and deactivating records together are one sequence.
    drive = (_voltages(record, 'drive_voltage', 'active')
             + _voltages(record, 'drive_voltage', 'deactivating'))
    assert drive[-1] == REST
    _assert_slew_limited(drive)
    ramp = _ramp_tail(drive[:-1]) + [REST]
    # From about 46 V the ramp takes 7 samples of at most 2.5 V.
    assert len(ramp) >= 6 and 0.0 < ramp[-2] - REST <= STEP
    assert _voltages(record, 'drive_voltage', 'inactive again') == []
    assert record['transitions'][CONTROLLER][:8] == [
        ('unconfigured', 'configuring'), ('configuring', 'unconfigured'),
        ('unconfigured', 'configuring'), ('configuring', 'inactive'),
        ('inactive', 'activating'), ('activating', 'active'),
        ('active', 'deactivating'), ('deactivating', 'inactive')]


def test_second_activation_starts_from_the_held_rest_voltage(record):
    assert record['answers']['activate again']
    drive = _voltages(record, 'drive_voltage', 'active again')
    assert drive[0] == pytest.approx(REST, abs=1e-9)
    _assert_slew_limited(drive)


def test_reset_clears_the_integral_without_a_jump(record):
    success, message = record['answers']['reset']
    assert success and message.startswith('clearing an integral of'), message
    before = _voltages(record, 'drive_voltage', 'active again')[-1]
    after = _voltages(record, 'drive_voltage', 'reset')
    _assert_slew_limited([before] + after)


_ACTIVE_UNTIL_A_FAULT = [
    ('inactive', 'activating'), ('activating', 'active'), ('active', 'deactivating'),
    ('deactivating', 'errorprocessing'), ('errorprocessing', 'unconfigured')]
"""The transitions from an activation to the end of the error processing of a fault."""


def _assert_parked(record, topic, fault, after):
    """Assert that the output ramped to rest in the fault's phase, then stopped."""
    output = _voltages(record, topic, fault)
    assert output[-1] == REST
    _assert_slew_limited(output)
    assert _voltages(record, topic, after) == []


def test_lost_sensor_parks_the_drive_through_error_processing(record):
    assert record['sensor exit'] == 0
    assert record['transitions'][CONTROLLER][8:] == _ACTIVE_UNTIL_A_FAULT
    assert record['states']['after fault'] == 'unconfigured'
    _assert_parked(record, 'drive_voltage', 'sensor lost', 'after fault')
    assert 'fault: no fresh measured_displacement for more than 0.5 s' in record['logs'][
        'hybrid_controller']


def test_rejected_setpoints_park_the_feedforward_through_error_processing(record):
    assert record['transitions'][COMPENSATOR] == [
        ('unconfigured', 'configuring'), ('configuring', 'inactive'), *_ACTIVE_UNTIL_A_FAULT]
    assert record['states']['compensator after fault'] == 'unconfigured'
    _assert_parked(record, 'feedforward_voltage', 'nan setpoints', 'after compensator fault')


def test_every_process_ends_cleanly(record):
    codes = {name: code for name, code in record['codes'].items() if name != 'displacement_sensor'}
    assert codes == dict.fromkeys(codes, 0), record['logs']
    for name, log in record['logs'].items():
        assert 'Traceback' not in log, f'{name}:\n{log}'


@pytest.mark.parametrize('state', ['unconfigured', 'active'])
def test_shutdown_ends_the_process(context, state):
    """A supervisor's shutdown finalizes the node, answers, and the process exits 0."""
    namespace = f'/shutdown_{state}'
    process = NodeProcess('hybrid_controller', ros_environment(DOMAIN_ID), namespace=namespace,
                          parameters={**SHARED, **MANAGED})
    probe = Node('shutdown_supervisor', namespace=namespace, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    try:
        client = LifecycleClient(probe, f'{namespace}/hybrid_controller')
        if state == 'active':
            assert client.change_state(executor, 'configure', TIMEOUT)
            assert client.change_state(executor, 'activate', TIMEOUT)
        assert client.change_state(executor, 'shutdown', TIMEOUT)
        assert process.wait(TIMEOUT) == 0, process.stderr()
        assert 'every node of the process is finalized: it ends' in process.stderr()
        assert 'Traceback' not in process.stderr()
    finally:
        process.close()
        probe.destroy_node()
