"""
Safety of the hybrid controller node's output path, in process, no DDS traffic.

The node is built in a ROS context of its own and driven by calling its
message and timer callbacks directly, so every sample is deterministic. Its
publisher is replaced by a list. The limits checked are the node's own
parameter values at the time of each sample.
"""

import math
import time

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, DEFAULT_PI
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.ros.health import ERROR, OK, WARN
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import pytest
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
RATE = 1000.0
SETPOINT, FEEDFORWARD, MEASUREMENT = range(3)


class Recorder:
    """Stands in for the node's drive_voltage publisher."""

    def __init__(self):
        self.values = []

    def publish(self, msg):
        self.values.append(msg.data)


@pytest.fixture(scope='module')
def nodes(context):
    built = {}

    def build(time_mode, **overrides):
        key = (time_mode, tuple(sorted(overrides.items())))
        if key not in built:
            parameters = dict(time_mode=time_mode, sample_rate_hz=RATE,
                              diagnostics_period_s=0.0, **overrides)
            node = HybridController(context=context, parameter_overrides=[
                Parameter(name, value=value) for name, value in parameters.items()])
            node._publisher = Recorder()
            built[key] = node
        return built[key]

    yield build
    for node in built.values():
        node.destroy_node()


def _sample(node, lockstep, inputs, stale):
    for index, value in enumerate(inputs):
        if lockstep:
            node._on_message(index, Float64(data=value))
        else:
            node._on_message(index, Float64(data=value))
    if not lockstep:
        now_ns = time.monotonic_ns()
        node._on_sample(0, now_ns + (10 ** 9 if stale else 0))


SIGNAL = st.one_of(st.floats(-1e-4, 2e-4), st.sampled_from([math.nan, math.inf, -math.inf]))
VOLTAGE = st.one_of(st.floats(-100.0, 300.0), st.sampled_from([math.nan, math.inf, -math.inf]))
CHANGE = st.one_of(
    st.tuples(st.sampled_from(['v_min', 'v_max']), VOLTAGE),
    st.tuples(st.just('limits'), st.tuples(st.floats(-50.0, 100.0), st.floats(0.0, 200.0))),
    st.tuples(st.sampled_from(['p', 'i']), st.one_of(st.floats(-10.0, 1000.0), VOLTAGE)),
    st.tuples(st.just('mode'), st.sampled_from(['open_loop', 'feedforward', 'pi', 'hybrid'])),
    st.tuples(st.just('max_slew_rate'), st.sampled_from([0.0, 1e3, 1e4, 1e5, -1.0, math.inf])),
)
EVENT = st.one_of(
    st.tuples(st.just('sample'), st.tuples(SIGNAL, VOLTAGE, SIGNAL), st.booleans()),
    st.tuples(st.just('change'), CHANGE, st.just(False)),
)


@pytest.mark.parametrize('time_mode', ['lockstep', 'realtime'])
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(events=st.lists(EVENT, min_size=1, max_size=40))
def test_drive_stays_within_the_live_limits_and_slew(nodes, time_mode, events):
    """
    Whatever the inputs (NaN, inf) and live changes (limits, gains, mode, slew).

    Every published drive voltage is finite and within the node's current
    ``[v_min, v_max]``; it moves by at most ``max_slew_rate / rate`` per
    sample from the last one (clamped into the limits when they change);
    refused changes leave the values as they were.
    """
    node = nodes(time_mode)
    lockstep = time_mode == 'lockstep'
    published = node._publisher.values
    last = node.core.voltage
    for kind, payload, stale in events:
        if kind == 'change':
            name, value = payload
            before = dict(node._node_parameters.values)
            if name == 'limits':
                low, high = value
                parameters = [Parameter('v_min', value=low), Parameter('v_max', value=high)]
            else:
                parameters = [Parameter(name, value=value)]
            results = node.set_parameters_atomically(parameters)
            values = node._node_parameters.values
            if not results.successful:
                assert values == before
            else:
                last = min(max(last, values['v_min']), values['v_max'])
            continue
        count = len(published)
        _sample(node, lockstep, payload, stale)
        values = node._node_parameters.values
        for voltage in published[count:]:
            assert math.isfinite(voltage)
            assert values['v_min'] <= voltage <= values['v_max']
            step = values['max_slew_rate'] / RATE
            if step > 0.0:
                assert abs(voltage - last) <= step * (1 + 1e-9) + 1e-12
            last = voltage


def test_stale_sensor_freezes_the_integral_and_resumes_without_a_jump(nodes):
    """
    Real time: while the measurement is stale the drive is feedforward plus frozen integral.

    The integral right after the measurement resumes equals the integral before
    it went stale, and the first drive after resuming differs from the stale
    drive only by the proportional term of the new error.
    """
    node = nodes('realtime', i=500.0, mode='hybrid')
    setpoint, v_ff, error = K_V * 50.0 + Y0, 50.0, 2e-8
    for _ in range(20):
        _sample(node, False, (setpoint, v_ff, setpoint - error), stale=False)
    integral = node.core.pi.integral
    assert integral > 0.0
    drive = node._publisher.values
    for _ in range(20):
        _sample(node, False, (setpoint, v_ff, setpoint - error), stale=True)
    assert drive[-20:] == [pytest.approx(v_ff + integral, abs=1e-12)] * 20
    assert node.core.pi.integral == integral
    assert 'measurement stale' in '; '.join(node._conditions)  # reported as a stale measurement
    _sample(node, False, (setpoint, v_ff, setpoint - error), stale=False)
    # The resumed sample uses the integral of before (then integrates once).
    assert drive[-1] == pytest.approx(v_ff + integral + DEFAULT_PI.p * error / K_V, abs=1e-12)
    assert node.core.pi.integral == pytest.approx(integral + 500.0 * error / K_V / RATE,
                                                  rel=1e-9)
    assert node._conditions == ()


