"""
Tests of the node parameters: specs, descriptors, defaults and live changes.

The nodes are built in this process, in a ROS context of their own (this
module's domain, on this host only).
"""

import math

from hvi_ros.bags.identify_bag import INITIAL_STATE_KEY, params_yaml
from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.controller import MAX_MEASUREMENT_DELAY
from hvi_ros.core.feedforward import InverseFeedforward, PaperFeedforward
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_PRINTED_HYSTERESIS,
    paper_test_setpoint,
)
from hvi_ros.core.references import REFERENCE_KINDS
from hvi_ros.nodes import (
    displacement_sensor, feedforward_compensator, hybrid_controller, plant_simulator,
    reference_generator,
)
from hvi_ros.ros.parameters import initial_state_spec, ParameterError, ParamSpec
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id
import yaml

DOMAIN_ID = module_domain_id(__file__)

NODE_MODULES = (plant_simulator, displacement_sensor, reference_generator,
                feedforward_compensator, hybrid_controller)
PlantSimulator = plant_simulator.PlantSimulator
DisplacementSensor = displacement_sensor.DisplacementSensor
ReferenceGenerator = reference_generator.ReferenceGenerator
FeedforwardCompensator = feedforward_compensator.FeedforwardCompensator
HybridController = hybrid_controller.HybridController
NODE_CLASSES = {
    plant_simulator: plant_simulator.PlantSimulator,
    displacement_sensor: displacement_sensor.DisplacementSensor,
    reference_generator: reference_generator.ReferenceGenerator,
    feedforward_compensator: feedforward_compensator.FeedforwardCompensator,
    hybrid_controller: hybrid_controller.HybridController,
}
MODEL_NAMES = ('k_v', 'A', 'beta', 'gamma', 'n', 'y0')


@pytest.fixture
def make_node(make_node):
    """Build the node of a module, by the module's name (conftest's ``make_node``)."""
    return lambda module, **overrides: make_node(NODE_CLASSES[module], **overrides)


def _defaults(module):
    return {spec.name: spec.default for spec in NODE_CLASSES[module].all_params()}


def test_spec_types_follow_the_default():
    assert [ParamSpec(name, default, '[-]').kind for name, default in (
        ('a', 1.0), ('b', 1), ('c', True), ('d', 'x'), ('e', (1.0, 2.0)))] == [
        'double', 'integer', 'bool', 'string', 'double_array']


@pytest.mark.parametrize('value, expected', [(1, 1.0), (2.5, 2.5), (0, 0.0)])
def test_double_specs_accept_integers_as_doubles(value, expected):
    checked = ParamSpec('p', 0.3, '[-]', low=0.0).check(value)
    assert checked == expected and isinstance(checked, float)


@pytest.mark.parametrize('spec, value, words', [
    (ParamSpec('p', 0.3, '[-]', low=0.0), -1.0, 'p must be >= 0.0'),
    (ParamSpec('p', 0.3, '[-]', high=2.0), 3, 'p must be <= 2.0'),
    (ParamSpec('p', 0.3, '[-]'), True, 'must be a number'),
    (ParamSpec('p', 0.3, '[-]'), 'x', 'must be a number'),
    (ParamSpec('p', 0.3, '[-]'), math.nan, 'finite'),
    (ParamSpec('p', 0.3, '[-]'), math.inf, 'finite'),
    (ParamSpec('k', 1, '[-]', low=0, high=8), 9, 'k must be <= 8'),
    (ParamSpec('k', 1, '[-]'), 1.0, 'must be an integer'),
    (ParamSpec('m', 'a', '[-]', choices=('a', 'b')), 'c', 'one of a, b'),
    (ParamSpec('b', True, '[-]'), 1, 'true or false'),
    (ParamSpec('levels', (1.0,), '[m]'), [1.0, 'x'], 'levels[1] must be a number'),
])
def test_specs_refuse_bad_values_with_a_reason(spec, value, words):
    with pytest.raises(ValueError, match=words.replace('[', r'\[').replace(']', r'\]')):
        spec.check(value)


