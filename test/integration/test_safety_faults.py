"""
Faults injected into a running real-time controller over DDS.

Each test starts ``hybrid_controller`` as a process in real time (its own
namespace, in this module's own ROS domain, on this host
only). A feeder node in this process stands in for the
setpoint, the feedforward and the sensor, at the controller's rate, and
records the drive voltage and ``/diagnostics``. Every wait has a deadline,
so a hang fails the test; no wall-clock time is asserted.
"""

import math
import signal

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI
from hvi_ros.ros.graph_processes import NodeProcess, ros_environment
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
RATE = 200.0
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
V_MIN, V_MAX = CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max
SETPOINT = K_V * 50.0 + Y0
INPUTS = ('displacement_setpoint', 'feedforward_voltage', 'measured_displacement')


class Feeder(TopicRecorder):
    """Publishes the controller's inputs on a timer and records its outputs."""

    def __init__(self, namespace, **kwargs):
        super().__init__('feeder', namespace=namespace, **kwargs)
        self.inputs = dict.fromkeys(INPUTS)
        self.flood = 1
        self.flood_values = []
        self.ticks = 0
        self.drive = self.record('drive_voltage')
        self.diagnostics = []
        self._publishers_by_topic = {topic: self.create_publisher(
            Float64, topic, LOOP_PUBLISHER_QOS) for topic in INPUTS}
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.create_timer(1.0 / RATE, self._on_timer)

    def _on_diagnostics(self, msg):
        self.diagnostics += [status for status in msg.status
                             if status.name == self.get_namespace() + '/hybrid_controller']

    def publish(self, topic, value):
        self._publishers_by_topic[topic].publish(Float64(data=float(value)))

    def _on_timer(self):
        self.ticks += 1
        for topic, value in self.inputs.items():
            if value is None:
                continue
            if topic == 'measured_displacement':
                for extra in self.flood_values[:self.flood - 1]:
                    self.publish(topic, extra)
            self.publish(topic, value)


@pytest.fixture(scope='module')
def ros(context):
    yield context, SingleThreadedExecutor(context=context)


@pytest.fixture
def rig(ros, request):
    """Start a real-time controller in a namespace named after the test."""
    context, executor = ros
    namespace = '/' + request.node.name.replace('test_', '', 1).split('[')[0][:40]
    feeder = Feeder(namespace, context=context)
    executor.add_node(feeder)
    processes = []

    def start(node='hybrid_controller', **parameters):
        defaults = {'time_mode': 'realtime', 'diagnostics_period_s': 0.2}
        if node == 'hybrid_controller':
            defaults.update(sample_rate_hz=RATE, sensor_timeout_s=0.1)
        process = NodeProcess(node, ros_environment(DOMAIN_ID), namespace=namespace,
                              parameters={**defaults, **parameters})
        processes.append(process)
        return process

    def wait(condition, what):
        assert spin_until(executor, condition, TIMEOUT), what() if callable(what) else what

    def settle(ticks):
        # Ticks of the feeder, not drive samples: a new subscription of the
        # drive first receives the transient-local backlog at once.
        count = feeder.ticks
        wait(lambda: feeder.ticks >= count + ticks and len(feeder.drive) > 0,
             f'{ticks} more feeder ticks')

    yield start, feeder, wait, settle, executor
    for process in processes:
        process.close()
    executor.remove_node(feeder)
    feeder.destroy_node()


def _values(status):
    return {item.key: item.value for item in status.values}


def _within_limits(drive, v_min=V_MIN, v_max=V_MAX):
    return all(math.isfinite(v) and v_min <= v <= v_max for v in drive)


def _latest_report(feeder, key=None):
    reports = [status for status in feeder.diagnostics
               if key is None or key in _values(status)]
    return reports[-1] if reports else None


def test_stale_sensor_holds_feedforward_plus_frozen_integral_and_resumes_smoothly(rig):
    """
    The measurement stops, then resumes.

    While it is stale the drive is constant (feedforward plus the frozen
    integral, no proportional term), within the limits, and /diagnostics
    reports WARN with the stale measurement. When it resumes the drive moves
    by no more than the proportional term of the error plus one integration
    step: the integral did not jump.
    """
    start, feeder, wait, settle, _ = rig
    i_gain, error = 20.0, 2e-8
    controller = start(i=i_gain)
    feeder.inputs.update(displacement_setpoint=SETPOINT, feedforward_voltage=50.0,
                         measured_displacement=SETPOINT - error)
    wait(lambda: len(feeder.drive) > 20 and feeder.drive[-1] > 50.0, 'closed loop running')
    reports = len(feeder.diagnostics)  # a report from before the stop may say stale too
    feeder.inputs['measured_displacement'] = None
    wait(lambda: (len(feeder.diagnostics) > reports
                  and 'measurement stale' in _latest_report(feeder).message),
         'stale measurement reported')
    report = _latest_report(feeder)
    assert report.level == DiagnosticStatus.WARN
    settle(10)
    held = feeder.drive[-10:]
    assert max(held) == min(held) and _within_limits(held)
    mark = len(feeder.drive)
    feeder.inputs['measured_displacement'] = SETPOINT - error
    wait(lambda: any(v != held[-1] for v in feeder.drive[mark:]), 'drive after resuming')
    first = next(v for v in feeder.drive[mark:] if v != held[-1])
    proportional = DEFAULT_PI.p * error / K_V
    step = i_gain * error / K_V / RATE
    assert first - held[-1] == pytest.approx(proportional, abs=2 * step + 1e-12)
    wait(lambda: _latest_report(feeder).level == DiagnosticStatus.OK, 'fresh again')
    assert controller.returncode is None
    assert controller.stop() == 0
    assert 'measurement stale' in controller.stderr()


