"""
``--help`` of every node executable, and arguments that are neither ROS's nor help.

The executables run as their console scripts do (``python -m
hvi_ros.nodes.entry_points <node>``) in an empty working folder: help must
print the usage, every parameter with its type, unit and default, and every
topic, exit 0, and touch nothing (no ROS log line, no bag folder). It has
no heading with nothing under it, and it lists ``--executor`` with its
choices exactly where the executable accepts that option.
"""

import re
import subprocess
import sys

from hvi_ros.nodes.entry_points import NODE_EXECUTABLES
from hvi_ros.ros.executors import EXECUTORS
from hvi_ros.ros.graph_processes import format_value, ros_environment
from hvi_ros.ros.parameters import derived_defaults
from hvi_ros.ros.registry import declarations
from hvi_ros.ros.spin import HELP_FLAGS
import pytest
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)


def _run(tmp_path, executable, *arguments):
    return subprocess.run([sys.executable, '-m', 'hvi_ros.nodes.entry_points', executable,
                           *arguments], cwd=tmp_path, env=ros_environment(DOMAIN_ID),
                          capture_output=True, text=True, timeout=TIMEOUT)


@pytest.mark.parametrize('flag', HELP_FLAGS)
@pytest.mark.parametrize('executable', NODE_EXECUTABLES)
def test_help_lists_usage_parameters_and_topics_and_exits_0(tmp_path, executable, flag):
    """Usage line, each parameter as ``name (type, unit) = default``, each topic."""
    result = _run(tmp_path, executable, flag, '--ros-args', '-p', 'use_sim_time:=true')
    assert result.returncode == 0, result.stderr
    assert result.stderr == ''
    assert list(tmp_path.iterdir()) == [], 'help must not record, write or create anything'
    text = result.stdout
    assert re.match(rf'usage: ros2 run hvi_ros {executable} \[-h\]( \[--[a-z]+ [^]]+\])* '
                    r'\[--ros-args ', text), text.splitlines()[0]
    parameters, topics = declarations(executable)
    modes = next((spec.choices for spec in parameters if spec.name == 'time_mode'), ())
    for spec in parameters:
        default = format_value(spec.default) if spec.default != '' else "''"
        if spec.derive:  # derived: its value in each timing the node has
            default = ', '.join(dict.fromkeys(
                f'{format_value(derived_defaults(parameters, mode)[spec.name])} '
                f'{"lockstep" if mode == "lockstep" else "real time"}' for mode in modes))
        assert f'\n  {spec.name} ({spec.kind}, {spec.unit}) = {default}\n' in text
        assert spec.unit, f'{executable}.{spec.name} has no unit in its description'
    for topic in topics:
        assert f'\n  {topic.direction} {topic.name} ({topic.interface})\n' in text


@pytest.mark.parametrize('executable', NODE_EXECUTABLES)
def test_help_has_no_empty_section_and_lists_the_executor_where_it_is_accepted(
        tmp_path, executable):
    text = _run(tmp_path, executable, '--help').stdout
    lines = text.splitlines()
    # A heading: a line of its own after a blank one, lower case, ending in ':'.
    headings = [index for index, line in enumerate(lines)
                if line.endswith(':') and line[:1].islower() and index > 0
                and not lines[index - 1]]
    assert headings, text
    for index in headings:
        assert index + 1 < len(lines) and lines[index + 1].startswith('  '), lines[index]
    option = f'--executor {{{",".join(EXECUTORS)}}}'
    # An unknown executor: a refused value (1) where the option is taken, else
    # an unrecognized argument (2); the node starts in neither case.
    with_option = _run(tmp_path, executable, '--executor', 'unknown')
    accepted = with_option.returncode == 1
    assert with_option.returncode in (1, 2), with_option.stderr
    assert ('--executor' in with_option.stderr) and ('unknown' in with_option.stderr)
    assert (f'\n  {option}\n' in text) == accepted, (executable, accepted)
    assert (f'[{option}]' in lines[0]) == accepted, lines[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('arguments', [['--verbose'], ['bag.mcap', '--ros-args', '-p', 'x:=1']])
def test_arguments_outside_ros_args_are_a_usage_error(tmp_path, arguments):
    """Exit 2 with one line that names them, without starting the node."""
    result = _run(tmp_path, 'bag_recorder', *arguments)
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and 'unrecognized arguments: ' + arguments[0] in lines[0], lines
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('executable', ['hybrid_controller', 'one_process'])
def test_a_misspelt_key_in_the_nodes_own_section_refuses_to_start(tmp_path, executable):
    """Exit 1 with one line that names the key and its file, in one process too."""
    params = tmp_path / 'params.yaml'
    params.write_text('/**/hybrid_controller:\n  ros__parameters:\n    kv: 2.0e-7\n')
    result = _run(tmp_path, executable, '--ros-args', '--params-file', str(params))
    assert result.returncode == 1, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    assert 'kv' in lines[0] and str(params) in lines[0] and 'hybrid_controller' in lines[0]
