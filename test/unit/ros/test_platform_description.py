"""
Tests of the platform description: reading, checking, and the parameters each leg's nodes get.

The leg nodes are built in this process with the command line that the
launch file and :func:`hvi_ros.ros.platform_description.start_platform` give
them
(the common file, then the leg's file, in the leg's namespace), in this
module's own ROS domain.
"""

import ast
from pathlib import Path

from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.ros.platform_description import (
    LEG_EXECUTABLES, LEG_TOPICS, load_platform, OUTER_LOOP_EXECUTABLES, OUTER_LOOP_TOPICS,
)
import pytest
import rclpy
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id
import yaml

DOMAIN_ID = module_domain_id(__file__)
CONFIG = Path(__file__).resolve().parents[3] / 'config'
PLATFORM = load_platform(CONFIG / 'hvi_platform.yaml')


def test_the_example_platform_has_three_legs_with_their_own_files():
    assert [leg.name for leg in PLATFORM.legs] == ['leg_a', 'leg_b', 'leg_c']
    assert [leg.namespace for leg in PLATFORM.legs] == ['/leg_a', '/leg_b', '/leg_c']
    assert PLATFORM.namespace == '/platform'
    assert PLATFORM.params_file == CONFIG / 'platform' / 'common.yaml'
    assert [leg.params_file.name for leg in PLATFORM.legs] == [
        'leg_a.yaml', 'leg_b.yaml', 'leg_c.yaml']
    assert PLATFORM.outer_loop_params_files() == (
        CONFIG / 'platform' / 'common.yaml', CONFIG / 'platform' / 'outer_loop.yaml')


def test_bring_up_order_puts_each_compensator_before_its_controller():
    assert PLATFORM.managed_nodes() == [
        '/leg_a/feedforward_compensator', '/leg_a/hybrid_controller',
        '/leg_b/feedforward_compensator', '/leg_b/hybrid_controller',
        '/leg_c/feedforward_compensator', '/leg_c/hybrid_controller']


def test_the_recorder_records_every_leg_and_the_outer_loop():
    topics = PLATFORM.recorder_topics('reference')
    assert len(topics) == 3 * len(LEG_TOPICS) and '/leg_b/drive_voltage' in topics
    outer = PLATFORM.recorder_topics('outer_loop')
    assert outer[len(topics):] == [f'/platform/{name}' for name in OUTER_LOOP_TOPICS]


def test_only_reference_setpoints_run_a_reference_per_leg():
    assert PLATFORM.leg_executables('reference') == LEG_EXECUTABLES + ('reference_generator',)
    assert PLATFORM.leg_executables('outer_loop') == LEG_EXECUTABLES
    with pytest.raises(ValueError, match='setpoints must be one of'):
        PLATFORM.leg_executables('joystick')


def _write(tmp_path, platform):
    (tmp_path / 'common.yaml').write_text('/**:\n  ros__parameters:\n    time_mode: realtime\n')
    path = tmp_path / 'platform.yaml'
    path.write_text(yaml.safe_dump({'platform': platform}))
    return path


LEG = {'name': 'leg_a', 'namespace': '/leg_a', 'params_file': 'common.yaml'}


@pytest.mark.parametrize('platform, words', [
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': []}, 'at least one leg'),
    ({'namespace': 'p', 'params_file': 'common.yaml', 'legs': [LEG]}, 'absolute namespace'),
    ({'namespace': '/p', 'params_file': 'missing.yaml', 'legs': [LEG]}, 'no such file'),
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': [LEG, LEG]}, 'must be unique'),
    ({'namespace': '/leg_a', 'params_file': 'common.yaml', 'legs': [LEG]}, 'must be unique'),
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': [{'name': 'x'}]},
     'absolute namespace'),
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': [{'namespace': '/x'}]},
     'needs a name'),
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': [LEG], 'outer_loop': 'x'},
     'must hold a params_file'),
    ({'namespace': '/p', 'params_file': 'common.yaml', 'legs': [LEG],
      'outer_loop': {'params_file': 'nowhere.yaml'}}, 'no such file'),
])
def test_bad_descriptions_are_refused_with_the_reason(tmp_path, platform, words):
    with pytest.raises(ValueError, match=words):
        load_platform(_write(tmp_path, platform))


def test_a_file_without_the_platform_key_is_refused(tmp_path):
    path = tmp_path / 'platform.yaml'
    path.write_text('legs: []\n')
    with pytest.raises(ValueError, match='top-level key must be platform'):
        load_platform(path)


