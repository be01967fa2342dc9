"""
The drive between real processes in real time: one publisher, the watchdog, nothing latched.

A plant simulator (the amplifier's stand-in) and an open-loop controller run as processes
in a namespace of this module's domain; a bench node in this process publishes the
setpoint, records the drive, the displacement and ``/diagnostics``, and plays the rival
publisher or the late subscriber. Every wait has a deadline; no wall-clock time is asserted.
"""

import signal

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.ros.graph_processes import NodeProcess, ros_environment
from hvi_ros.ros.lifecycle_client import LifecycleClient
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
RATE = 200.0
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
DRIVE = 100.0
RIVAL = 150.0
SHARED = {'time_mode': 'realtime', 'sample_rate_hz': RATE, 'diagnostics_period_s': 0.1}


class Bench(TopicRecorder):
    """The setpoint source and the observer of one test's plant and controller."""

    def __init__(self, namespace, **kwargs):
        super().__init__('bench', namespace=namespace, **kwargs)
        self.reports = {'plant_simulator': [], 'hybrid_controller': []}
        self.drive = self.record('drive_voltage')
        self.displacement = self.record('displacement')
        self._setpoint = self.create_publisher(Float64, 'displacement_setpoint',
                                               LOOP_PUBLISHER_QOS)
        self.create_timer(1.0 / RATE, lambda: self._setpoint.publish(
            Float64(data=K_V * DRIVE + Y0)))
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            node = status.name.rpartition('/')[2]
            if status.name == f'{self.get_namespace()}/{node}' and node in self.reports:
                self.reports[node].append(status)

    def latest(self, node):
        """Return the newest report of a node: (level, message, values), or None."""
        if not self.reports[node]:
            return None
        status = self.reports[node][-1]
        return status.level, status.message, {item.key: item.value for item in status.values}

    def applied(self):
        """Return the drive the plant applied at its newest report [V], or None."""
        report = self.latest('plant_simulator')
        return None if report is None else float(report[2]['applied drive [V]'])


@pytest.fixture(scope='module')
def executor(context):
    executor = SingleThreadedExecutor(context=context)
    yield executor
    executor.shutdown()


@pytest.fixture
def rig(context, executor, request):
    """Start the plant and the controller in a namespace named after the test."""
    namespace = '/' + request.node.name.replace('test_', '', 1)[:40]
    bench = Bench(namespace, context=context)
    executor.add_node(bench)
    processes = {}

    def start(node, **parameters):
        defaults = dict(SHARED, mode='open_loop') if node == 'hybrid_controller' else SHARED
        processes[node] = NodeProcess(node, ros_environment(DOMAIN_ID), namespace=namespace,
                                      parameters={**defaults, **parameters})
        return processes[node]

    def wait(condition, what):
        assert spin_until(executor, condition, TIMEOUT), (
            what, bench.latest('plant_simulator'), bench.latest('hybrid_controller'),
            {node: process.stderr()[-3000:] for node, process in processes.items()})

    yield bench, start, wait
    for process in processes.values():
        process.close()
    executor.remove_node(bench)
    bench.destroy_node()


def _at(value, target):
    return value is not None and value == pytest.approx(target, abs=1e-6)


def _driven(bench, start, wait, **controller):
    plant = start('plant_simulator')
    controller = start('hybrid_controller', **controller)
    wait(lambda: _at(bench.applied(), DRIVE), f'the plant applying {DRIVE} V')
    return plant, controller


def test_a_second_drive_publisher_is_an_error_and_drives_nothing(rig):
    """
    A rival publishes 150 V at 200 Hz, as ``ros2 topic pub`` does.

    The plant ignores every drive while there are two publishers and ramps to rest,
    never applying the rival's; both nodes report ERROR and log it once, and the controller
    latches its on_fault action (the feedforward, here its open-loop drive) until ~/reset.
    Once the rival is gone the plant follows the controller again.
    """
    bench, start, wait = rig
    plant, controller = _driven(bench, start, wait)
    before = len(bench.displacement)
    rival = bench.create_publisher(Float64, 'drive_voltage', 10)  # default QoS, as the CLI
    ticker = bench.create_timer(1.0 / RATE, lambda: rival.publish(Float64(data=RIVAL)))
    wait(lambda: _at(bench.applied(), INITIAL_VOLTAGE), 'the plant at rest')
    wait(lambda: bench.latest('plant_simulator')[0] == DiagnosticStatus.ERROR,
         'the plant reporting ERROR')
    level, message, values = bench.latest('plant_simulator')
    assert 'drive_voltage has 2 publishers' in message, message
    assert values['drive_voltage publishers'] == '2'
    assert int(values['drive_voltage ignored']) > 0
    wait(lambda: bench.latest('hybrid_controller')[0] == DiagnosticStatus.ERROR,
         'the controller reporting ERROR')
    assert 'has 2 publishers' in bench.latest('hybrid_controller')[1]
    # Not one rival drive reached the stack: the displacement stayed below half-way.
    applied = [float({item.key: item.value for item in status.values}['applied drive [V]'])
               for status in bench.reports['plant_simulator']]
    assert max(applied) == pytest.approx(DRIVE, abs=1e-6)
    midway = K_V * (DRIVE + RIVAL) / 2.0 + Y0
    assert bench.displacement[before - 1] < midway
    assert max(bench.displacement[before:]) < midway
    bench.destroy_timer(ticker)
    bench.destroy_publisher(rival)
    wait(lambda: _at(bench.applied(), DRIVE), 'the plant following the controller again')
    wait(lambda: bench.latest('plant_simulator')[0] != DiagnosticStatus.ERROR,
         'the plant no longer reporting ERROR')
    for process in (plant, controller):
        wait(lambda: 'has one publisher again' in process.stderr(), 'the end of the rivalry')
        errors = [line for line in process.stderr().splitlines() if 'has 2 publishers' in line]
        assert len(errors) == 1 and '[ERROR]' in errors[0], errors
    latched = [line for line in controller.stderr().splitlines() if
               'fault: another publisher on drive_voltage; drive latched on feedforward' in line]
    assert len(latched) == 1 and '[ERROR]' in latched[0], controller.stderr()[-2000:]
    level, message, _ = bench.latest('hybrid_controller')
    assert level == DiagnosticStatus.ERROR and 'until ~/reset' in message, message


