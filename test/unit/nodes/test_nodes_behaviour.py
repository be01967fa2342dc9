"""
Tests of each node on its own: inputs published, outputs recorded over DDS.

The node under test and a probe node (publishers and a recorder) run in
this process, in a ROS context of their own (this module's domain, on this
host only), on each executor a node process can choose. Expected values come from
the core step objects built as :func:`hvi_ros.core.closed_loop.build_loop`
builds them, or from analytic values.
"""

from dataclasses import replace
import math

from hvi_ros.core.bouc_wen import simulate_output
from hvi_ros.core.controller import HybridControlLaw
from hvi_ros.core.feedforward import InverseFeedforward
from hvi_ros.core.plant import PiezoPlant
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, paper_test_setpoint,
)
from hvi_ros.core.sensor import CapacitiveSensor
from hvi_ros.nodes.displacement_sensor import DisplacementSensor
from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.nodes.plant_simulator import PlantSimulator
from hvi_ros.nodes.reference_generator import ReferenceGenerator
from hvi_ros.ros.executors import EXECUTORS, make_executor
from hvi_ros.ros.parameters import INITIAL_VOLTAGE
from hvi_ros.ros.qos import LOOP_PUBLISHER_QOS, subscription_qos
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
REST = K_V * INITIAL_VOLTAGE + Y0


class Rig:
    """A node under test, a probe node and an executor spinning both."""

    def __init__(self, context, executor):
        self.context = context
        self.executor = make_executor(executor, context=context)
        self.probe = TopicRecorder('probe', context=context)
        self.executor.add_node(self.probe)
        self.nodes = []
        self._publishers = {}
        self.clock_ns = []

    def start(self, node_class, **overrides):
        # Lockstep unless a test says otherwise, as the simulation runs them.
        overrides = {'time_mode': 'lockstep', **overrides}
        node = node_class(context=self.context, parameter_overrides=[
            Parameter(name, value=value) for name, value in overrides.items()])
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start_heard(self, node_class, *topics, **overrides):
        """Start a real-time node once the probe has matched its outputs: none are latched."""
        node = self.start(node_class, autostart=False, **overrides)
        node.trigger_configure()
        assert spin_until(self.executor, lambda: all(
            self.probe.publisher_count(topic) for topic in topics), TIMEOUT), topics
        node.trigger_activate()
        return node

    def record_clock(self):
        self.probe.create_subscription(
            Clock, '/clock',
            lambda msg: self.clock_ns.append(msg.clock.sec * 10 ** 9 + msg.clock.nanosec),
            subscription_qos('lockstep'))

    def publish(self, topic, value):
        if topic not in self._publishers:
            kind = Clock if topic == '/clock' else Float64
            self._publishers[topic] = self.probe.create_publisher(kind, topic,
                                                                  LOOP_PUBLISHER_QOS)
        if topic == '/clock':
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(value, 10 ** 9)
        else:
            msg = Float64(data=float(value))
        self._publishers[topic].publish(msg)

    def feed(self, topic, values, outputs, chunk=50):
        """Publish values in chunks that the depth-100 history holds, one output each."""
        start = len(outputs)
        for first in range(0, len(values), chunk):
            for value in values[first:first + chunk]:
                self.publish(topic, value)
            self.wait(outputs, start + min(first + chunk, len(values)))
        return list(outputs)

    def wait(self, values, count):
        assert spin_until(self.executor, lambda: len(values) >= count, TIMEOUT), (
            f'got {len(values)} of {count} messages')
        return list(values)

    def settle(self, seconds=0.3):
        """Spin a little longer, for messages that must not come."""
        spin_until(self.executor, lambda: False, seconds)

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.probe.destroy_node()
        self.executor.shutdown()


@pytest.fixture(params=EXECUTORS)
def rig(context, request):
    rig = Rig(context, request.param)
    yield rig
    rig.close()


def _core_law(mode='hybrid', **pi_changes):
    """Return the control law as build_loop builds it, at rest at the start voltage."""
    law = HybridControlLaw(mode, K_V, DEFAULT_PI.replace(**pi_changes), CALIBRATED_PLANT.v_min,
                           CALIBRATED_PLANT.v_max, Y0)
    law.reset(voltage=INITIAL_VOLTAGE, setpoint=REST)
    return law


