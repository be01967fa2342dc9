"""Node parameters made from core record fields, and the loop topics' help entries."""

from dataclasses import replace
import math

from hvi_ros.core.presets import CALIBRATED_PLANT
from hvi_ros.core.quantities import quantities
from hvi_ros.core.sensor import SensorParams
from hvi_ros.nodes.displacement_sensor import DisplacementSensor
from hvi_ros.nodes.plant_simulator import PlantSimulator
from hvi_ros.ros.parameters import quantity_specs
from hvi_ros.ros.usage import FLOAT64, loop_topic, LOOP_TOPICS
import pytest


def test_specs_take_the_record_default_text_range_and_read_only():
    record = SensorParams(noise_rms_m=2e-9)
    noise, bandwidth, seed = quantity_specs(record, ('noise_rms_m', 'bandwidth_hz', 'seed'),
                                            read_only=('seed',))
    assert (noise.default, noise.low, noise.finite, noise.read_only) == (2e-9, 0.0, True, False)
    assert noise.description == 'RMS of the white measurement noise [m]'
    assert noise.unit == 'm'
    # A ROS range is inclusive: the strict bound of the record is said in the text.
    assert bandwidth.description.endswith('[Hz], > 0') and not bandwidth.finite
    assert (seed.kind, seed.low, seed.read_only) == ('integer', 0, True)


def _bounded_specs():
    for node_class, record in ((DisplacementSensor, SensorParams()),
                               (PlantSimulator, CALIBRATED_PLANT)):
        names = {item.name for item in quantities(type(record))}
        for spec in node_class.all_params():
            if spec.name in names and spec.low is not None:
                yield pytest.param(record, spec, id=f'{node_class.name}.{spec.name}')


@pytest.mark.parametrize('record, spec', list(_bounded_specs()))
def test_below_its_range_the_node_and_the_record_both_refuse(record, spec):
    below = spec.low - 1 if spec.kind == 'integer' else math.nextafter(spec.low, -math.inf)
    with pytest.raises(ValueError, match=spec.name):
        spec.check(below)
    with pytest.raises(ValueError, match=spec.name):
        replace(record, **{spec.name: below})
    assert spec.check(spec.low) == spec.low


def test_a_loop_topic_is_described_once_and_noted_per_end():
    published = loop_topic('publishes', 'drive_voltage', 'always within [v_min, v_max]')
    subscribed = loop_topic('subscribes', 'drive_voltage')
    assert published.interface == subscribed.interface == FLOAT64
    assert subscribed.description == 'Drive voltage of the amplifier [V]'
    assert published.description == (
        'Drive voltage of the amplifier; always within [v_min, v_max] [V]')


def test_a_namespaced_loop_topic_takes_the_meaning_of_its_last_name():
    spec = loop_topic('subscribes', '<leg>/displacement', "each leg's")
    assert spec.name == '<leg>/displacement'
    assert spec.description.startswith(LOOP_TOPICS['displacement'][0])


def test_an_unknown_loop_topic_is_refused():
    with pytest.raises(KeyError):
        loop_topic('publishes', 'displacement_setpiont')
