"""
Staleness, its log lines and the controller state of hybrid_controller, in process.

The node is built in this module's ROS context and driven by calling its callbacks with
arrival times of a fake monotonic clock, so every sample is deterministic; its drive and
state publishers are replaced by lists. docs/safety.md defines the rules checked here.
"""

import math
from types import SimpleNamespace

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.nodes.hybrid_controller import CONTROLLER_STATE_FIELDS, HybridController
from hvi_ros.ros.health import WARN
import hvi_ros.ros.stage
import numpy as np
import pytest
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
SETPOINT, FEEDFORWARD, MEASUREMENT = range(3)
MS = 1_000_000
Y_D = K_V * 50.0 + Y0


class Clock:
    """The stage's monotonic clock, set by the test [ns]."""

    def __init__(self):
        self.now_ns = 10 ** 12

    def monotonic_ns(self):
        return self.now_ns


@pytest.fixture
def clock(monkeypatch):
    fake = Clock()
    monkeypatch.setattr(hvi_ros.ros.stage, 'time', SimpleNamespace(
        monotonic_ns=fake.monotonic_ns, monotonic=lambda: fake.now_ns / 1e9,
        sleep=lambda seconds: None))
    return fake


class Recorder:
    """Stands in for a publisher."""

    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(list(msg.data) if hasattr(msg.data, '__len__') else msg.data)


def _controller(make_node, **overrides):
    node = make_node(HybridController, diagnostics_period_s=0.0, **overrides)
    node._publisher, node._state_publisher = Recorder(), Recorder()
    return node


def _run_measurements(node, clock, intervals_ms, sample_ms=1.0, index=MEASUREMENT):
    """Publish an input after each interval [ms], sample between; return the conditions."""
    seen = []
    arrival = clock.now_ns
    for interval in intervals_ms:
        arrival += round(interval * MS)
        while clock.now_ns + sample_ms * MS < arrival:
            clock.now_ns += round(sample_ms * MS)
            node._on_sample(0, clock.now_ns)
            seen.append(node._conditions)
        clock.now_ns = arrival
        node._on_message(index, Float64(data=50.0 if index == FEEDFORWARD else Y_D))
    return seen


def _stale(seen):
    return [any('measurement stale' in text for text in conditions) for conditions in seen]


def test_a_jittery_100_hz_measurement_does_not_flap_where_a_fixed_timeout_would(
        make_node, clock):
    node = _controller(make_node, sample_rate_hz=1000.0, mode='pi')
    node._on_message(SETPOINT, Float64(data=Y_D))
    # 10 ms on average, every fourth gap 14 ms: beyond the 10 ms of sensor_timeout_s.
    intervals = [10.0, 10.0, 6.0, 14.0] * 50
    stale = _stale(_run_measurements(node, clock, intervals))
    # Stale until the first measurement, then fresh throughout.
    assert stale == sorted(stale, reverse=True) and stale[0] and not stale[-1]
    assert max(intervals) > 10.0  # a fixed timeout of sensor_timeout_s would have flapped
    # The timeout is 4 peak intervals, within sensor_timeout_s and sensor_timeout_max_s.
    assert node._timeout_ns(MEASUREMENT) == pytest.approx(min(4 * 14.0, 100.0) * MS, rel=0.05)
    items = node._health()[2]
    assert float(items['measured_displacement rate [Hz]']) == pytest.approx(100.0, rel=0.05)


def test_a_1_khz_feedforward_that_stalls_now_and_then_goes_stale_once(make_node, clock):
    node = _controller(make_node, sample_rate_hz=1000.0, mode='feedforward')
    node._on_message(SETPOINT, Float64(data=Y_D))
    # Every 200 ms a 12 ms stall: beyond sensor_timeout_s, and beyond 4 intervals.
    intervals = ([1.0] * 199 + [12.0]) * 5
    seen = _run_measurements(node, clock, intervals, sample_ms=0.5, index=FEEDFORWARD)
    stale = [any('feedforward stale' in text for text in conditions) for conditions in seen]
    episodes = sum(1 for before, after in zip([True] + stale, stale) if after and not before)
    # Stale at the start (before its first message), then once more, at the first stall:
    # the later ones are within the timeout that stall raised.
    assert stale[0] and episodes == 1, episodes
    assert node._timeout_ns(FEEDFORWARD) > 12.0 * MS