def test_plant_steps_once_per_drive_and_stops(rig):
    rig.record_clock()
    displacement = rig.probe.record('displacement')
    rig.start(PlantSimulator, steps=3, wait_for_subscribers=False)
    assert rig.wait(displacement, 1) == [pytest.approx(REST * (1.0 + CALIBRATED_PLANT.creep_gain),
                                                       rel=1e-12)]
    drives = [20.0, 30.0, 40.0, 50.0]
    for drive in drives:
        rig.publish('drive_voltage', drive)
    rig.wait(displacement, 3)
    rig.settle()
    plant = PiezoPlant(CALIBRATED_PLANT)
    plant.reset(INITIAL_VOLTAGE)
    # Sample k at k / 10 kHz, its output; none after the last sample, not
    # even the output of its drive, which would open a fourth sample.
    assert displacement == [plant.displacement] + [plant.step(drive) for drive in drives[:2]]
    assert rig.clock_ns == [0, 100_000, 200_000]


def test_sensor_settles_on_the_first_sample_then_measures_each(rig):
    measured = rig.probe.record('measured_displacement')
    rig.start(DisplacementSensor)
    true = np.linspace(4e-6, 6e-6, 20)
    for value in true:
        rig.publish('displacement', value)
    rig.wait(measured, true.size)
    sensor = CapacitiveSensor(DEFAULT_SENSOR)
    sensor.reset(true[0])
    assert measured == [sensor.step(value) for value in true]
    # 5 nm of noise and 1 nm steps: the readings follow the input closely.
    np.testing.assert_allclose(measured, true, rtol=0.0, atol=3e-8)


def test_reference_gives_one_setpoint_per_clock_at_its_time(rig):
    setpoints = rig.probe.record('displacement_setpoint')
    node = rig.start(ReferenceGenerator)
    steps = np.arange(0, 200, 7)
    for step in steps:
        rig.publish('/clock', int(step) * 100_000)
    rig.wait(setpoints, steps.size)
    np.testing.assert_allclose(setpoints, paper_test_setpoint(steps * 1e-4, K_V, Y0),
                               rtol=1e-14, atol=0.0)
    levels = [1e-6, 2e-6, 3e-6]
    result = node.set_parameters_atomically([
        Parameter('kind', value='steps'), Parameter('step_levels_m', value=levels),
        Parameter('step_duration_s', value=0.001)])
    assert result.successful
    for step in (0, 10, 25):
        rig.publish('/clock', step * 100_000)
    assert rig.wait(setpoints, steps.size + 3)[-3:] == [1e-6, 2e-6, 3e-6]


def test_inverse_feedforward_drives_the_model_onto_the_setpoint(rig):
    voltages = rig.probe.record('feedforward_voltage')
    rig.start(FeedforwardCompensator)
    y_d = paper_test_setpoint(np.arange(300) * 1e-4, K_V, Y0)
    rig.feed('displacement_setpoint', y_d, voltages)
    # By default the node predicts one sample ahead, with a polynomial of order 2.
    compensator = InverseFeedforward(CALIBRATED_HYSTERESIS, CALIBRATED_PLANT.v_min,
                                     CALIBRATED_PLANT.v_max, prediction_samples=1.0,
                                     prediction_order=2)
    compensator.reset(v=INITIAL_VOLTAGE)
    assert voltages == [compensator.step(value) for value in y_d]
    # Independent of the compensator: the model driven by its output gives
    # the next setpoint, to the prediction's accuracy (its remainder, about
    # A (omega dt)^3 = 0.6 nm here, above the integrators' 1e-6 of the span).
    model_output = simulate_output(voltages, CALIBRATED_HYSTERESIS, v0=INITIAL_VOLTAGE)
    np.testing.assert_allclose(model_output[2:-1], y_d[3:], rtol=0.0, atol=1e-9)


Z0 = -1.2e-6
"""An initial hysteretic state, as an identification writes it [m]."""


def test_plant_starts_from_the_initial_state_z0(rig):
    """z0 given: the plant rests at k_v v + y0 + z0 and steps as the core plant from there."""
    displacement = rig.probe.record('displacement')
    rig.start(PlantSimulator, steps=3, wait_for_subscribers=False, z0=Z0)
    assert rig.wait(displacement, 1) == [pytest.approx(
        (REST + Z0) * (1.0 + CALIBRATED_PLANT.creep_gain), rel=1e-12)]
    drives = [20.0, 30.0, 40.0]
    for drive in drives:
        rig.publish('drive_voltage', drive)
    rig.wait(displacement, 3)
    rig.settle()
    plant = PiezoPlant(CALIBRATED_PLANT)
    plant.reset(INITIAL_VOLTAGE, Z0)
    assert displacement == [plant.displacement] + [plant.step(drive) for drive in drives[:2]]


