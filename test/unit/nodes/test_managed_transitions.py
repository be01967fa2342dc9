"""
In-process tests of the supervised (``autostart`` false) drive nodes and of ``~/reset``.

The nodes are built in this module's own ROS context and driven by calling
their transition methods and callbacks directly, so every sample is
deterministic (the transitions over DDS, between processes, are in
``test/integration/test_managed_nodes.py``).
"""

import math
import time
from types import SimpleNamespace

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.ros.health import ERROR, OK, WARN
import numpy as np
import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

DOMAIN_ID = module_domain_id(__file__)
K_V = CALIBRATED_HYSTERESIS.k_v
RATE = 1000.0
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
CONTROLLER_PARAMETERS = HybridController.all_params()
COMPENSATOR_PARAMETERS = FeedforwardCompensator.all_params()


class ManagedHybridController(HybridController):
    """The controller as a supervisor starts it: ``autostart`` false."""

    def __init__(self, parameter_overrides=(), **kwargs):
        super().__init__(parameter_overrides=[Parameter('autostart', value=False),
                                              *parameter_overrides], **kwargs)


class ManagedFeedforwardCompensator(FeedforwardCompensator):
    """The compensator as a supervisor starts it: ``autostart`` false."""

    def __init__(self, parameter_overrides=(), **kwargs):
        super().__init__(parameter_overrides=[Parameter('autostart', value=False),
                                              *parameter_overrides], **kwargs)


@pytest.mark.parametrize('specs, timing', [(CONTROLLER_PARAMETERS, 'realtime'),
                                           (COMPENSATOR_PARAMETERS, 'triggered')])
def test_drive_parameters_are_described_and_every_timing_offered(specs, timing):
    names = [spec.name for spec in specs]
    assert len(names) == len(set(names))
    assert {'rest_voltage', 'fault_timeout_s', 'max_slew_rate', 'sample_rate_hz',
            'autostart'} <= set(names)
    for spec in specs:
        assert '[' in spec.description and ']' in spec.description, spec.name
    (time_mode,) = [spec for spec in specs if spec.name == 'time_mode']
    assert time_mode.default == timing  # the compensator: one feedforward per setpoint
    assert time_mode.choices == ('lockstep', 'realtime', 'triggered')
    with pytest.raises(ValueError, match='one of lockstep'):
        time_mode.check('clocked')


@pytest.mark.parametrize('node_class', [ManagedHybridController, ManagedFeedforwardCompensator])
def test_configure_checks_the_parameters_and_a_fix_lets_it_pass(make_node, node_class):
    # Refused only by the check of the whole set, which runs at configure.
    node = make_node(node_class, rest_voltage=160.0)
    assert node.lifecycle_state == 'unconfigured'
    assert node.trigger_configure() == FAILURE
    assert node.lifecycle_state == 'unconfigured'
    assert node.set_parameters([Parameter('rest_voltage', value=40.0)])[0].successful
    assert node.trigger_configure() == SUCCESS
    assert node.lifecycle_state == 'inactive'
    # Configured, a change is checked with the whole set again.
    result = node.set_parameters([Parameter('rest_voltage', value=160.0)])[0]
    assert not result.successful and 'rest_voltage 160.0 V is outside' in result.reason


def test_unconfigured_changes_are_checked_against_their_own_spec(make_node):
    node = make_node(ManagedHybridController)
    result = node.set_parameters([Parameter('mode', value='bang_bang')])[0]
    assert not result.successful and 'mode must be one of' in result.reason
    assert node.set_parameters([Parameter('v_min', value=200.0)])[0].successful


def test_a_supervised_node_configures_in_every_timing(make_node):
    for time_mode in ('lockstep', 'realtime', 'triggered'):
        node = make_node(ManagedHybridController, time_mode=time_mode)
        assert node.trigger_configure() == SUCCESS
        assert node.trigger_activate() == SUCCESS and node.lifecycle_state == 'active'


def test_the_output_is_live_only_while_active(make_node):
    node = make_node(ManagedHybridController, sample_rate_hz=RATE)
    node.trigger_configure()
    assert not node._publisher.is_activated
    node.trigger_activate()
    assert node._publisher.is_activated and node.lifecycle_state == 'active'
    node.trigger_deactivate()
    assert not node._publisher.is_activated and node.core.voltage == 15.0
    assert node.trigger_shutdown() == SUCCESS and node.lifecycle_state == 'finalized'


def test_reset_is_refused_unless_active(make_node):
    node = make_node(ManagedHybridController)
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert not response.success and 'unconfigured' in response.message
    node.trigger_configure()
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert not response.success and 'inactive' in response.message