def test_a_killed_controller_leaves_the_plant_ramped_to_rest(rig):
    """SIGKILL: no park by the controller; the plant's watchdog ramps the drive to rest."""
    bench, start, wait = rig
    plant, controller = _driven(bench, start, wait)
    # The wait for the first drive counts as one.
    timeouts = int(bench.latest('plant_simulator')[2]['drive timeouts'])
    controller.stop(signal.SIGKILL)
    wait(lambda: _at(bench.applied(), INITIAL_VOLTAGE), 'the plant at rest')
    level, message, values = bench.latest('plant_simulator')
    assert level == DiagnosticStatus.WARN and 'no drive for drive_timeout_s' in message
    assert int(values['drive timeouts']) == timeouts + 1
    assert 'no drive for drive_timeout_s: ramping to rest' in plant.stderr()
    # The ramp's end holds: no drive came since.
    assert bench.drive[-1] == pytest.approx(DRIVE, abs=1e-9)


def test_ctrl_c_of_a_controller_parks_the_drive_before_it_exits(rig):
    """SIGINT: the controller ramps to rest_voltage at max_slew_rate, then exits 0."""
    bench, start, wait = rig
    slew = 2000.0
    # Without a watchdog at the plant, only the controller's park brings the stack to rest.
    plant = start('plant_simulator', drive_timeout_s=0.0)
    controller = start('hybrid_controller', max_slew_rate=slew)
    wait(lambda: _at(bench.applied(), DRIVE), f'the plant applying {DRIVE} V')
    assert controller.stop(signal.SIGINT) == 0, controller.stderr()
    wait(lambda: _at(bench.drive[-1], INITIAL_VOLTAGE), 'the ramp to rest')
    wait(lambda: _at(bench.applied(), INITIAL_VOLTAGE), 'the plant at rest')
    drive = list(bench.drive)
    last_high = max(k for k, value in enumerate(drive) if value == pytest.approx(DRIVE))
    ramp = drive[last_high:]
    assert ramp[-1] == pytest.approx(INITIAL_VOLTAGE, abs=1e-9)
    steps = [b - a for a, b in zip(ramp, ramp[1:])]
    assert all(-slew / RATE - 1e-9 <= step <= 0.0 for step in steps), ramp
    assert len(steps) >= (DRIVE - INITIAL_VOLTAGE) / (slew / RATE)
    assert 'Traceback' not in controller.stderr()
    assert plant.returncode is None


def test_a_late_subscriber_receives_no_old_drive(rig, executor):
    """
    A parked supervised controller keeps its publisher; a late subscriber gets nothing.

    Neither a volatile one nor a transient-local one (a driver that asks for the
    history, or ``ros2 topic echo`` adapting to a latched publisher): real-time
    publishers are volatile, and the controller names the durability it refuses.
    """
    bench, start, wait = rig
    start('plant_simulator')
    controller = start('hybrid_controller', autostart=False)
    lifecycle = LifecycleClient(bench, f'{bench.get_namespace()}/hybrid_controller')
    for transition in ('configure', 'activate'):
        assert lifecycle.change_state(executor, transition, TIMEOUT), controller.stderr()
    wait(lambda: _at(bench.applied(), DRIVE), f'the plant applying {DRIVE} V')
    assert lifecycle.change_state(executor, 'deactivate', TIMEOUT), controller.stderr()
    wait(lambda: _at(bench.applied(), INITIAL_VOLTAGE), 'the plant at rest')
    late = {}
    for durability in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        received = late.setdefault(durability, [])
        bench.create_subscription(
            Float64, 'drive_voltage', lambda msg, received=received: received.append(msg.data),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=durability))
    spin_until(executor, lambda: False, scaled(1.0))
    assert late == {DurabilityPolicy.VOLATILE: [], DurabilityPolicy.TRANSIENT_LOCAL: []}
    wait(lambda: 'incompatible QoS (DURABILITY)' in controller.stderr(), 'the QoS warning')
