"""docs/nodes.md: the generated node reference, against its generator and against running nodes."""

from pathlib import Path
import re

from hvi_ros.ros.node_reference import format_reference
from hvi_ros.ros.registry import LOOP_NODES, PLATFORM_NODES, stage_class
from hvi_ros.ros.topic_capture import spin_until
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
REFERENCE = Path(__file__).resolve().parents[3] / 'docs' / 'nodes.md'
TYPES = {'double': ParameterType.PARAMETER_DOUBLE, 'integer': ParameterType.PARAMETER_INTEGER,
         'bool': ParameterType.PARAMETER_BOOL, 'string': ParameterType.PARAMETER_STRING,
         'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY,
         'string_array': ParameterType.PARAMETER_STRING_ARRAY}
RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
               'best effort': ReliabilityPolicy.BEST_EFFORT}
DURABILITY = {'transient local': DurabilityPolicy.TRANSIENT_LOCAL,
              'volatile': DurabilityPolicy.VOLATILE}
# Read-only switches that bring optional topics: the reference lists both ends of each.
OPTIONAL_TOPICS = {'reference_generator': {'publish_preview': True},
                   'feedforward_compensator': {'preview': True}}


def test_the_reference_is_the_generated_one():
    assert REFERENCE.read_text() == format_reference(), (
        'regenerate it: python -m hvi_ros.ros.node_reference > docs/nodes.md')


def _section(name):
    """Return the table rows of one node's section, as lists of cells."""
    text = REFERENCE.read_text()
    body = text.split(f'\n## {name}\n', 1)[1].split('\n## ', 1)[0]
    rows = [[cell.strip() for cell in re.split(r'(?<!\\)\|', line)[1:-1]]
            for line in body.splitlines() if line.startswith('| ')]
    return [row for row in rows if row[0] not in ('parameter', 'direction', '---')]


def _unquote(cell):
    return cell.strip('`')


def _default(cell, time_mode):
    """Return a default cell's value for ``time_mode``; a derived one shows one per timing."""
    shown = {label: value for value, label in re.findall(r'`([^`]*)` ([a-z ]+)', cell)}
    if not shown:
        return _unquote(cell)
    return shown['lockstep' if time_mode == 'lockstep' else 'real time']


def _number(text):
    return float(text)  # 'inf' and '-inf' included


@pytest.mark.parametrize('name', LOOP_NODES + PLATFORM_NODES)
def test_the_reference_describes_the_running_node(context, make_node, name):
    """Types, defaults, ranges, read-only flags and texts; topic types and QoS in real time."""
    overrides = {'diagnostics_period_s': 0.0}
    node = make_node(stage_class(name), **overrides)
    rows = _section(name)
    parameters = {_unquote(row[0]): row for row in rows if len(row) == 7}
    assert parameters, name
    descriptors = dict(zip(parameters, node.describe_parameters(list(parameters))))
    for parameter, (_, kind, default, _, accepted, read_only, text) in parameters.items():
        descriptor = descriptors[parameter]
        assert descriptor.type == TYPES[kind], parameter
        assert ' '.join(descriptor.description.split()) == text.replace('\\|', '|'), parameter
        assert descriptor.read_only == (read_only == 'yes'), parameter
        if parameter not in overrides:
            value = node.get_parameter(parameter).value
            shown = _default(default, node.get_parameter('time_mode').value)
            if kind == 'bool':
                assert value == (shown == 'true'), parameter
            elif kind == 'double':
                assert value == pytest.approx(float(shown), rel=1e-15), parameter
            elif kind == 'integer':
                assert value == int(shown), parameter
        ranges = descriptor.floating_point_range or descriptor.integer_range
        if accepted.startswith('['):
            low, high = (_number(part.strip()) for part in accepted[1:-1].split(','))
            if kind == 'integer':  # an IntegerRange has finite bounds: the int64 limits
                low, high = (max(low, -2 ** 63), min(high, 2 ** 63 - 1))
            assert (ranges[0].from_value, ranges[0].to_value) == pytest.approx(
                (low, high)), parameter
        elif accepted and kind == 'string':
            assert descriptor.additional_constraints == f'one of: {accepted}', parameter
    optional = make_node(stage_class(name), **overrides, **OPTIONAL_TOPICS.get(name, {}))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(optional)
    topics = [row for row in rows if len(row) == 5 and row[2] == 'std_msgs/msg/Float64']
    assert topics, name
    for direction, topic, kind, qos, _ in topics:
        topic = _unquote(topic)
        if '<' in topic:
            continue  # one per leg: checked by the platform's own tests
        resolved = node.resolve_topic_name(topic)
        info = (node.get_publishers_info_by_topic if direction == 'publishes'
                else node.get_subscriptions_info_by_topic)

        def ours():
            return [entry for entry in info(resolved) if entry.node_name == node.get_name()]

        assert spin_until(executor, lambda: bool(ours()), scaled(5.0)), (name, topic)
        for entry in ours():
            assert entry.topic_type == kind
            realtime = qos.split(';')[0].removeprefix('real time: ')
            reliability, durability, _ = (part.strip() for part in realtime.split(','))
            assert entry.qos_profile.reliability == RELIABILITY[reliability], (name, topic)
            assert entry.qos_profile.durability == DURABILITY[durability], (name, topic)
    executor.remove_node(node)
    executor.remove_node(optional)