def test_diagnostics_name_the_lifecycle_state(make_node):
    node = make_node(ManagedFeedforwardCompensator)
    level, message, values = node._health()
    assert (message, values) == ('unconfigured', {'lifecycle state': 'unconfigured'})
    node.trigger_configure()
    level, message, values = node._health()
    assert values['lifecycle state'] == 'inactive' and message.startswith('inactive')


def _controller(make_node, **overrides):
    node = make_node(HybridController, time_mode='realtime', sample_rate_hz=RATE,
                     diagnostics_period_s=0.0, **overrides)
    node.drive = []
    node._publisher = SimpleNamespace(publish=lambda msg: node.drive.append(msg.data))
    return node


def _sample(node, y_d, v_ff, y_m):
    for index, value in enumerate((y_d, v_ff, y_m)):
        node._on_message(index, Float64(data=value))
    node._on_sample(0, time.monotonic_ns())


def test_reset_bleeds_the_integral_out_without_a_jump(make_node):
    tau = 0.02
    node = _controller(make_node, i=500.0, reset_time_constant_s=tau, loop_delay_s=1e-4)
    y_d, v_ff = K_V * 50.0, 50.0
    for _ in range(80):
        _sample(node, y_d, v_ff, y_d - K_V * 0.5)
    integral = node.core.pi.integral
    assert integral > 9.0
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert response.success and f'{integral:.6g} V' in response.message
    drive = node.drive
    start = len(drive)
    # No error from here: only the bleed moves the drive.
    for _ in range(200):
        _sample(node, y_d, v_ff, y_d)
    after = np.array(drive[start - 1:])
    k = np.arange(1, after.size)
    np.testing.assert_allclose(after[1:] - v_ff, integral * np.exp(-k / (RATE * tau)),
                               rtol=1e-9)
    assert np.max(np.abs(np.diff(after))) <= integral / (RATE * tau)


def test_reset_is_refused_without_an_integral(make_node):
    node = _controller(make_node, mode='feedforward')
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert not response.success and 'feedforward has no integral' in response.message


def test_a_lost_measurement_faults_the_active_controller_into_unconfigured(make_node):
    node = make_node(ManagedHybridController, sample_rate_hz=RATE, fault_timeout_s=0.001,
                     max_slew_rate=1e4, rest_voltage=20.0)
    node.trigger_configure()
    node.trigger_activate()
    for index, value in enumerate((K_V * 50.0, 50.0, K_V * 50.0)):
        node._on_message(index, Float64(data=value))
    node._on_sample(0, time.monotonic_ns())
    assert node.lifecycle_state == 'active'
    node._received_ns[2] -= 10 ** 9
    node._active_since_ns -= 10 ** 9
    node._on_sample(0, time.monotonic_ns())
    assert node.lifecycle_state == 'unconfigured' and not node._node_parameters.loaded
    level, message, _ = node._health()
    assert 'after a fault: no fresh measured_displacement' in message
    assert node.trigger_configure() == SUCCESS


def _setpoint(node, msg):
    node._on_message(0, msg)
    node._on_sample(0, time.monotonic_ns())


def test_compensator_parks_its_model_where_the_ramp_leaves_the_stack(make_node):
    node = make_node(ManagedFeedforwardCompensator, rest_voltage=15.0, max_slew_rate=1e6)
    node.trigger_configure()
    node.trigger_activate()
    _setpoint(node, Float64(data=K_V * 100.0))
    assert node.core.voltage > 100.0
    node.trigger_deactivate()
    v, z = node.core.model_voltage, node.core.z
    assert v == 15.0 and z > 0.0 and not math.isclose(z, 0.0)


def test_compensator_joins_a_setpoint_away_from_rest_at_the_slew_limit(make_node):
    rate, slew, held = 1000.0, 2e4, 15.0
    node = make_node(ManagedFeedforwardCompensator, initial_voltage=held, max_slew_rate=slew,
                     sample_rate_hz=rate)
    unlimited = make_node(ManagedFeedforwardCompensator, initial_voltage=held,
                          sample_rate_hz=rate)
    outputs = []
    for compensator in (node, unlimited):
        compensator.trigger_configure()
        compensator.trigger_activate()
    node._publisher = SimpleNamespace(publish=lambda msg: outputs.append(msg.data))
    unlimited._publisher = SimpleNamespace(publish=lambda msg: None)
    # The inverse of this setpoint is near 100 V: 85 V away, 4.25 steps of 20 V.
    setpoint = Float64(data=CALIBRATED_HYSTERESIS.y0 + K_V * 100.0)
    for _ in range(8):
        _setpoint(node, setpoint)
        _setpoint(unlimited, setpoint)
    steps = np.diff([held, *outputs])
    np.testing.assert_allclose(steps[:4], slew / rate)
    assert abs(steps[4]) < slew / rate
    # Once joined it is the inverse itself, the model where the ramp left the stack.
    target = unlimited.core.voltage
    assert outputs[-1] == pytest.approx(target, abs=0.5) and outputs[-1] > 99.0
    assert outputs[-1] == outputs[-2]