def test_a_measurement_that_slows_to_5_hz_goes_stale_and_stays_stale(make_node, clock):
    node = _controller(make_node, sample_rate_hz=1000.0, mode='pi')
    node._on_message(SETPOINT, Float64(data=Y_D))
    _run_measurements(node, clock, [10.0] * 50)
    assert not any('measurement stale' in text for text in node._conditions)
    episodes = node._episodes[MEASUREMENT]
    stale = _stale(_run_measurements(node, clock, [200.0] * 10))
    # Stale once the first slow gap passes the timeout, and never fresh again: each
    # arrival comes later than sensor_timeout_max_s after the one before.
    first = stale.index(True)
    assert all(stale[first:]) and first * 1e-3 <= 4 * 10e-3 + 1e-3
    assert node._episodes[MEASUREMENT] == episodes + 1
    # Fresh again at the first arrival within the cap of the one before.
    _run_measurements(node, clock, [10.0])
    node._on_sample(0, clock.now_ns)
    assert not any('measurement stale' in text for text in node._conditions)


def test_an_input_slower_than_the_loop_is_a_warning_logged_once(make_node, clock):
    node = _controller(make_node, sample_rate_hz=1000.0, mode='pi')
    node._on_message(SETPOINT, Float64(data=Y_D))
    warned = []
    node.get_logger().warning = warned.append
    seen = _run_measurements(node, clock, [5.0] * 100)
    slow = 'measured_displacement slower than the loop'
    assert any(slow in conditions for conditions in seen)
    assert sum(slow in line for line in warned) == 1, warned
    level, message, _ = node._health()
    assert level == WARN and slow in message


def test_the_controller_state_is_the_laws_terms_of_each_sample(make_node, clock):
    node = _controller(make_node, time_mode='triggered', sample_rate_hz=1000.0,
                       controller_state_decimation=1, i=200.0, p=0.3)
    values = node.values
    law = HybridController.configure(values)
    initial = values['initial_voltage']
    law.reset(voltage=initial, setpoint=K_V * initial + Y0)  # as the node's rest state
    feedforward = 48.0
    node._on_message(SETPOINT, Float64(data=Y_D))
    node._on_message(FEEDFORWARD, Float64(data=feedforward))
    expected = []
    for k in range(20):
        clock.now_ns += MS
        y_m = Y_D - 1e-7 * math.cos(0.3 * k)
        integral = law.pi.integral
        drive = law.step(Y_D, feedforward, y_m, True)
        error = (Y_D - y_m) / K_V
        expected.append([Y_D, y_m, error, 0.3 * error, integral, feedforward, drive])
        node._on_message(FEEDFORWARD, Float64(data=feedforward))
        node._on_message(MEASUREMENT, Float64(data=y_m))
    states = np.array(node._state_publisher.messages)
    assert states.shape == (20, len(CONTROLLER_STATE_FIELDS))
    np.testing.assert_allclose(states, np.array(expected), rtol=1e-12, atol=1e-15)
    # The output is the drive published, and the sum of the terms within the limits.
    np.testing.assert_array_equal(states[:, -1], node._publisher.messages)
    np.testing.assert_allclose(states[:, -1], np.clip(states[:, 3] + states[:, 4]
                                                      + states[:, 5], 0.0, 150.0), rtol=1e-12)
    assert node._state.layout.dim[0].label == ','.join(CONTROLLER_STATE_FIELDS)


def test_the_controller_state_is_decimated(make_node, clock):
    node = _controller(make_node, time_mode='triggered', sample_rate_hz=1000.0,
                       controller_state_decimation=4)
    node._on_message(SETPOINT, Float64(data=Y_D))
    node._on_message(FEEDFORWARD, Float64(data=50.0))
    for _ in range(12):
        clock.now_ns += MS
        node._on_message(MEASUREMENT, Float64(data=Y_D))
    assert len(node._publisher.messages) == 12
    assert [state[-1] for state in node._state_publisher.messages] == [
        node._publisher.messages[k] for k in (3, 7, 11)]