def test_infinite_doubles_where_allowed():
    assert ParamSpec('i_clamp_max', 1.0, '[V]', finite=False).check(math.inf) == math.inf


def test_descriptors_carry_unit_range_and_read_only():
    descriptor = ParamSpec('p', 0.3, 'Gain [-]', low=0.0, read_only=True).descriptor()
    assert descriptor.description == 'Gain [-]' and descriptor.read_only
    assert descriptor.dynamic_typing
    (bounds,) = descriptor.floating_point_range
    assert (bounds.from_value, bounds.to_value) == (0.0, math.inf)
    (steps,) = ParamSpec('d', 1, '[-]', low=0, high=8).descriptor().integer_range
    assert (steps.from_value, steps.to_value, steps.step) == (0, 8, 1)
    choice = ParamSpec('m', 'a', '[-]', choices=('a', 'b')).descriptor()
    assert choice.additional_constraints == 'one of: a, b'


@pytest.mark.parametrize('module', NODE_MODULES, ids=lambda module: NODE_CLASSES[module].name)
def test_every_parameter_is_described_with_a_unit(module):
    names = [spec.name for spec in NODE_CLASSES[module].all_params()]
    assert len(names) == len(set(names))
    for spec in NODE_CLASSES[module].all_params():
        assert '[' in spec.description and spec.description.rstrip().count(']'), spec.name
        assert spec.check(spec.default) == spec.default
    read_only = {spec.name for spec in NODE_CLASSES[module].all_params() if spec.read_only}
    assert {'time_mode'} <= read_only
    assert read_only & {'sample_rate_hz', 'initial_voltage', 'seed'} == (
        {'sample_rate_hz', 'initial_voltage', 'seed'} & set(names))


def test_defaults_are_the_core_presets():
    plant = PlantSimulator.configure(_defaults(plant_simulator))
    assert plant.params == CALIBRATED_PLANT
    sensor = DisplacementSensor.configure(_defaults(displacement_sensor))
    assert sensor.params == DEFAULT_SENSOR
    compensator = FeedforwardCompensator.configure(_defaults(feedforward_compensator))
    assert isinstance(compensator, InverseFeedforward)
    assert compensator.params == CALIBRATED_HYSTERESIS
    assert (compensator.v_min, compensator.v_max) == (CALIBRATED_PLANT.v_min,
                                                      CALIBRATED_PLANT.v_max)
    law = HybridController.configure(_defaults(hybrid_controller))
    assert law.mode == 'hybrid'
    assert law.pi.params == DEFAULT_PI


def test_default_reference_is_the_papers_test():
    reference = reference_generator.reference_from_values(_defaults(reference_generator))
    t = np.arange(2000) * 1e-4
    expected = paper_test_setpoint(t, CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0)
    np.testing.assert_allclose(reference(t), expected, rtol=1e-14, atol=0.0)


def test_the_node_offers_every_reference_kind():
    (spec,) = [spec for spec in ReferenceGenerator.all_params() if spec.name == 'kind']
    assert set(spec.choices) == set(REFERENCE_KINDS)


@pytest.mark.parametrize('kind', REFERENCE_KINDS)
def test_every_reference_kind_builds_from_the_defaults(kind):
    values = dict(_defaults(reference_generator), kind=kind)
    reference = reference_generator.reference_from_values(values)
    assert reference.kind == kind
    assert np.all(np.isfinite(reference(np.linspace(0.0, 1.0, 101))))