@pytest.mark.parametrize('transition', ['shutdown', 'deactivate'])
def test_a_clock_wake_up_queued_before_a_transition_computes_nothing(make_node, transition):
    """The executor may still hand over a sample clock's wake-up after the clock went."""
    node = make_node(ManagedHybridController, sample_rate_hz=RATE)
    node.trigger_configure()
    node.trigger_activate()
    node.drive = []
    getattr(node, f'trigger_{transition}')()
    node._publisher = SimpleNamespace(publish=lambda msg: node.drive.append(msg.data))
    node._on_sample(0, time.monotonic_ns())
    assert node.drive == []


def _limit_cycle(node, samples, y_d=K_V * 50.0, v_ff=50.0):
    # The error alternates between +10 V and -10 V: beyond the 5 V band, crossing it each sample.
    for k in range(samples):
        _sample(node, y_d, v_ff, y_d + K_V * (10.0 if k % 2 else -10.0))


@pytest.mark.parametrize('action', ['hold', 'feedforward', 'park'])
def test_a_limit_cycle_latches_the_action_until_reset(make_node, action):
    node = _controller(make_node, on_fault=action, rest_voltage=20.0)
    # Window 200 samples: half of them beyond the band at sample 99, with 99 >= 10 crossings.
    _limit_cycle(node, 300)
    drive = node.drive
    found = drive[99]
    assert drive[100:] == [{'hold': found, 'feedforward': 50.0, 'park': 20.0}[action]] * 200
    level, message, values = node._health()
    assert level == ERROR and message.startswith('fault: limit cycle')
    assert f'drive on {action} until ~/reset' in message
    assert (values['fault onset sample'], values['fault found at sample']) == (0, 99)
    assert values['fault found after [s]'] == pytest.approx(99 / RATE)
    # A fix while latched keeps the latch and its report.
    assert node.set_parameters([Parameter('i', value=100.0)])[0].successful
    _sample(node, K_V * 50.0, 50.0, K_V * 50.0)
    assert drive[-1] == drive[-2] and node._health()[2]['fault found at sample'] == 99
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert response.success and 'released' in response.message
    # The loop resumes from the held drive without a jump, with no error to act on.
    _sample(node, K_V * 50.0, 50.0, K_V * 50.0)
    assert drive[-1] == pytest.approx(drive[-2], abs=1e-9)
    level, message, values = node._health()
    assert level == OK and 'loop fault' not in values


def test_a_loop_fault_of_a_supervised_controller_parks_it_through_error_processing(make_node):
    node = make_node(ManagedHybridController, time_mode='realtime', sample_rate_hz=RATE,
                     rest_voltage=20.0)
    node.trigger_configure()
    node.trigger_activate()
    _limit_cycle(node, 120)
    assert node.lifecycle_state == 'unconfigured'
    level, message, _ = node._health()
    assert level == ERROR and 'after a fault: limit cycle' in message
    assert node.trigger_configure() == SUCCESS


def test_missed_deadlines_are_a_warn_then_an_error_naming_the_achieved_rate(make_node):
    node = _controller(make_node)
    grid = node._sampling.grid
    node._health()  # starts a window
    grid.samples, grid.missed = grid.samples + 97, grid.missed + 3  # 3 %: fine
    assert node._health()[0] == OK
    grid.samples, grid.missed = grid.samples + 90, grid.missed + 10
    level, message, _ = node._health()
    assert level == WARN and '10% of deadlines missed: 900 Hz of 1000 Hz' in message
    grid.samples, grid.missed = grid.samples + 10, grid.missed + 90
    level, message, values = node._health()
    assert level == ERROR and '90% of deadlines missed: 100 Hz of 1000 Hz' in message
    assert values['achieved rate [Hz]'] == pytest.approx(100.0)
    # Late but run (a timer whose phase slipped): a WARN, the rate is held.
    grid.samples, grid.late = grid.samples + 100, grid.late + 100
    level, message, values = node._health()
    assert level == WARN and '100% of samples late by more than half a period' in message
    assert 'missed' not in message and values['achieved rate [Hz]'] == pytest.approx(1000.0)