def test_inverse_feedforward_starts_from_the_initial_state_z0(rig):
    """The compensator's model starts at z0: its output is the core's, and inverts that model."""
    voltages = rig.probe.record('feedforward_voltage')
    rig.start(FeedforwardCompensator, z0=Z0, prediction_samples=0.0)
    y_d = paper_test_setpoint(np.arange(200) * 1e-4, K_V, Y0)
    rig.feed('displacement_setpoint', y_d, voltages)
    compensator = InverseFeedforward(CALIBRATED_HYSTERESIS, CALIBRATED_PLANT.v_min,
                                     CALIBRATED_PLANT.v_max, prediction_samples=0.0)
    compensator.reset(v=INITIAL_VOLTAGE, z=Z0)
    assert voltages == [compensator.step(value) for value in y_d]
    # Without prediction each voltage inverts its own setpoint, from z0.
    model_output = simulate_output(voltages, CALIBRATED_HYSTERESIS, z0=Z0, v0=INITIAL_VOLTAGE)
    np.testing.assert_allclose(model_output, y_d, rtol=0.0, atol=1e-6 * np.ptp(y_d))


def test_controller_matches_the_law_whatever_the_arrival_order(rig):
    drive = rig.probe.record('drive_voltage')
    rig.start(HybridController)
    rng = np.random.default_rng(3)
    y_d = REST + rng.uniform(0.0, 2e-6, 12)
    v_ff = rng.uniform(15.0, 30.0, 12)
    y_m = y_d + rng.normal(0.0, 5e-8, 12)
    # Sample by sample, in a different order each time, then in blocks.
    for k in range(6):
        order = [('displacement_setpoint', y_d), ('feedforward_voltage', v_ff),
                 ('measured_displacement', y_m)]
        for topic, values in order[k % 3:] + order[:k % 3]:
            rig.publish(topic, values[k])
    for topic, values in (('measured_displacement', y_m), ('displacement_setpoint', y_d),
                          ('feedforward_voltage', v_ff)):
        for value in values[6:]:
            rig.publish(topic, value)
    rig.wait(drive, 12)
    law = _core_law()
    assert drive == [law.step(*inputs) for inputs in zip(y_d, v_ff, y_m)]


def test_controller_waits_for_every_input_its_mode_needs(rig):
    drive = rig.probe.record('drive_voltage')
    node = rig.start(HybridController)
    rig.publish('displacement_setpoint', REST)
    rig.publish('feedforward_voltage', 20.0)
    rig.settle()
    assert drive == []
    rig.publish('measured_displacement', REST)
    assert rig.wait(drive, 1) == [20.0]
    assert node.set_parameters([Parameter('mode', value='open_loop')])[0].successful
    rig.publish('displacement_setpoint', K_V * 40.0 + Y0)
    assert rig.wait(drive, 2)[1] == pytest.approx(40.0, rel=1e-12)


def test_mode_switches_are_bumpless_and_keep_samples_aligned(rig):
    drive = rig.probe.record('drive_voltage')
    node = rig.start(HybridController)
    for _ in range(3):
        for topic, value in (('displacement_setpoint', REST), ('feedforward_voltage', 20.0),
                             ('measured_displacement', REST)):
            rig.publish(topic, value)
    rig.wait(drive, 3)
    assert node.set_parameters([Parameter('mode', value='feedforward')])[0].successful
    rig.publish('displacement_setpoint', REST)
    rig.publish('feedforward_voltage', 30.0)
    rig.wait(drive, 4)
    # The measurement of that sample comes late: it must not be paired with
    # the next sample, where it would add an error of 0.3 * 1e-6 / k_v volts.
    rig.publish('measured_displacement', REST - 1e-6)
    rig.settle()
    assert node.set_parameters([Parameter('mode', value='hybrid')])[0].successful
    for topic, value in (('displacement_setpoint', REST), ('feedforward_voltage', 30.0),
                         ('measured_displacement', REST)):
        rig.publish(topic, value)
    assert rig.wait(drive, 5) == [20.0, 20.0, 20.0, 30.0, 30.0]


def test_gain_change_is_bumpless_and_acts_on_the_next_error(rig):
    drive = rig.probe.record('drive_voltage')
    node = rig.start(HybridController, i=0.0)
    errors = (1e-7, 2e-7)
    for count, (p, error) in enumerate(zip((0.3, 0.6), errors), start=1):
        if count > 1:
            assert node.set_parameters([Parameter('p', value=p)])[0].successful
        for topic, value in (('displacement_setpoint', REST), ('feedforward_voltage', 20.0),
                             ('measured_displacement', REST - error)):
            rig.publish(topic, value)
        rig.wait(drive, count)
    # The integral absorbs (0.3 - 0.6) e1, so the same error would give the
    # same drive; the new gain acts on the change of the error.
    e1, e2 = (error / K_V for error in errors)
    assert drive == pytest.approx([20.0 + 0.3 * e1, 20.0 + 0.6 * e2 - 0.3 * e1], rel=1e-12)