def test_nan_bursts_are_rejected_and_reported_once_per_burst(rig):
    """
    Bursts of NaN on the measurement and the setpoint.

    The drive stays finite and within the limits; the controller logs one
    warning per burst and one line when good data resumes, and the counts
    of rejected samples appear in /diagnostics.
    """
    start, feeder, wait, settle, _ = rig
    controller = start(i=20.0)
    feeder.inputs.update(displacement_setpoint=SETPOINT, feedforward_voltage=50.0,
                         measured_displacement=SETPOINT)
    wait(lambda: len(feeder.drive) > 20, 'closed loop running')
    for topic in ('measured_displacement', 'displacement_setpoint'):
        feeder.inputs[topic] = math.nan
        settle(12)
        feeder.inputs[topic] = SETPOINT
        settle(12)
    wait(lambda: (_latest_report(feeder) is not None
                  and int(_values(_latest_report(feeder))
                          ['displacement_setpoint rejected']) >= 10),
         'rejections counted in /diagnostics')
    values = _values(_latest_report(feeder))
    assert int(values['measured_displacement rejected']) >= 10
    assert _within_limits(feeder.drive)
    assert controller.stop() == 0
    log = controller.stderr()
    for topic in ('measured_displacement', 'displacement_setpoint'):
        assert sum(f'{topic}: rejecting' in line for line in log.splitlines()) == 1, log
        assert sum(f'{topic}: good data again' in line for line in log.splitlines()) == 1, log


def test_setpoint_beyond_the_stroke_saturates_without_wind_up(rig):
    """
    A setpoint ten times the stroke, then back.

    The drive sits at v_max, never beyond; the integral does not wind up, so
    the drive leaves v_max within a few samples of the setpoint returning. The loop-fault
    rules are off, so that the PI itself runs at the limit throughout.
    """
    start, feeder, wait, settle, _ = rig
    start(i=80.0, mode='pi', fault_fraction=0.0)  # i within the delay rule's 86 1/s at 200 Hz
    stuck = K_V * V_MAX + Y0
    feeder.inputs.update(displacement_setpoint=10 * stuck, measured_displacement=stuck)
    wait(lambda: V_MAX in feeder.drive, 'drive saturates')
    settle(RATE)  # a second at the limit, 850 V of error: wind-up would be huge
    assert feeder.drive[-1] == V_MAX and _within_limits(feeder.drive)
    mark = len(feeder.drive)
    feeder.inputs['displacement_setpoint'] = SETPOINT
    wait(lambda: any(v < V_MAX for v in feeder.drive[mark:]), 'drive leaves the limit')
    assert next(k for k, v in enumerate(feeder.drive[mark:]) if v < V_MAX) < 10
    wait(lambda: (_latest_report(feeder, 'saturated samples') is not None
                  and int(_values(_latest_report(feeder))['saturated samples']) >= RATE),
         'saturation counted in /diagnostics')


def test_saturation_is_a_fault_that_latches_the_feedforward_until_reset(rig):
    """
    With the loop-fault rules on, a setpoint beyond the stroke after tracking is a fault.

    It is an ERROR within 0.5 s of samples of its onset; the drive is latched on the
    linear feedforward (pure PI has no compensator), which follows the setpoint back while
    the PI would not; ``~/reset`` releases it and the PI acts on the error again.
    """
    start, feeder, wait, settle, executor = rig
    controller = start(i=80.0, mode='pi')  # within the delay rule's 86 1/s at 200 Hz
    stuck = K_V * V_MAX + Y0
    feeder.inputs.update(displacement_setpoint=SETPOINT, measured_displacement=SETPOINT)
    settle(RATE)  # a second of tracking: the rule counts a limit once the loop has closed
    feeder.inputs.update(displacement_setpoint=10 * stuck, measured_displacement=stuck)
    wait(lambda: _latest_report(feeder, 'loop fault') is not None, 'loop fault reported')
    report = _latest_report(feeder, 'loop fault')
    values = _values(report)
    assert report.level == DiagnosticStatus.ERROR
    assert values['loop fault'].startswith('drive at a voltage limit')
    assert 0.0 <= float(values['fault found after [s]']) <= 0.5
    assert 'drive on feedforward until ~/reset' in report.message
    feeder.inputs['displacement_setpoint'] = SETPOINT
    linear = (SETPOINT - Y0) / K_V
    wait(lambda: feeder.drive and feeder.drive[-1] == pytest.approx(linear),
         'drive on the linear voltage')
    settle(20)  # 100 V of error: a running PI would move the drive
    assert feeder.drive[-10:] == [pytest.approx(linear)] * 10
    client = feeder.create_client(Trigger, 'hybrid_controller/reset')
    assert spin_until(executor, client.service_is_ready, TIMEOUT)
    future = client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, TIMEOUT)
    assert future.result().success and 'released' in future.result().message
    mark = len(feeder.drive)
    wait(lambda: any(v < linear - 1.0 for v in feeder.drive[mark:]), 'the PI acting again')
    assert _within_limits(feeder.drive)
    assert controller.stop() == 0
    assert 'fault: drive at a voltage limit' in controller.stderr()


