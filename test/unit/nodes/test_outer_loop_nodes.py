"""
In-process tests of the outer loop's nodes: the payload simulator and the isolation controller.

The nodes are built in this module's own ROS context; their publishers are
replaced by lists and their callbacks called directly, so every sample is
deterministic.
"""

from types import SimpleNamespace

from hvi_ros.core.isolation import transmissibility
from hvi_ros.core.references import schroeder_phases
from hvi_ros.nodes.isolation_controller import IsolationController
from hvi_ros.nodes.payload_simulator import PayloadSimulator
from hvi_ros.ros.parameters import ParameterError
import numpy as np
import pytest
from ros_test_env import module_domain_id
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
LEGS = ('/a', '/b')
RESTS = (10e-6, 12e-6)


def _capture(node):
    """Replace every output of the node by a list; return the lists, in output order."""
    published = [[] for _ in (*node._extra_publishers, node._publisher)]
    sinks = [SimpleNamespace(publish=lambda msg, values=values: values.append(msg.data))
             for values in published]
    node._extra_publishers, node._publisher = sinks[:-1], sinks[-1]
    return published


@pytest.mark.parametrize('node_class', [PayloadSimulator, IsolationController])
def test_every_parameter_is_described_with_a_unit_and_real_time_only(node_class):
    for spec in node_class.all_params():
        assert '[' in spec.description and ']' in spec.description, spec.name
        assert spec.check(spec.default) == spec.default
    (time_mode,) = [spec for spec in node_class.all_params() if spec.name == 'time_mode']
    assert time_mode.choices == ('realtime',) and time_mode.read_only


def _controller(make_node, **overrides):
    node = make_node(IsolationController, legs=list(LEGS), leg_rest_setpoints_m=list(RESTS),
                     sample_rate_hz=100.0, diagnostics_period_s=0.0, **overrides)
    return node, _capture(node)


def test_the_controller_holds_the_legs_at_rest_without_a_floor(make_node):
    node, published = _controller(make_node)
    node._on_sample(0, 0)
    assert [values[-1] for values in published] == list(RESTS)
    level, message, _ = node._health()
    assert 'legs held at rest' in message


def test_active_the_controller_cancels_the_floor_on_every_leg(make_node):
    node, published = _controller(make_node)
    for floor in (1e-6, 2e-6, -0.5e-6):
        node._on_message(0, Float64(data=floor))
        node._on_sample(0, 0)
        # No latency to predict across: each leg is commanded its rest less the floor.
        assert [values[-1] for values in published] == pytest.approx(
            [rest - floor for rest in RESTS], abs=1e-15)


def test_passive_the_controller_holds_the_legs_at_rest(make_node):
    node, published = _controller(make_node, mode='passive')
    node._on_message(0, Float64(data=1e-6))
    node._on_sample(0, 0)
    assert [values[-1] for values in published] == list(RESTS)


def test_the_controller_limits_its_command(make_node):
    node, published = _controller(make_node, max_command_m=1e-6)
    node._on_message(0, Float64(data=3e-6))
    node._on_sample(0, 0)
    assert [values[-1] for values in published] == pytest.approx(
        [rest - 1e-6 for rest in RESTS], abs=1e-15)


def test_the_controller_refuses_a_rest_per_leg_that_is_missing(make_node):
    with pytest.raises(ParameterError, match='one entry per leg'):
        make_node(IsolationController, legs=list(LEGS), leg_rest_setpoints_m=[1e-6])


def test_the_payload_waits_for_every_leg_then_sees_the_floor_through_its_mounts(make_node):
    node = make_node(PayloadSimulator, legs=list(LEGS), sample_rate_hz=100.0,
                     floor_amplitudes_m=[1e-6], floor_frequencies_hz=[2.0],
                     floor_noise_rms_m=0.0, payload_noise_rms_m=0.0, diagnostics_period_s=0.0)
    floor, payload = _capture(node)
    node._on_sample(0, 0)
    assert floor == [] and 'waiting for /a/displacement' in node._health()[1]
    for index, rest in enumerate(RESTS):
        node._on_message(index, Float64(data=rest))
    for index in range(1000):
        node._on_sample(index, 0)
    t = np.arange(1000) * 0.01
    (phase,) = schroeder_phases([1e-6])
    assert floor == pytest.approx(list(1e-6 * np.sin(2 * np.pi * 2.0 * t + phase)), abs=1e-15)
    settled = np.array(payload[500:])
    # The payload rests on the mean leg and moves by the floor times |T| at 2 Hz.
    assert np.mean(settled) == pytest.approx(np.mean(RESTS), abs=0.05e-6)
    assert np.ptp(settled) / 2 == pytest.approx(1e-6 * transmissibility(2.0, 2.0, 0.1), rel=0.03)


def test_the_mounts_move_on_through_missed_deadlines(make_node):
    payloads = []
    for stride in (1, 3):
        node = make_node(PayloadSimulator, legs=list(LEGS), sample_rate_hz=100.0,
                         floor_noise_rms_m=0.0, payload_noise_rms_m=0.0,
                         diagnostics_period_s=0.0)
        _, payload = _capture(node)
        for index, rest in enumerate(RESTS):
            node._on_message(index, Float64(data=rest))
        for index in range(0, 300, stride):
            node._on_sample(index, 0)
        payloads.append(payload)
    # Every third sample run: the same payload at those samples as when all run.
    assert payloads[1] == pytest.approx(payloads[0][::3], abs=1e-18)