def test_measurement_delay_reaches_the_core_in_samples_up_to_its_limit():
    values = _defaults(hybrid_controller)
    period = 1.0 / values['sample_rate_hz']
    law = HybridController.configure(dict(values, measurement_delay_s=2.5 * period))
    assert law.measurement_delay == pytest.approx(2.5)
    HybridController.configure(dict(values, measurement_delay_s=MAX_MEASUREMENT_DELAY * period))
    with pytest.raises(ValueError, match='measurement_delay_s'):
        HybridController.configure(
            dict(values, measurement_delay_s=(MAX_MEASUREMENT_DELAY + 1) * period))


@pytest.mark.parametrize('time_mode, horizon', [('lockstep', 0.7), ('realtime', 2.5)])
def test_prediction_horizon_of_each_time_mode_reaches_the_compensator(time_mode, horizon):
    values = dict(_defaults(feedforward_compensator), time_mode=time_mode,
                  prediction_samples=0.7, prediction_horizon_s=2.5e-4, prediction_order=3)
    compensator = FeedforwardCompensator.configure(values)
    assert compensator.predictor.horizon == pytest.approx(horizon)
    assert compensator.predictor.order == 3
    with pytest.raises(ValueError, match='prediction_horizon_s'):
        FeedforwardCompensator.configure(
            dict(values, time_mode='realtime', prediction_horizon_s=1.0))


def test_printed_set_is_refused_by_the_inverse_only():
    values = dict(_defaults(feedforward_compensator), **PAPER_PRINTED_HYSTERESIS.to_dict())
    with pytest.raises(ValueError, match='not monotone'):
        FeedforwardCompensator.configure(values)
    paper = FeedforwardCompensator.configure(dict(values, method='paper'))
    assert isinstance(paper, PaperFeedforward)


def test_lockstep_refuses_a_best_effort_measurement():
    values = _defaults(hybrid_controller)
    with pytest.raises(ValueError, match='lockstep'):
        HybridController.configure(
            dict(values, measurement_qos='best_effort', time_mode='lockstep'))
    HybridController.configure(dict(values, measurement_qos='best_effort', time_mode='realtime'))


def test_integer_overrides_of_doubles_are_accepted(make_node):
    node = make_node(hybrid_controller, p=1, i=2000, v_max=120, loop_delay_s=0)
    law = node.core
    assert law.pi.params.p == 1.0 and law.pi.params.i == 2000.0
    assert law.pi.params.u_clamp_max == 120.0


@pytest.mark.parametrize('overrides, words', [
    ({'v_min': 10.0, 'v_max': 5.0}, 'v_min'),
    ({'initial_voltage': 200.0}, 'initial_voltage'),
    ({'p': -1.0}, 'out of range'),
    ({'mode': 'fast'}, 'mode must be one of'),
    ({'measurement_delay_s': -1e-4}, 'out of range'),
    ({'fault_window_s': 0.0}, 'fault_window_s must be > 0'),
    ({'fault_window_s': 0.6}, 'out of range'),
    ({'oscillation_band_v': 0.0}, 'oscillation_band_v must be > 0'),
    ({'chatter_step_v': 0.0}, 'chatter_step_v must be > 0'),
    ({'fault_fraction': 1.5}, 'out of range'),
    ({'on_fault': 'ignore'}, 'on_fault must be one of'),
])
def test_bad_start_up_values_raise_one_line_errors(make_node, overrides, words):
    with pytest.raises(ParameterError, match=words) as error:
        make_node(hybrid_controller, **overrides)
    assert '\n' not in str(error.value)
    assert error.value.logger_name == 'hybrid_controller'


def test_start_up_refuses_a_non_monotone_inverse(make_node):
    with pytest.raises(ParameterError, match='not monotone'):
        make_node(feedforward_compensator, **PAPER_PRINTED_HYSTERESIS.to_dict())


