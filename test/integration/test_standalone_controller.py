"""
hybrid_controller started on its own, as ``ros2 run hvi_ros hybrid_controller``.

With no arguments it runs in real time and takes publishers with default
QoS, as ``ros2 topic pub`` publishes; a peer whose QoS cannot match is
named once in the log, with the topic and the policy. ``ros2 topic pub``
itself is not available here: a publisher with its default QoS (reliable,
volatile, keep last 10) stands for it.
"""

import time

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.topic_capture import spin_until
import pytest
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
TOPIC_PUB_QOS = QoSProfile(depth=10)
"""What ``ros2 topic pub`` and ``ros2 topic echo`` use by default: reliable, volatile."""


@pytest.fixture
def peer(context):
    """Return a node of this process and its executor, destroyed after the test."""
    node = Node('peer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.remove_node(node)
    node.destroy_node()


def _wait_for_log(process, text, timeout):
    deadline = time.monotonic() + timeout
    while text not in process.stderr():
        assert process.returncode is None, process.stderr()
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_without_arguments_it_answers_a_publisher_with_default_qos(start_process, peer):
    node, executor = peer
    controller = start_process('hybrid_controller', ros_environment(DOMAIN_ID))
    drives = []
    node.create_subscription(Float64, 'drive_voltage', lambda msg: drives.append(msg.data),
                             TOPIC_PUB_QOS)
    setpoint = node.create_publisher(Float64, 'displacement_setpoint', TOPIC_PUB_QOS)
    assert spin_until(executor, lambda: setpoint.get_subscription_count() >= 1, TIMEOUT), (
        controller.stderr())
    target = CALIBRATED_HYSTERESIS.k_v * 50.0 + CALIBRATED_HYSTERESIS.y0

    def answered():
        setpoint.publish(Float64(data=target))
        return bool(drives) and drives[-1] == pytest.approx(50.0, rel=1e-9)

    # No feedforward and no measurement: the linear voltage (y_d - y0) / k_v.
    assert spin_until(executor, answered, TIMEOUT), (drives[-5:], controller.stderr())
    assert 'incompatible QoS' not in controller.stderr()


def test_an_incompatible_peer_is_logged_once_with_topic_and_policy(start_process, peer):
    node, executor = peer
    controller = start_process('hybrid_controller', ros_environment(DOMAIN_ID),
                               namespace='/lockstep', parameters={'time_mode': 'lockstep'})
    first = node.create_publisher(Float64, '/lockstep/displacement_setpoint', TOPIC_PUB_QOS)
    assert _wait_for_log(controller, 'DURABILITY', TIMEOUT), controller.stderr()
    second = node.create_publisher(Float64, '/lockstep/displacement_setpoint', TOPIC_PUB_QOS)
    strict = QoSProfile(depth=10, deadline=Duration(nanoseconds=1_000_000))
    node.create_subscription(Float64, '/lockstep/drive_voltage', lambda msg: None, strict)
    assert _wait_for_log(controller, 'DEADLINE', TIMEOUT), controller.stderr()
    spin_until(executor, lambda: False, scaled(1.0))
    lines = [line for line in controller.stderr().splitlines() if 'incompatible QoS' in line]
    assert len(lines) == 2, lines
    durability, deadline = sorted(lines, key=lambda line: 'DEADLINE' in line)
    assert '/lockstep/displacement_setpoint: a publisher offers incompatible QoS (DURABILITY)' \
        in durability and 'transient local' in durability and 'time_mode realtime' in durability
    assert '/lockstep/drive_voltage: a subscription requests incompatible QoS (DEADLINE)' \
        in deadline
    assert first.get_subscription_count() == second.get_subscription_count() == 0
