"""Tests of the choice of nodes for one process; the run itself is in the integration tests."""

import subprocess
import sys

from hvi_ros.nodes.displacement_sensor import DisplacementSensor
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.nodes.one_process import node_classes
from hvi_ros.ros.graph_processes import GRAPH_NODES
from hvi_ros.ros.registry import LOOP_NODES, stage_class
import pytest


def test_the_default_is_the_whole_loop_in_start_order():
    assert list(LOOP_NODES) == list(GRAPH_NODES)
    assert node_classes(None) == [stage_class(name) for name in GRAPH_NODES]
    assert [cls.name for cls in node_classes(None)] == list(GRAPH_NODES)


def test_the_nodes_come_in_the_order_given():
    assert node_classes('hybrid_controller, displacement_sensor') == [
        HybridController, DisplacementSensor]


@pytest.mark.parametrize('text', ['', 'plant', 'plant_simulator,plant_simulator',
                                  'bag_player'])
def test_unknown_repeated_or_no_nodes_are_refused(text):
    with pytest.raises(ValueError, match='distinct names among plant_simulator'):
        node_classes(text)


def test_the_executable_refuses_an_unknown_node_with_one_line():
    result = subprocess.run(
        [sys.executable, '-m', 'hvi_ros.nodes.one_process', '--nodes', 'plant'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'invalid command line: --nodes takes' in lines[0], result.stderr