@pytest.mark.parametrize('time_mode', ['lockstep', 'realtime'])
def test_saturating_setpoint_does_not_wind_up_the_integral(nodes, time_mode):
    """
    A setpoint far outside the stroke saturates the drive at v_max, not beyond.

    The integral stays within ``[v_min, v_max]`` (anti-windup), so the drive
    leaves the limit on the first sample after the setpoint comes back. The loop-fault
    rules are off, so that the PI itself runs at the limit throughout.
    """
    node = nodes(time_mode, i=700.0, mode='pi', loop_delay_s=1e-4, fault_fraction=0.0)
    lockstep = time_mode == 'lockstep'
    v_max = node._node_parameters.values['v_max']
    far = K_V * 10 * v_max + Y0
    for _ in range(200):
        _sample(node, lockstep, (far, 0.0, K_V * v_max + Y0 - 1e-6), stale=False)
    assert node._publisher.values[-1] == v_max
    assert node.core.pi.integral <= v_max
    back = K_V * 60.0 + Y0
    for _ in range(3):
        _sample(node, lockstep, (back, 0.0, K_V * v_max + Y0 - 1e-6), stale=False)
    assert node._publisher.values[-1] < v_max


def test_rejected_lockstep_samples_keep_the_queues_aligned(nodes):
    """
    A NaN on any input still counts as that sample's message.

    One drive per sample comes out, the NaN setpoint and feedforward are
    replaced by the last good ones, a NaN measurement freezes the integral
    for that sample, and the counts reach the health report.
    """
    node = nodes('lockstep', i=100.0, mode='hybrid')
    setpoint, v_ff = K_V * 50.0 + Y0, 50.0
    drive = node._publisher.values
    count = len(drive)
    _sample(node, True, (setpoint, v_ff, setpoint), stale=False)
    integral = node.core.pi.integral
    _sample(node, True, (math.nan, v_ff, setpoint), stale=False)
    _sample(node, True, (setpoint, math.inf, setpoint), stale=False)
    _sample(node, True, (setpoint, v_ff, math.nan), stale=False)
    assert len(drive) == count + 4
    # Zero error on every accepted sample: the drive is v_ff plus the integral.
    assert drive[-4:] == [pytest.approx(v_ff + integral, abs=1e-12)] * 4
    assert node.core.pi.integral == integral
    values = {item.key: item.value for item in node.health.report().values}
    for name in ('displacement_setpoint', 'feedforward_voltage', 'measured_displacement'):
        assert int(values[f'{name} rejected']) >= 1


def _level(node):
    status = node.health.report()
    return status.level, status.message


def test_a_drive_at_its_limit_for_longer_than_error_after_s_is_an_error(nodes):
    """Lockstep, counted in samples: 50 saturated samples at 1 kHz are 50 ms."""
    node = nodes('lockstep', mode='open_loop', error_after_s=0.05)
    v_max = node._node_parameters.values['v_max']
    far, inside = K_V * 2 * v_max + Y0, K_V * 60.0 + Y0
    for _ in range(50):
        _sample(node, True, (far, 0.0, 0.0), stale=False)
    assert _level(node)[0] != ERROR
    _sample(node, True, (far, 0.0, 0.0), stale=False)
    level, message = _level(node)
    assert level == ERROR and 'drive at a voltage limit for 0.051 s' in message
    _sample(node, True, (inside, 0.0, 0.0), stale=False)
    assert _level(node)[0] == OK


def test_a_measurement_stale_for_longer_than_error_after_s_is_an_error(nodes):
    """Real time: WARN while it is stale, ERROR once it has been stale for error_after_s."""
    node = nodes('realtime', mode='hybrid', error_after_s=0.5)
    setpoint = K_V * 50.0 + Y0
    for index, value in enumerate((setpoint, 50.0, setpoint)):
        node._on_message(index, Float64(data=value))
    start = node._received_ns[SETPOINT]
    node._on_sample(0, start + 20_000_000)  # 20 ms: beyond sensor_timeout_s
    node._on_sample(0, start + 400_000_000)
    level, message = _level(node)
    assert level == WARN and 'measurement stale' in message
    node._on_sample(0, start + 600_000_000)
    level, message = _level(node)
    assert level == ERROR and 'inputs stale for 0.58 s' in message
    for index, value in enumerate((setpoint, 50.0, setpoint)):
        node._on_message(index, Float64(data=value))
    node._on_sample(0, node._received_ns[SETPOINT])
    assert _level(node)[0] == OK
