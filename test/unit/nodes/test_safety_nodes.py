"""
Input checks and health reports of the plant, sensor and feedforward nodes.

In process, no DDS traffic: each node is built in a ROS context of its own
and its input callbacks are called directly; its output publisher is
replaced by a list. Expected values come from the core step objects.
"""

from dataclasses import replace
import math
import time

from hvi_ros.core.plant import PiezoPlant
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.nodes.displacement_sensor import DisplacementSensor
from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.nodes.plant_simulator import PlantSimulator
from hvi_ros.nodes.reference_generator import ReferenceGenerator
from hvi_ros.ros.health import OK, WARN
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
import numpy as np
import pytest
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0


class Recorder:
    """Stands in for a node's output publisher."""

    def __init__(self):
        self.values = []

    def publish(self, msg):
        self.values.append(msg.data)


@pytest.fixture
def make(make_node):
    """Build a node with parameter overrides (conftest's ``make_node``)."""
    return make_node


def _report(node):
    status = node.health.report()
    return status, {item.key: item.value for item in status.values}


def _sample(node, value):
    """One message of the node's first input, then one deadline of its sample clock."""
    node._on_message(0, Float64(data=value))
    node._on_sample(0, time.monotonic_ns())


def test_plant_clamps_and_rejects_drive_voltages_and_keeps_stepping(make):
    """
    Lockstep plant: one output per drive voltage, whatever it is.

    A NaN drive is replaced by the last good one, a drive beyond v_max is
    clamped (the amplifier) and counted as saturated; the outputs equal the
    core plant's for the drives actually applied.
    """
    node = make(PlantSimulator, time_mode='lockstep', wait_for_subscribers=False)
    node._publisher = Recorder()
    node._clock_pub = type('Sink', (), {'publish': lambda self, msg: None})()
    drives = [20.0, math.nan, 500.0, -math.inf, 30.0]
    for drive in drives:
        node._on_message(0, Float64(data=drive))
    plant = PiezoPlant(CALIBRATED_PLANT)
    plant.reset(INITIAL_VOLTAGE)
    applied = [20.0, 20.0, CALIBRATED_PLANT.v_max, CALIBRATED_PLANT.v_max, 30.0]
    expected = [plant.step(v) for v in applied]
    assert node._publisher.values == expected
    status, values = _report(node)
    assert values['drive_voltage rejected'] == '2'
    assert values['drive_voltage out of range'] == '1'
    assert status.level == OK and status.hardware_id == 'hvi_ros'
    assert status.name == '/plant_simulator'


def test_realtime_plant_ramps_to_rest_once_the_drive_times_out(make):
    """
    The watchdog: past drive_timeout_s the applied drive ramps to initial_voltage.

    By rest_slew_rate / sample_rate_hz per sample, then holds it; a fresh drive is
    applied at once. The outputs equal the core plant's for those drives.
    """
    rate, timeout_s, slew = 200.0, 0.05, 1000.0
    node = make(PlantSimulator, time_mode='realtime', sample_rate_hz=rate,
                drive_timeout_s=timeout_s, rest_slew_rate=slew, diagnostics_period_s=0.0)
    node._publisher = Recorder()
    _sample(node, 100.0)
    late = time.monotonic_ns() + round(2 * timeout_s * 1e9)
    for k in range(1, 21):
        node._on_sample(k, late)
    status, values = _report(node)
    _sample(node, 60.0)
    step = slew / rate
    applied = [100.0] + [max(100.0 - step * k, INITIAL_VOLTAGE) for k in range(1, 21)] + [60.0]
    assert applied[17:21] == [15.0, 15.0, 15.0, 15.0]
    plant = PiezoPlant(replace(CALIBRATED_PLANT, dt=1.0 / rate))
    plant.reset(INITIAL_VOLTAGE)
    np.testing.assert_allclose(node._publisher.values, [plant.step(v) for v in applied],
                               rtol=1e-12, atol=0.0)
    assert status.level == WARN and 'no drive for drive_timeout_s' in status.message
    assert values['applied drive [V]'] == '15' and values['drive timeouts'] == '1'


@pytest.mark.parametrize('overrides, words', [
    ({'drive_timeout_s': 0.005, 'sample_rate_hz': 200.0}, 'shorter than two samples'),
    ({'rest_slew_rate': 0.0}, 'rest_slew_rate must be > 0'),
])
def test_plant_refuses_a_watchdog_that_cannot_work(overrides, words):
    values = {spec.name: spec.default for spec in PlantSimulator.params}
    with pytest.raises(ValueError, match=words):
        PlantSimulator.configure({**values, **overrides})


def test_plant_holds_the_last_good_disturbance(make):
    node = make(PlantSimulator, time_mode='lockstep', wait_for_subscribers=False)
    node._on_message(1, Float64(data=1e-6))
    node._on_message(1, Float64(data=math.nan))
    assert node.latest['disturbance'] == 1e-6
    status, values = _report(node)
    assert status.level == WARN and 'disturbance' in status.message
    assert values['disturbance rejected'] == '1'


def test_sensor_measures_the_last_good_displacement(make):
    """A NaN displacement is measured as the last good one: one output per input."""
    node = make(DisplacementSensor, noise_rms_m=0.0, resolution_m=0.0,
                bandwidth_hz=math.inf)
    node._publisher = Recorder()
    for y in (1e-5, math.nan, 2e-5, 1.0):
        _sample(node, y)
    high = node._node_parameters.values['range_max_m']
    assert node._publisher.values == [1e-5, 1e-5, 2e-5, high]
    _, values = _report(node)
    assert values['displacement rejected'] == '1'
    assert values['readings at the range limit'] == '1'


def test_feedforward_answers_every_setpoint_with_a_voltage_within_limits(make):
    """A NaN setpoint gives the last good one's voltage; a huge one gives v_max."""
    # Without prediction, which would extrapolate the jump from rest.
    node = make(FeedforwardCompensator, prediction_samples=0.0)
    node._publisher = Recorder()
    setpoint = K_V * 50.0 + Y0
    for y_d in (setpoint, math.nan, 1.0):
        _sample(node, y_d)
    first, held, high = node._publisher.values
    assert held == pytest.approx(first, abs=1e-9)
    assert high == CALIBRATED_PLANT.v_max
    _, values = _report(node)
    assert values['displacement_setpoint rejected'] == '1'
    assert values['displacement_setpoint out of range'] == '1'
    assert values['saturated samples'] == '1'


@pytest.mark.parametrize('node_class', [PlantSimulator, DisplacementSensor, ReferenceGenerator,
                                        FeedforwardCompensator, HybridController])
def test_diagnostics_are_published_on_the_absolute_topic_or_off(make, node_class):
    """Every node offers /diagnostics at its period; 0 publishes nothing."""
    node = make(node_class, wait_for_subscribers=False) if node_class is PlantSimulator \
        else make(node_class)
    topics = dict(node.get_publisher_names_and_types_by_node(node.get_name(), '/'))
    assert topics.get('/diagnostics') == ['diagnostic_msgs/msg/DiagnosticArray']
    status, values = _report(node)
    assert status.name == node.get_fully_qualified_name() and 'time_mode' in values
    quiet = make(node_class, diagnostics_period_s=0.0, **(
        {'wait_for_subscribers': False} if node_class is PlantSimulator else {}))
    assert quiet.health._publisher is None
