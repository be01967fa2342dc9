"""
Log lines and live timing of the controller and the compensator in real time, over DDS.

The two scenarios of docs/safety.md, each with real node processes at their default rates
and an input published at 100 Hz from this process (a timer, jitter included):

1. ``hybrid_controller`` on its own, fed ``measured_displacement``;
2. ``feedforward_compensator`` and ``hybrid_controller`` under a supervisor
   (``autostart`` false, brought up through their lifecycle services), fed the setpoint.

Every ``/rosout`` line the nodes log until the last input message is counted (the lines
that its end causes are not); the count is bounded by :data:`MAX_LINES` however long
the run. The diagnostics carry the input's rate and timeout
and the loop's achieved rate, jitter and latency; ``~/controller_state`` carries the law's
terms. No wall-clock time is asserted.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.nodes.hybrid_controller import CONTROLLER_STATE_FIELDS
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.lifecycle_client import bring_up, LifecycleClient
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.topic_capture import spin_until
import pytest
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64, Float64MultiArray

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
RATE_HZ = 100.0
RUN_TICKS = 500
"""Messages published per scenario: 5 s at 100 Hz."""
MAX_LINES = 8
"""Most /rosout lines of a scenario's nodes, as docs/safety.md states."""
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
SETPOINT = K_V * 50.0 + Y0
ROSOUT_QOS = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""As rcl publishes /rosout: reliable, transient local, keep last 1000."""


class Observer(Node):
    """Publishes one input at 100 Hz; keeps /rosout, /diagnostics and the controller state."""

    def __init__(self, namespace, topic, value, **kwargs):
        super().__init__('observer', namespace=namespace, **kwargs)
        self.lines, self.reports, self.states, self.feedforward = [], {}, [], []
        self.ticks = 0
        self.end_ns = None
        self._value = value
        self._publisher = self.create_publisher(Float64, topic, QoSProfile(depth=10))
        self.create_subscription(Log, '/rosout', self._on_log, ROSOUT_QOS)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.create_subscription(Float64MultiArray, 'hybrid_controller/controller_state',
                                 self.states.append, 100)
        self.create_subscription(Float64, 'feedforward_voltage',
                                 lambda msg: self.feedforward.append(msg.data),
                                 subscription_qos('realtime'))
        self._timer = None

    def start_publishing(self):
        """Publish the input every 10 ms from now, RUN_TICKS times."""
        self._timer = self.create_timer(1.0 / RATE_HZ, self._on_timer)

    def _on_timer(self):
        if self.ticks < RUN_TICKS:
            self._publisher.publish(Float64(data=self._value))
            self.ticks += 1
            # /rosout stamps are of the system clock, as this node's clock.
            self.end_ns = self.get_clock().now().nanoseconds

    def _on_log(self, msg):
        if msg.name.startswith(self.get_namespace().strip('/') + '.'):
            self.lines.append((msg.stamp.sec * 10 ** 9 + msg.stamp.nanosec,
                               f'{msg.name}: {msg.msg}'))

    def run_lines(self):
        """Return the lines logged until the last input message."""
        return [text for stamp, text in self.lines if stamp <= self.end_ns]

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(self.get_namespace() + '/'):
                self.reports.setdefault(status.name, []).append(
                    {'ticks': self.ticks, **{item.key: item.value for item in status.values}})

    def subscribed(self):
        """Return whether the input has its subscriber."""
        return self._publisher.get_subscription_count() >= 1


@pytest.fixture(scope='module')
def executor(context):
    yield SingleThreadedExecutor(context=context)


def _run(executor, observer, processes):
    executor.add_node(observer)
    try:
        assert spin_until(executor, observer.subscribed, TIMEOUT), [
            process.stderr() for process in processes]
        observer.start_publishing()
        assert spin_until(executor, lambda: observer.ticks >= RUN_TICKS, TIMEOUT)
        spin_until(executor, lambda: False, scaled(1.0))  # the last lines and reports
        for process in processes:
            assert process.returncode is None, process.stderr()
    finally:
        executor.remove_node(observer)
        observer.destroy_node()


def _active_report(observer, node, key):
    # The last one with ``key`` while the input was being published.
    reports = [report for report in observer.reports.get(node, [])
               if key in report and report['ticks'] < RUN_TICKS]
    assert reports, observer.reports.get(node)
    return reports[-1]


def test_a_standalone_controller_fed_the_measurement_at_100_hz_logs_a_few_lines(
        context, executor, start_process):
    observer = Observer('/standalone', 'measured_displacement', SETPOINT, context=context)
    controller = start_process('hybrid_controller', ros_environment(DOMAIN_ID),
                               namespace='/standalone',
                               parameters={'diagnostics_period_s': 0.5})
    _run(executor, observer, [controller])
    lines = observer.run_lines()
    assert 0 < len(lines) <= MAX_LINES, lines
    assert any('measured_displacement slower than the loop' in line for line in lines), lines
    report = _active_report(observer, '/standalone/hybrid_controller',
                            'measured_displacement rate [Hz]')
    # The measurement's rate is the publisher's, within what a loaded machine does to a
    # timer; its timeout follows it, within the floor and the cap.
    assert 10.0 < float(report['measured_displacement rate [Hz]']) <= 2 * RATE_HZ, report
    timeout_s = float(report['measured_displacement timeout [s]'])
    assert 0.01 <= timeout_s <= 0.1, report
    assert 'measurement stale' not in report['stale inputs'], report
    assert float(report['achieved rate [Hz]']) > 0.0
    for key in ('jitter [s]', 'longest interval [s]', 'latency mean [s]', 'latency max [s]'):
        assert 0.0 <= float(report[key]) < 1.0, (key, report)
    assert float(report['latency mean [s]']) <= float(report['latency max [s]'])


def test_a_supervised_compensator_and_controller_fed_a_100_hz_setpoint_log_a_few_lines(
        context, executor, start_process):
    namespace = '/supervised'
    observer = Observer(namespace, 'displacement_setpoint', SETPOINT, context=context)
    supervised = {'autostart': False, 'diagnostics_period_s': 0.5}
    processes = [start_process(node, ros_environment(DOMAIN_ID), namespace=namespace,
                               parameters=supervised)
                 for node in ('feedforward_compensator', 'hybrid_controller')]
    executor.add_node(observer)
    bring_up([LifecycleClient(observer, f'{namespace}/{node}')
              for node in ('feedforward_compensator', 'hybrid_controller')], executor, TIMEOUT)
    executor.remove_node(observer)
    _run(executor, observer, processes)
    lines = observer.run_lines()
    assert 0 < len(lines) <= MAX_LINES, lines
    report = _active_report(observer, f'{namespace}/hybrid_controller',
                            'feedforward_voltage rate [Hz]')
    assert 'feedforward stale' not in report['stale inputs'], report
    assert 10.0 < float(report['feedforward_voltage rate [Hz]']) <= 2 * RATE_HZ, report
    compensator = _active_report(observer, f'{namespace}/feedforward_compensator',
                                 'achieved rate [Hz]')
    # Triggered: about one feedforward per setpoint, each some time after its receipt.
    assert 0.0 < float(compensator['achieved rate [Hz]']) <= 2 * RATE_HZ, compensator
    assert 0.0 <= float(compensator['latency mean [s]']) < 1.0, compensator
    # The controller state: no sensor, so no error and no PI terms of it; the output is the
    # feedforward the compensator published (the linear voltage while none is fresh).
    assert observer.states
    linear = (SETPOINT - Y0) / K_V
    for msg in observer.states:
        assert msg.layout.dim[0].label == ','.join(CONTROLLER_STATE_FIELDS)
        state = dict(zip(CONTROLLER_STATE_FIELDS, msg.data))
        assert state['setpoint'] == SETPOINT
        assert math.isnan(state['measurement']) and math.isnan(state['error'])
        assert state['p_term'] == 0.0
        assert state['feedforward'] in observer.feedforward + [linear], state
        assert state['output'] == pytest.approx(min(max(
            state['feedforward'] + state['p_term'] + state['i_term'], CALIBRATED_PLANT.v_min),
            CALIBRATED_PLANT.v_max), abs=1e-12), state