def test_live_change_is_checked_stored_and_applied(make_node):
    node = make_node(hybrid_controller)
    law = node.core
    (result,) = node.set_parameters([Parameter('p', value=1)])
    assert result.successful
    stored = node.get_parameter('p')
    assert stored.type_ == Parameter.Type.DOUBLE and stored.value == 1.0
    # The running law's state goes on under the new parameters.
    assert node.core.pi.params.p == 1.0 and node.core.voltage == law.voltage
    law = node.core

    (result,) = node.set_parameters([Parameter('v_min', value=200.0)])
    assert not result.successful and 'v_min' in result.reason
    assert node.get_parameter('v_min').value == CALIBRATED_PLANT.v_min
    assert law.pi.params.u_clamp_min == CALIBRATED_PLANT.v_min

    (result,) = node.set_parameters([Parameter('sample_rate_hz', value=1000.0)])
    assert not result.successful and 'read-only' in result.reason

    (result,) = node.set_parameters([Parameter('antiwindup_strategy', value='clamp')])
    assert not result.successful and 'antiwindup_strategy' in result.reason


def test_initial_voltage_binds_only_at_start(make_node):
    node = make_node(hybrid_controller)
    (result,) = node.set_parameters([Parameter('v_max', value=10.0)])
    assert result.successful
    assert node.core.pi.params.u_clamp_max == 10.0


def test_atomic_change_of_a_consistent_set(make_node):
    node = make_node(feedforward_compensator)
    printed = PAPER_PRINTED_HYSTERESIS.to_dict()
    result = node.set_parameters_atomically(
        [Parameter(name, value=value) for name, value in printed.items()])
    assert not result.successful and 'monotone' in result.reason
    assert node.get_parameter('k_v').value == CALIBRATED_HYSTERESIS.k_v
    result = node.set_parameters_atomically(
        [Parameter('method', value='paper')]
        + [Parameter(name, value=value) for name, value in printed.items()])
    assert result.successful
    compensator = node.core
    assert isinstance(compensator, PaperFeedforward)
    assert compensator.params == BoucWenParams.from_dict(printed)


def test_model_change_keeps_the_compensator_state(make_node):
    node = make_node(feedforward_compensator)
    before = node.core
    for y_d in np.linspace(5e-6, 20e-6, 50):
        before.step(y_d)
    state = before.state.copy()
    (result,) = node.set_parameters([Parameter('k_v', value=CALIBRATED_HYSTERESIS.k_v * 1.01)])
    assert result.successful
    after = node.core
    assert after is not before
    np.testing.assert_array_equal(after.state, state)


def test_initial_state_is_the_key_identification_writes(make_node):
    """The nodes that hold a Bouc-Wen model take z0, read-only, under the written key."""
    assert initial_state_spec('x').name == INITIAL_STATE_KEY
    text = params_yaml(CALIBRATED_HYSTERESIS, z0=-1e-6, v_start=0.0)
    written = yaml.safe_load(text)['/**']['ros__parameters']
    for module in (plant_simulator, feedforward_compensator):
        node = make_node(module, **written)
        assert node.get_parameter('z0').value == -1e-6
        descriptor = node.describe_parameter('z0')
        assert descriptor.read_only and '[m]' in descriptor.description
        (result,) = node.set_parameters([Parameter('z0', value=0.0)])
        assert not result.successful


def test_double_arrays_accept_integer_lists(make_node):
    node = make_node(reference_generator)
    (result,) = node.set_parameters([Parameter('multisine_frequencies_hz', value=[5, 50])])
    assert not result.successful and 'same length' in result.reason
    result = node.set_parameters_atomically([
        Parameter('kind', value='multisine'),
        Parameter('multisine_frequencies_hz', value=[5, 50]),
        Parameter('multisine_amplitudes_m', value=[1e-6, 2e-6])])
    assert result.successful
    stored = node.get_parameter('multisine_frequencies_hz')
    assert stored.type_ == Parameter.Type.DOUBLE_ARRAY
    assert list(stored.value) == [5.0, 50.0]
    assert node.core[0].params['frequencies_hz'] == (5.0, 50.0)