def test_realtime_controller_falls_back_safely(rig, capfd):
    drive = rig.probe.record('drive_voltage')
    rig.start(HybridController, time_mode='realtime', sample_rate_hz=200.0, i=0.0,
              sensor_timeout_s=0.2)
    # No setpoint: the start voltage is held.
    assert set(rig.wait(drive, 5)) == {INITIAL_VOLTAGE}
    setpoint = K_V * 50.0 + Y0
    rig.publish('displacement_setpoint', setpoint)
    # Neither feedforward nor measurement: the linear voltage, no PI.
    assert spin_until(rig.executor, lambda: drive[-1] == pytest.approx(50.0, rel=1e-12),
                      TIMEOUT)
    # Fresh feedforward and measurement: feedforward plus p e.
    error = 1e-7
    rig.publish('feedforward_voltage', 60.0)
    rig.publish('measured_displacement', setpoint - error)
    assert spin_until(rig.executor, lambda: drive[-1] == pytest.approx(
        60.0 + DEFAULT_PI.p * error / K_V, rel=1e-12), TIMEOUT)
    # Both stale after the timeout: the linear voltage again.
    assert spin_until(rig.executor, lambda: drive[-1] == pytest.approx(50.0, rel=1e-12),
                      TIMEOUT)
    rig.settle()
    assert drive[-1] == pytest.approx(50.0, rel=1e-12)
    # Each change of condition is logged once, not once per sample: the
    # start, the setpoint, fresh inputs (the two may arrive one tick apart)
    # and both stale again.
    lines = [line for line in capfd.readouterr().err.splitlines()
             if '[hybrid_controller]' in line]
    assert 4 <= len(lines) <= 6, lines
    assert sum('no setpoint' in line for line in lines) == 1
    assert 'measurement stale' in lines[-1] and 'feedforward stale' in lines[-1]


def test_realtime_controller_freezes_the_integral_on_a_stale_sensor(rig):
    drive = rig.probe.record('drive_voltage')
    node = rig.start(HybridController, time_mode='realtime', sample_rate_hz=200.0,
                     i=200.0, sensor_timeout_s=0.5, loop_delay_s=1e-4)
    # The feedforward equals the linear voltage, so that the drive does not
    # depend on whether it is fresh.
    setpoint, error = K_V * 50.0 + Y0, 1e-8
    feed = node.create_timer(0.02, lambda: (rig.publish('displacement_setpoint', setpoint),
                                            rig.publish('feedforward_voltage', 50.0)))
    assert spin_until(rig.executor, lambda: drive and drive[-1] == pytest.approx(50.0),
                      TIMEOUT)
    # While the measurement is fresh the integral grows; once stale it holds.
    measure = node.create_timer(0.02, lambda: rig.publish('measured_displacement',
                                                          setpoint - error))
    assert spin_until(rig.executor, lambda: drive[-1] > 50.0 + 0.05, TIMEOUT)
    node.destroy_timer(measure)
    grown = len(drive)
    # However slowly the samples come on a busy machine, 40 in a row are the same.
    assert spin_until(rig.executor, lambda: len(drive) > grown + 40 and max(
        drive[-40:]) - min(drive[-40:]) < 1e-9, TIMEOUT), drive[grown - 5:]
    node.destroy_timer(feed)
    assert drive[-1] > 50.0 + 0.05


def test_realtime_plant_and_sensor_run_on_their_timers(rig):
    displacement = rig.probe.record('displacement')
    rig.start_heard(PlantSimulator, 'displacement', time_mode='realtime',
                    sample_rate_hz=200.0, steps=5)
    rig.wait(displacement, 5)
    rig.settle()
    plant = PiezoPlant(replace(CALIBRATED_PLANT, dt=1.0 / 200.0))
    plant.reset(INITIAL_VOLTAGE)
    assert displacement == [plant.step(INITIAL_VOLTAGE) for _ in range(5)]

    measured = rig.probe.record('measured_displacement')
    rig.start_heard(DisplacementSensor, 'measured_displacement', time_mode='realtime',
                    sample_rate_hz=200.0)
    rig.settle(0.1)
    assert measured == []
    rig.publish('displacement', 5e-6)
    rig.wait(measured, 5)
    sensor = CapacitiveSensor(replace(DEFAULT_SENSOR, dt=1.0 / 200.0))
    sensor.reset(5e-6)
    assert measured[:5] == [sensor.step(5e-6) for _ in range(5)]


def test_realtime_reference_starts_at_time_zero(rig):
    setpoints = rig.probe.record('displacement_setpoint')
    rig.start_heard(ReferenceGenerator, 'displacement_setpoint', time_mode='realtime',
                    sample_rate_hz=200.0)
    values = rig.wait(setpoints, 10)
    assert values[0] == pytest.approx(paper_test_setpoint(0.0, K_V, Y0), rel=1e-14)
    assert all(math.isfinite(value) for value in values)
