"""
Unsafe parameter changes are refused with a reason; user errors end cleanly.

Live changes run in process on nodes that are not spun (the parameter
callbacks are synchronous). Start-up errors run each node or tool as its own
process in a ROS domain of its own and check for one error line, exit code
1 (2 for the argument parser) and no traceback.
"""

import math
import subprocess
import sys

from hvi_ros.core.presets import PAPER_PRINTED_HYSTERESIS
from hvi_ros.nodes import (
    displacement_sensor, feedforward_compensator, hybrid_controller, plant_simulator,
)
from hvi_ros.ros.graph_processes import ros_environment
import pytest
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
NODES = {'hybrid_controller': hybrid_controller.HybridController,
         'plant_simulator': plant_simulator.PlantSimulator,
         'feedforward_compensator': feedforward_compensator.FeedforwardCompensator,
         'displacement_sensor': displacement_sensor.DisplacementSensor}


@pytest.fixture(scope='module')
def nodes(context):
    built = {name: cls(context=context, parameter_overrides=[
        Parameter('diagnostics_period_s', value=0.0)]) for name, cls in NODES.items()}
    yield built
    for node in built.values():
        node.destroy_node()


@pytest.mark.parametrize('node, changes, words', [
    ('hybrid_controller', {'k_v': 0.0}, 'k_v'),
    ('hybrid_controller', {'k_v': -1e-7}, 'k_v'),
    ('hybrid_controller', {'v_min': 150.0, 'v_max': 150.0}, 'v_min'),
    ('hybrid_controller', {'p': -0.1}, 'p'),
    ('hybrid_controller', {'i': -1.0}, 'i'),
    ('hybrid_controller', {'max_slew_rate': -1.0}, 'max_slew_rate'),
    ('hybrid_controller', {'v_max': math.nan}, 'finite'),
    ('hybrid_controller', {'mode': 'turbo'}, 'mode'),
    ('plant_simulator', {'k_v': 0.0}, 'k_v'),
    ('plant_simulator', {'n': 0.0}, 'n'),
    ('plant_simulator', {'v_min': 10.0, 'v_max': 5.0}, 'v_min'),
    ('feedforward_compensator', {'n': -1.0}, 'n'),
    ('feedforward_compensator', {'k_v': -1.0}, 'k_v'),
    ('feedforward_compensator', PAPER_PRINTED_HYSTERESIS.to_dict(), 'not monotone'),
    ('displacement_sensor', {'range_min_m': 1e-4}, 'range'),
])
def test_unsafe_changes_are_refused_and_the_running_values_stay(nodes, node, changes, words):
    """Each change is refused as a whole, with a reason naming the culprit."""
    target = nodes[node]
    before = {name: target.get_parameter(name).value
              for name in target._node_parameters.values}
    result = target.set_parameters_atomically(
        [Parameter(name, value=value) for name, value in changes.items()])
    assert not result.successful
    assert words in result.reason
    assert {name: target.get_parameter(name).value for name in before} == before


def _one_error_line(log):
    lines = [line for line in log.splitlines() if line.strip()]
    assert 'Traceback' not in log, log
    assert len(lines) == 1, log
    return lines[0]


@pytest.mark.parametrize('text, words', [
    ('hybrid_controller: [unclosed\n', "Couldn't parse params file"),
    ('/**:\n  ros__parameters:\n    p: abc\n', 'p must be a number'),
    ('/**:\n  ros__parameters:\n    mode: turbo\n', 'mode must be one of'),
    ("/**:\n  ros__parameters:\n    cpu_affinity: '1-'\n", 'cpu_affinity must be a CPU list'),
    ('/**:\n  ros__parameters:\n    realtime_priority: 100\n', 'realtime_priority'),
])
def test_bad_params_files_end_with_one_line_and_exit_1(tmp_path, start_process, text, words):
    """Not YAML (rcl's reason, no rcl line of its own), a wrong type, an unknown choice or text."""
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    process = start_process('hybrid_controller', ros_environment(DOMAIN_ID),
                            namespace='/refusals', params_files=[str(path)])
    code, log = process.wait(TIMEOUT), process.stderr()
    assert code == 1, log
    assert words in _one_error_line(log)


def test_unknown_experiment_option_is_a_usage_error():
    """``hvi-experiment --bogus``: argparse's usage line and exit 2, no traceback."""
    result = subprocess.run([sys.executable, '-m', 'hvi_ros.experiment.cli', '--bogus'],
                            env=ros_environment(DOMAIN_ID), capture_output=True, text=True,
                            timeout=TIMEOUT)
    assert result.returncode == 2
    assert 'unrecognized arguments: --bogus' in result.stderr
    assert 'Traceback' not in result.stderr