def test_descriptors_reach_the_node(make_node):
    node = make_node(displacement_sensor)
    (seed,) = node.describe_parameters(['seed'])
    assert seed.read_only and seed.type == ParameterType.PARAMETER_INTEGER
    (noise,) = node.describe_parameters(['noise_rms_m'])
    assert '[m]' in noise.description and noise.floating_point_range[0].from_value == 0.0


def test_lockstep_nodes_follow_sim_time(make_node):
    assert make_node(displacement_sensor, time_mode='lockstep').get_parameter(
        'use_sim_time').value
    assert not make_node(displacement_sensor).get_parameter('use_sim_time').value
    assert not make_node(plant_simulator, time_mode='lockstep',
                         wait_for_subscribers=False).get_parameter('use_sim_time').value
    assert not make_node(displacement_sensor, time_mode='lockstep',
                         follow_clock=False).get_parameter('use_sim_time').value


def test_every_node_runs_in_real_time_by_default(make_node):
    """On its own, a node serves a real stage; the simulation sets lockstep."""
    for module, node_class in NODE_CLASSES.items():
        # The compensator computes on each setpoint; the others on their sample clocks.
        expected = 'triggered' if node_class is FeedforwardCompensator else 'realtime'
        assert make_node(module).get_parameter('time_mode').value == expected


@pytest.mark.parametrize('time_mode, rate, frequency', [
    ('lockstep', 10000.0, 60.0), ('realtime', 1000.0, 6.0), ('triggered', 1000.0, 6.0)])
def test_the_rate_the_gain_and_the_test_follow_the_timing(make_node, time_mode, rate, frequency):
    controller = make_node(hybrid_controller, time_mode=time_mode)
    reference = make_node(reference_generator, time_mode=time_mode)
    assert controller.get_parameter('sample_rate_hz').value == rate
    assert reference.get_parameter('frequency_hz').value == pytest.approx(frequency, rel=1e-12)
    delay = controller.get_parameter('loop_delay_s').value
    i = controller.get_parameter('i').value
    assert controller.core.pi.params.i == i
    if time_mode == 'lockstep':
        assert (delay, i) == (0.7194e-4, DEFAULT_PI.i)
    else:  # the tuned loop's i times its loop time, 5000 1/s * 0.17194 ms
        assert delay == pytest.approx(0.75e-3 + 1.2e-3)
        assert i * (delay + 1.0 / rate) == pytest.approx(DEFAULT_PI.i * 1.7194e-4)


def test_what_is_given_wins_and_what_follows_it_follows(make_node):
    node = make_node(hybrid_controller, sample_rate_hz=500.0, loop_delay_s=0.004)
    assert node.get_parameter('i').value == pytest.approx(DEFAULT_PI.i * 1.7194e-4 / 0.006)
    node = make_node(hybrid_controller, i=100.0)
    assert node.get_parameter('i').value == 100.0
    assert make_node(reference_generator, sample_rate_hz=2000.0).get_parameter(
        'frequency_hz').value == pytest.approx(12.0)


def test_an_integral_gain_that_oscillates_at_the_delay_is_refused(make_node):
    refusal = r'i 5000 1/s oscillate at a loop delay of 1.95 ms.*delay rule is 291.4 1/s'
    with pytest.raises(ParameterError, match=refusal):
        make_node(hybrid_controller, i=5000.0)
    node = make_node(hybrid_controller)
    (result,) = node.set_parameters([Parameter('i', value=5000.0)])
    assert not result.successful and 'oscillate' in result.reason
    # Without a PI nothing oscillates; a proportional gain of 1 or more only warns, since
    # the plant's own roll-off, which the rule does not know, decides there.
    assert make_node(hybrid_controller, i=5000.0, mode='feedforward').core is not None
    node = make_node(hybrid_controller, p=1.2)
    level, message, items = node._health()
    assert level == b'\x01' and 'thin stability margins' in message
    assert items['gain margin'] < 1.0