@pytest.fixture
def leg_node(monkeypatch):
    """Build a leg's supervised node with the files and parameters the platform gives it."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    built = []

    def build(node_class, leg):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=DOMAIN_ID, args=[
            '--ros-args', '--params-file', str(PLATFORM.params_file),
            '--params-file', str(leg.params_file)])
        (given,) = [node.parameters for node in PLATFORM.nodes('reference')
                    if node.namespace == leg.namespace and node.name == node_class.name]
        node = node_class(context=context, namespace=leg.namespace, parameter_overrides=[
            Parameter(name, value=value) for name, value in given.items()])
        built.append((node, context))
        return node

    yield build
    for node, context in built:
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('leg', PLATFORM.legs, ids=lambda leg: leg.name)
def test_each_legs_supervised_nodes_get_its_own_model_and_configure(leg_node, leg):
    document = yaml.safe_load(leg.params_file.read_text())
    model = document['/**/feedforward_compensator']['ros__parameters']
    compensator = leg_node(FeedforwardCompensator, leg)
    controller = leg_node(HybridController, leg)
    for node in (compensator, controller):
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node._node_parameters.values['time_mode'] == (
            'triggered' if node is compensator else 'realtime')
        assert node._node_parameters.values['rest_voltage'] == 75.0
    assert {key: compensator._node_parameters.values[key] for key in model} == model
    assert controller._node_parameters.values['k_v'] == model['k_v']
    assert controller._node_parameters.values['sample_rate_hz'] == 100.0


def _launch_tree():
    return ast.parse((CONFIG.parent / 'launch' / 'hvi_platform.launch.py').read_text())


def test_the_platform_launch_file_declares_its_arguments():
    # It cannot run here (no launch package): checked by its syntax tree, and
    # with the real `ros2 launch` on a Jazzy machine.
    tree = _launch_tree()
    tables = {target.id: ast.literal_eval(node.value) for node in tree.body
              if isinstance(node, ast.Assign) for target in node.targets
              if target.id in ('PLATFORM_FILE_ARGUMENT', 'ARGUMENTS')}
    declared = [tables['PLATFORM_FILE_ARGUMENT'][0]] + [row[0] for row in tables['ARGUMENTS']]
    assert declared == ['platform_file', 'outer_loop', 'record', 'bag', 'recover']
    calls = [[argument.id for argument in node.args] for node in ast.walk(tree)
             if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'declare_arguments']
    assert calls == [['PLATFORM_FILE_ARGUMENT', 'ARGUMENTS']]
    functions = {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in functions


def test_the_platform_launch_file_brings_each_compensator_up_before_its_controller():
    calls = [node for node in ast.walk(_launch_tree()) if isinstance(node, ast.Call)
             and getattr(node.func, 'id', '') == '_when']
    steps = [(call.args[0].id, call.args[1].value, call.args[2].value,
              call.args[3].args[0].id, call.args[3].args[1].attr) for call in calls]
    assert steps == [
        ('compensator', 'configuring', 'inactive', 'compensator', 'TRANSITION_ACTIVATE'),
        ('compensator', 'activating', 'active', 'controller', 'TRANSITION_CONFIGURE'),
        ('controller', 'configuring', 'inactive', 'controller', 'TRANSITION_ACTIVATE')]
    # What sets it going: the compensator's configure, once per leg, at start.
    (bring_up,) = [node for node in ast.walk(_launch_tree())
                   if isinstance(node, ast.FunctionDef) and node.name == '_bring_up']
    (listed,) = [node.value for node in bring_up.body if isinstance(node, ast.Return)]
    first = listed.elts[-1]
    assert (first.func.id, first.args[0].id, first.args[1].attr) == (
        '_change', 'compensator', 'TRANSITION_CONFIGURE')


@pytest.mark.parametrize('setpoints', ['reference', 'outer_loop'])
def test_the_platform_nodes_are_each_legs_chain_then_the_outer_loop_and_recorder(setpoints):
    nodes = PLATFORM.nodes(setpoints, record='run1')
    common = CONFIG / 'platform' / 'common.yaml'
    chain = LEG_EXECUTABLES + (('reference_generator',) if setpoints == 'reference' else ())
    legs = [(leg.namespace, executable, (common, leg.params_file))
            for leg in PLATFORM.legs for executable in chain]
    outer = [('/platform', executable, (common, CONFIG / 'platform' / 'outer_loop.yaml'))
             for executable in OUTER_LOOP_EXECUTABLES] if setpoints == 'outer_loop' else []
    assert [(node.namespace, node.executable, node.params_files)
            for node in nodes[:-1]] == legs + outer
    # The supervised nodes wait for the bring-up; the others start at once.
    assert all(node.parameters == ({'autostart': False} if node.managed else {})
               for node in nodes[:-1])
    managed = {(node.namespace, node.name) for node in nodes if node.managed}
    assert managed == {(leg.namespace, name) for leg in PLATFORM.legs
                       for name in ('feedforward_compensator', 'hybrid_controller')}
    recorder = nodes[-1]
    assert (recorder.executable, recorder.namespace, recorder.params_files) == (
        'bag_recorder', '/platform', ())
    assert recorder.parameters == {'topics': PLATFORM.recorder_topics(setpoints),
                                   'output': 'run1'}
    assert PLATFORM.nodes(setpoints) == nodes[:-1]


def test_a_supervised_platform_ends_with_the_supervisor_of_its_legs():
    nodes = PLATFORM.nodes('reference', record='run1', supervise=True)
    assert nodes[:-1] == PLATFORM.nodes('reference', record='run1')
    supervisor = nodes[-1]
    assert (supervisor.executable, supervisor.namespace, supervisor.params_files) == (
        'platform_supervisor', '/platform', (CONFIG / 'platform' / 'common.yaml',))
    assert supervisor.parameters == {'legs': ['/leg_a', '/leg_b', '/leg_c']}
    assert not supervisor.managed
