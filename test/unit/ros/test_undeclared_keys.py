"""
Keys of a params file that the node they address does not declare.

rclpy ignores such a key without a word, so a misspelt one (``kv`` for
``k_v``) leaves the default in place. A key in a section under the node's
own name refuses the node; one in a wildcard section, which often serves
several nodes, is a warning. Which sections apply to a node is checked
against rclpy itself: the overrides that rcl hands to a node.
"""

from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.ros.config_file import (
    ALLOW_UNDECLARED, check_parameter_files, parameter_file_entries, parameter_files,
    section_matches, undeclared_keys,
)
from hvi_ros.ros.parameters import ParameterError
import pytest
import rclpy
from rclpy.node import Node
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)

SECTIONS = """\
/**:
  ros__parameters:
    p_wildcard: 1
/**/n1:
  ros__parameters:
    p_any_namespace: 1
n1:
  ros__parameters:
    p_bare: 1
/n1:
  ros__parameters:
    p_root: 1
/ns/n1:
  ros__parameters:
    p_ns: 1
/*/n1:
  ros__parameters:
    p_one_level: 1
/ns/*:
  ros__parameters:
    p_any_node_of_ns: 1
ns:
  n1:
    ros__parameters:
      p_nested_ns: 1
/ns/**:
  ros__parameters:
    p_below_ns: 1
    group:
      member: 2
/**/n2:
  ros__parameters:
    p_other_node: 1
"""


@pytest.fixture
def ros_args(monkeypatch):
    """Return a function that initialises a context with some ROS arguments."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    contexts, nodes = [], []

    def init(*arguments):
        args = ['program', '--ros-args', *arguments]
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=DOMAIN_ID, args=args)
        contexts.append(context)
        return context, args

    init.nodes = nodes
    yield init
    for node in nodes:
        node.destroy_node()
    for context in contexts:
        rclpy.shutdown(context=context)


def test_params_files_are_those_after_ros_args():
    args = ['program', '--params-file', 'not_rcls.yaml', '--ros-args', '--params-file', 'a.yaml',
            '-p', 'x:=1', '--', 'own', '--ros-args', '--params-file', 'b.yaml']
    assert parameter_files(args) == ['a.yaml', 'b.yaml']


def test_entries_name_each_section_as_rcl_does(tmp_path):
    path = tmp_path / 'sections.yaml'
    path.write_text(SECTIONS)
    assert parameter_file_entries(str(path)) == [
        ('/**', ['p_wildcard']), ('/**/n1', ['p_any_namespace']), ('/n1', ['p_bare']),
        ('/n1', ['p_root']), ('/ns/n1', ['p_ns']), ('/*/n1', ['p_one_level']),
        ('/ns/*', ['p_any_node_of_ns']), ('/ns/n1', ['p_nested_ns']),
        ('/ns/**', ['p_below_ns', 'group.member']), ('/**/n2', ['p_other_node'])]


@pytest.mark.parametrize('namespace', ['', '/ns', '/ns/sub', '/other'])
def test_the_sections_that_apply_are_those_rcl_applies(ros_args, tmp_path, namespace):
    path = tmp_path / 'sections.yaml'
    path.write_text(SECTIONS)
    context, _ = ros_args('--params-file', str(path))
    node = Node('n1', namespace=namespace, context=context,
                automatically_declare_parameters_from_overrides=True)
    ros_args.nodes.append(node)
    from_rcl = set(node.list_parameters([], 0).names) - {'use_sim_time',
                                                         'start_type_description_service'}
    ours = {name for key, names in parameter_file_entries(str(path))
            if section_matches(key, node.get_fully_qualified_name()) for name in names}
    assert ours == from_rcl
    assert 'p_wildcard' in ours and 'p_other_node' not in ours


def _file(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_an_undeclared_key_under_the_nodes_own_name_refuses_it(ros_args, tmp_path):
    own = _file(tmp_path, '/**/hybrid_controller:\n  ros__parameters:\n    kv: 1.0\n'
                '    k_v: 2.0e-7\n')
    context, args = ros_args('--params-file', own)
    node = HybridController(context=context)
    ros_args.nodes.append(node)
    with pytest.raises(ParameterError) as refused:
        check_parameter_files(node, args)
    message = str(refused.value)
    assert 'kv' in message and own in message and '\n' not in message
    assert 'k_v ' not in message
    assert ALLOW_UNDECLARED.name in message


@pytest.mark.parametrize('key', ['hybrid_controller', '/hybrid_controller', '/*/hybrid_controller',
                                 '/a/hybrid_controller'])
def test_every_section_under_the_nodes_name_counts_as_its_own(ros_args, tmp_path, key):
    own = _file(tmp_path, f'{key}:\n  ros__parameters:\n    kv: 1.0\n')
    context, args = ros_args('--params-file', own)
    namespace = '/a' if '*' in key or key.startswith('/a') else ''
    node = HybridController(context=context, namespace=namespace)
    ros_args.nodes.append(node)
    assert undeclared_keys(node, args) == ([('kv', own, '/' + key.lstrip('/'))], [])


def test_an_undeclared_key_in_a_wildcard_section_is_a_warning(ros_args, tmp_path):
    shared = _file(tmp_path, '/**:\n  ros__parameters:\n    input_delay_samples: 3\n'
                   '    time_mode: realtime\n/a/*:\n  ros__parameters:\n    colour: red\n')
    context, args = ros_args('--params-file', shared)
    node = HybridController(context=context, namespace='/a')
    ros_args.nodes.append(node)
    assert undeclared_keys(node, args) == ([], [('input_delay_samples', shared, '/**'),
                                                ('colour', shared, '/a/*')])
    check_parameter_files(node, args)  # no refusal
    assert node.get_parameter('time_mode').value == 'realtime'


def test_the_opt_out_makes_the_refusal_a_warning(ros_args, tmp_path):
    own = _file(tmp_path, '/**/hybrid_controller:\n  ros__parameters:\n    kv: 1.0\n'
                f'    {ALLOW_UNDECLARED.name}: true\n')
    context, args = ros_args('--params-file', own)
    node = HybridController(context=context)
    ros_args.nodes.append(node)
    check_parameter_files(node, args)
    assert node.get_parameter(ALLOW_UNDECLARED.name).value is True
    assert undeclared_keys(node, args) == ([('kv', own, '/**/hybrid_controller')], [])


def test_declared_keys_and_other_nodes_sections_pass(ros_args, tmp_path):
    """The package's own simulation file, for every node: nothing undeclared."""
    sections = _file(tmp_path, '/**/hybrid_controller:\n  ros__parameters:\n    k_v: 2.0e-7\n'
                     '    use_sim_time: false\n/**/plant_simulator:\n  ros__parameters:\n'
                     '    steps: 10\n')
    context, args = ros_args('--params-file', sections)
    node = HybridController(context=context)
    ros_args.nodes.append(node)
    assert undeclared_keys(node, args) == ([], [])


def test_tags_that_rcl_ignores_are_read_as_plain_yaml(tmp_path):
    """launch_ros writes a tuple in a parameters dict as ``!!python/tuple``."""
    path = _file(tmp_path, '/**/bag_recorder:\n  ros__parameters:\n    topics: !!python/tuple\n'
                 '    - a\n    - b\n    output: !custom run\n')
    assert parameter_file_entries(path) == [('/**/bag_recorder', ['topics', 'output'])]