def test_flood_of_measurements_keeps_rate_and_latest_value(rig):
    """
    Ten measurements per controller period.

    The controller keeps publishing one drive per period (counted against
    the feeder's own ticks, not the clock), uses the latest measurement, and
    stays up.
    """
    start, feeder, wait, settle, _ = rig
    controller = start(i=0.0)
    error = 1e-7
    feeder.flood = 10
    feeder.flood_values = [SETPOINT + 5e-6 * k for k in range(9)]
    feeder.inputs.update(displacement_setpoint=SETPOINT, feedforward_voltage=50.0,
                         measured_displacement=SETPOINT - error)
    wait(lambda: len(feeder.drive) > 20, 'controller running')
    ticks, count = feeder.ticks, len(feeder.drive)
    settle(2 * RATE)
    produced, fed = len(feeder.drive) - count, feeder.ticks - ticks
    assert 0.5 * fed <= produced <= 2.0 * fed
    feeder.flood = 1
    settle(20)
    assert feeder.drive[-1] == pytest.approx(50.0 + DEFAULT_PI.p * error / K_V, abs=1e-9)
    assert controller.returncode is None
    wait(lambda: _latest_report(feeder, 'missed deadlines') is not None,
         'missed deadlines reported')


def test_killed_feedforward_falls_back_to_linear_and_is_used_again(rig):
    """
    The feedforward compensator is SIGKILLed mid-run and restarted.

    With no PI gains the drive is the feedforward voltage:
    the compensator's inverse while it runs, the linear ``(y_d - y0) / k_v``
    while it is gone, and the compensator's again once it is back.
    """
    start, feeder, wait, settle, _ = rig
    start(p=0.0, i=0.0)
    compensator = start('feedforward_compensator')
    feeder.inputs.update(displacement_setpoint=SETPOINT, measured_displacement=SETPOINT)
    linear = (SETPOINT - Y0) / K_V
    # Not the held start voltage nor the linear one: the compensator's.
    wait(lambda: feeder.drive and min(abs(feeder.drive[-1] - linear),
                                      abs(feeder.drive[-1] - INITIAL_VOLTAGE)) > 1e-3,
         'compensator output used')
    inverse = feeder.drive[-1]
    assert compensator.stop(signal.SIGKILL) != 0
    wait(lambda: feeder.drive[-1] == pytest.approx(linear, abs=1e-9), 'linear fallback')
    start('feedforward_compensator')
    wait(lambda: feeder.drive[-1] == pytest.approx(inverse, abs=1e-9),
         lambda: f'{inverse} {feeder.drive[-3:]}')
    assert _within_limits(feeder.drive)


def test_tightened_limits_apply_from_the_next_sample(rig, ros):
    """
    v_max is lowered from 150 V to 60 V while the drive sits at 100 V.

    Every drive sample is either of the old regime (100 V) or within the
    new limit, and once one sample obeys the new limit all later ones do.
    """
    start, feeder, wait, settle, executor = rig
    start(i=0.0, mode='feedforward')
    feeder.inputs.update(displacement_setpoint=SETPOINT, feedforward_voltage=100.0)
    wait(lambda: feeder.drive and feeder.drive[-1] == 100.0, 'drive at 100 V')
    client = feeder.create_client(SetParameters,
                                  feeder.get_namespace() + '/hybrid_controller/set_parameters')
    wait(client.service_is_ready, 'parameter service')
    mark = len(feeder.drive)
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter('v_max', value=60.0).to_parameter_msg()]))
    wait(future.done, 'parameter change')
    assert future.result().results[0].successful
    settle(10)
    after = feeder.drive[mark:]
    first = next(k for k, v in enumerate(after) if v <= 60.0)
    assert set(after[:first]) <= {100.0}
    assert after[first:] == [60.0] * (len(after) - first)
