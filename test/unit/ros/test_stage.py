"""
A stage written here from declarations alone gets lifecycle, help, a reference and three timings.

The nodes are built in this module's own ROS context; messages and deadlines are handed to
them directly, so every sample is deterministic.
"""

import math
import time
from types import SimpleNamespace

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.ros.node_reference import stage_reference
from hvi_ros.ros.parameters import loop_specs, ParamSpec
from hvi_ros.ros.stage import In, Out, Stage, stage_main
import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
SUCCESS = TransitionCallbackReturn.SUCCESS
K_V = CALIBRATED_HYSTERESIS.k_v


class Scaler:
    """The core of the test stage: a gain."""

    def __init__(self, gain):
        self.gain = gain

    def carry_state_from(self, old):
        """Take nothing over: the scaler has no state."""


class ScaledDisplacement(Stage):
    """A test stage: the displacement times a gain, as a stage author writes one."""

    name = 'scaled_displacement'
    params = (ParamSpec('gain', 2.0, 'Factor on the displacement [-]', low=0.0),
              ParamSpec('input_timeout_s', 0.01, 'Age beyond which the input is stale [s]',
                        low=0.0),
              *loop_specs())
    inputs = (In('displacement', 'the trigger of triggered timing', trigger=True,
                 stale_text='displacement stale: holding the output'),)
    outputs = (Out('scaled_displacement', 'gain times the displacement'),)
    timeout_param = 'input_timeout_s'

    @staticmethod
    def configure(values):
        if values['gain'] > 1e3:
            raise ValueError('gain must be at most 1e3')
        return Scaler(values['gain'])

    def update(self, scaler, x):
        if not x.received['displacement']:
            return None
        return scaler.gain * x['displacement']


def _recorded(node):
    values = []
    node._publisher = SimpleNamespace(publish=lambda msg: values.append(msg.data),
                                      is_activated=True)
    return values


def test_help_lists_the_declarations_and_the_lifecycle(capfd):
    assert stage_main(ScaledDisplacement)(['scaled_displacement', '--help']) == 0
    text = capfd.readouterr().out
    assert text.startswith('usage: ros2 run hvi_ros scaled_displacement [-h]')
    for line in ('  gain (double, -) = 2.0', '  autostart (bool, -) = true',
                 '  subscribes displacement (std_msgs/msg/Float64)',
                 '  publishes scaled_displacement (std_msgs/msg/Float64)',
                 '  serves ~/change_state (lifecycle_msgs/srv/ChangeState)',
                 '  publishes /diagnostics (diagnostic_msgs/msg/DiagnosticArray)'):
        assert f'\n{line}\n' in text, line


def test_the_reference_has_its_rows():
    text = '\n'.join(stage_reference(ScaledDisplacement))
    assert '\n## scaled_displacement\n' in text
    assert '| `gain` | double | `2.0` | - | [0.0, inf] |  | Factor on the displacement [-] |' in (
        text)
    assert '| subscribes | `displacement` | std_msgs/msg/Float64 | real time: reliable' in text


def test_a_supervised_stage_goes_through_its_lifecycle(make_node):
    node = make_node(ScaledDisplacement, autostart=False, gain=5e3)
    assert node.lifecycle_state == 'unconfigured'
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE  # gain refused
    assert node.set_parameters([Parameter('gain', value=3.0)])[0].successful
    assert node.trigger_configure() == SUCCESS and node.lifecycle_state == 'inactive'
    real = node._publisher
    assert not real.is_activated
    published = _recorded(node)
    node._on_message(0, Float64(data=1.0))
    node._on_sample(0, time.monotonic_ns())
    assert published == []  # inactive: inputs kept, nothing computed
    assert node.trigger_activate() == SUCCESS
    node._on_sample(1, time.monotonic_ns())
    assert published == [3.0] and real.is_activated
    node._publisher = real
    assert node.trigger_deactivate() == SUCCESS and not real.is_activated
    assert node.trigger_cleanup() == SUCCESS
    assert node.lifecycle_state == 'unconfigured' and node.core is None


@pytest.mark.parametrize('time_mode', ['lockstep', 'realtime', 'triggered'])
def test_each_timing_computes_as_documented(make_node, time_mode):
    node = make_node(ScaledDisplacement, time_mode=time_mode)
    published = _recorded(node)
    for value in (1.0, 2.0, 3.0):
        node._on_message(0, Float64(data=value))
    if time_mode == 'realtime':
        assert published == []  # clocked: a sample per deadline, on the latest input
        node._on_sample(0, time.monotonic_ns())
        assert published == [6.0]
        return
    assert published == [2.0, 4.0, 6.0]  # one sample per message
    node._on_sample(0, time.monotonic_ns())
    assert len(published) == 3, 'a fresh trigger runs the samples; the clock waits'
    if time_mode == 'triggered':
        node._on_sample(1, time.monotonic_ns() + 10 ** 9)  # the trigger stopped
        assert published == [2.0, 4.0, 6.0, 6.0]
        assert node._conditions == ('displacement stale: holding the output',)


def _controller_sample(node, setpoint, feedforward):
    node._on_message(0, Float64(data=setpoint))
    node._on_message(1, Float64(data=feedforward))


def test_triggered_controller_drives_once_per_measurement(make_node):
    node = make_node(HybridController, time_mode='triggered', sample_rate_hz=1000.0,
                     diagnostics_period_s=0.0)
    drive = _recorded(node)
    setpoint = K_V * 50.0
    _controller_sample(node, setpoint, 50.0)
    assert drive == []  # setpoint and feedforward do not trigger
    measurements = [setpoint + 1e-9 * k for k in range(25)]
    for y_m in measurements:
        node._on_message(2, Float64(data=y_m))
    assert len(drive) == len(measurements)
    assert all(math.isfinite(value) for value in drive)
    # The sensor stops: the clock takes over with the measurement stale (feedforward and the
    # frozen integral), as in clocked real time.
    integral = node.core.pi.integral
    node._on_sample(0, time.monotonic_ns() + 10 ** 9)
    assert len(drive) == len(measurements) + 1
    assert drive[-1] == pytest.approx(50.0 + integral, abs=1e-9)
    assert any(text.startswith('measurement stale') for text in node._conditions)
    assert node._health()[2]['stale measurement episodes'] == 1


def test_a_supervised_triggered_controller_parks_when_its_trigger_stops(make_node):
    node = make_node(HybridController, time_mode='triggered', sample_rate_hz=1000.0,
                     autostart=False, fault_timeout_s=0.001, diagnostics_period_s=0.0)
    node.trigger_configure()
    node.trigger_activate()
    setpoint = K_V * 50.0
    _controller_sample(node, setpoint, 50.0)
    node._on_message(2, Float64(data=setpoint))
    assert node.lifecycle_state == 'active'
    node._received_ns[2] -= 10 ** 9
    node._active_since_ns -= 10 ** 9
    node._on_sample(0, time.monotonic_ns())
    assert node.lifecycle_state == 'unconfigured'
    level, message, _ = node._health()
    assert 'after a fault: no fresh measured_displacement' in message
