"""String-array parameters: declared by ParamSpec, empty by default, given with -p."""

from hvi_ros.ros.parameters import NodeParameters, ParameterError, ParamSpec
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)

SPECS = (
    ParamSpec('topics', (), 'Topics, read-only [-]', read_only=True),
    ParamSpec('targets', (), 'Nodes, changeable [-]'),
    ParamSpec('names', ('a', 'b'), 'With a default [-]', read_only=True),
)


def _node(context, overrides=()):
    node = Node('string_arrays', context=context, parameter_overrides=list(overrides))
    return node, NodeParameters(node, SPECS, dict, lambda candidate, changed: None)


def test_empty_and_default_arrays_read_as_tuples(context):
    node, parameters = _node(context)
    try:
        assert parameters.values == {'topics': (), 'targets': (), 'names': ('a', 'b')}
        # The changeable one has a value that ros2 param get can show.
        assert node.get_parameter('targets').value == []
    finally:
        node.destroy_node()


def test_overrides_and_live_changes_are_checked(context):
    node, parameters = _node(context, [
        Parameter('topics', Parameter.Type.STRING_ARRAY, ['x', 'y'])])
    try:
        assert parameters.values['topics'] == ('x', 'y')
        result = node.set_parameters([Parameter('targets', Parameter.Type.STRING_ARRAY,
                                                ['/node'])])[0]
        assert result.successful and parameters.values['targets'] == ('/node',)
        refused = node.set_parameters([Parameter('targets', Parameter.Type.INTEGER, 3)])[0]
        assert not refused.successful and parameters.values['targets'] == ('/node',)
    finally:
        node.destroy_node()


def test_a_wrong_type_at_start_is_refused(context):
    with pytest.raises(ParameterError, match='topics'):
        _node(context, [Parameter('topics', Parameter.Type.STRING, 'x')])
