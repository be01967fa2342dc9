"""The bag recorder as an rclpy node: its own bookkeeping leaves rclpy's clock alone."""

from hvi_ros.nodes.bag_recorder import BagRecorder
from rclpy.clock import Clock
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)


def test_a_recorder_in_simulated_time_keeps_its_node_clock_and_takes_parameters(
        make_node, tmp_path):
    node = make_node(BagRecorder, use_sim_time=True, topics=['a'],
                     output=str(tmp_path / 'bag'))
    assert isinstance(node.get_clock(), Clock)
    node.get_clock().now()
    (result,) = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert result.successful
