"""
The params file of the launch arguments that set values on some nodes.

``hvi_sim.launch.py`` writes what ``time_mode``, ``sample_rate_hz``,
``steps`` and ``record`` set to a temporary params file after the
configuration file, and removes it on shutdown. Here: rcl reads the text
with the types a ``-p`` gives the same text, the values win over the
configuration file in any namespace, and the file goes when removed. The
real launch, which must leave no file behind, runs in
``test/integration/test_launch_file.py``.
"""

import ast
from pathlib import Path
import tempfile

from hvi_ros.nodes.plant_simulator import PlantSimulator
from hvi_ros.ros.launch_arguments import overrides_text, remove_files, temporary_params_file
import pytest
import rclpy
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)
CONFIG = Path(__file__).resolve().parents[3] / 'config'
LAUNCH = Path(__file__).resolve().parents[3] / 'launch' / 'hvi_sim.launch.py'


@pytest.fixture
def plant_with_args(monkeypatch):
    """Build plant simulators in contexts initialised with some ROS arguments."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    built = []

    def build(*arguments, namespace='/a'):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=DOMAIN_ID, args=['--ros-args', *arguments])
        built.append((context, PlantSimulator(context=context, namespace=namespace)))
        return built[-1][1]

    yield build
    for context, node in built:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_no_values_no_sections():
    assert overrides_text({'/**/plant_simulator': {}, '/**/hybrid_controller': {}}) == ''


def test_values_reach_their_node_as_p_gives_them(plant_with_args, tmp_path):
    """Each value has the type and value that the same -p gives, and wins over the file."""
    values = {'time_mode': 'realtime', 'sample_rate_hz': 1000.0, 'steps': 25,
              'expected_displacement_subscribers': 2,
              'initial_voltage': 1e-3}
    text = overrides_text({'/**/plant_simulator': values, '/**/hybrid_controller': {},
                           '/**/displacement_sensor': {'time_mode': 'realtime'}})
    assert text.count('ros__parameters') == 2
    path = tmp_path / 'overrides.yaml'
    path.write_text(text)
    default = ['--params-file', str(CONFIG / 'hvi_sim.yaml')]
    for namespace in ('', '/a', '/a/b'):
        node = plant_with_args(*default, '--params-file', str(path), namespace=namespace)
        by_p = plant_with_args(*default, '-p', 'time_mode:=realtime',
                               '-p', 'sample_rate_hz:=1000.0', '-p', 'steps:=25',
                               '-p', 'expected_displacement_subscribers:=2',
                               '-p', 'initial_voltage:=0.001',
                               namespace=namespace)
        for name, value in values.items():
            assert node.get_parameter(name).value == by_p.get_parameter(name).value == value
            assert type(node.get_parameter(name).value) is type(value), name


def test_a_full_node_name_reaches_that_node_only(plant_with_args, tmp_path):
    path = tmp_path / 'overrides.yaml'
    path.write_text(overrides_text({'/leg_a/plant_simulator': {'steps': 7}}))
    assert plant_with_args('--params-file', str(path), namespace='/leg_a').get_parameter(
        'steps').value == 7
    assert plant_with_args('--params-file', str(path), namespace='/leg_b').get_parameter(
        'steps').value == 0


def test_the_temporary_file_holds_the_text_until_removed(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    path = temporary_params_file('/**/n:\n  ros__parameters:\n    a: 1\n', 'hvi_sim_')
    assert Path(path).parent == tmp_path and Path(path).name.startswith('hvi_sim_')
    assert Path(path).read_text() == '/**/n:\n  ros__parameters:\n    a: 1\n'
    remove_files([path])
    remove_files([path])  # gone already: nothing to do
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('name', ['hvi_sim.launch.py', 'hvi_platform.launch.py'])
def test_the_launch_files_write_their_own_files_and_remove_them_on_shutdown(name):
    """No parameters dict (launch_ros never removes its file), our files removed on shutdown."""
    text = (LAUNCH.parent / name).read_text()
    tree = ast.parse(text)
    calls = {node.func.id for node in ast.walk(tree)
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
    assert {'temporary_params_file', 'remove_on_shutdown'} <= calls
    assert 'NamedTemporaryFile' not in text
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') in (
                'Node', 'LifecycleNode'):
            for keyword in call.keywords:
                if keyword.arg == 'parameters':
                    assert not isinstance(keyword.value, ast.List) or not any(
                        isinstance(item, ast.Dict) or isinstance(item, ast.Call)
                        for item in keyword.value.elts), ast.unparse(keyword.value)
