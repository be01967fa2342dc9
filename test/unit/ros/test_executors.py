"""
Tests of the executor choice: the option, the executors, the spin that ends at shutdown.

The spin tests run a node in a ROS context of their own (this module's
domain, on this host only); the command-line test runs a node executable
that refuses its option before it starts ROS.
"""

import subprocess
import sys
import threading
import time

from hvi_ros.ros.executors import (
    DEFAULT_EXECUTOR, EXECUTORS, make_executor, spin_until_shutdown, take_executor_option,
)
import pytest
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(30.0)


@pytest.mark.parametrize('args, name, rest', [
    (['node'], DEFAULT_EXECUTOR, ['node']),
    (['node', '--executor', 'single_threaded'], 'single_threaded', ['node']),
    (['node', '--executor=events', '--ros-args', '-p', 'a:=1'], 'events',
     ['node', '--ros-args', '-p', 'a:=1']),
    # After --ros-args it is rcl's business, not ours.
    (['node', '--ros-args', '-p', 'executor:=x', '--executor', 'x'], DEFAULT_EXECUTOR,
     ['node', '--ros-args', '-p', 'executor:=x', '--executor', 'x']),
])
def test_the_option_is_taken_off_the_command_line(args, name, rest):
    assert take_executor_option(args) == (name, rest)


@pytest.mark.parametrize('args', [['node', '--executor'], ['node', '--executor', 'multi'],
                                  ['node', '--executor=', '--ros-args']])
def test_a_missing_or_unknown_executor_is_refused(args):
    with pytest.raises(ValueError, match='events, single_threaded'):
        take_executor_option(args)


def test_each_name_makes_its_executor(context):
    assert isinstance(make_executor('single_threaded', context), SingleThreadedExecutor)
    # The EventsExecutor is a C++ class behind a factory function: it
    # spins, but is no subclass of rclpy's Executor.
    assert hasattr(make_executor('events', context), 'spin_until_future_complete')
    with pytest.raises(ValueError, match='events, single_threaded'):
        make_executor('multi_threaded', context)


@pytest.fixture
def spun(name):
    """Return a context of the test's own, a node and the named executor spinning it."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    node = Node('spun', context=context)
    executor = make_executor(name, context)
    executor.add_node(node)
    yield context, node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('name', EXECUTORS)
def test_spin_runs_callbacks_until_the_context_shuts_down(name, spun):
    context, node, executor = spun
    ticks = []

    def tick():
        ticks.append(None)
        if len(ticks) == 3:
            # From another thread, as a signal handler's shutdown comes.
            threading.Thread(target=context.shutdown).start()

    node.create_timer(0.01, tick)
    ended = []

    def spin():
        try:
            spin_until_shutdown(executor, context)
        except ExternalShutdownException:
            pass
        ended.append(None)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    spinner.join(TIMEOUT)
    assert ended, f'{name}: the spin did not end after the shutdown'
    assert len(ticks) >= 3


@pytest.mark.parametrize('name', EXECUTORS)
def test_a_busy_spin_ends_when_a_stop_is_asked(name, spun):
    """A callback that always has a next one (a lockstep graph in one process) cannot hold it."""
    context, node, executor = spun
    publisher = node.create_publisher(Float64, 'busy_loop', 10)
    taken = []

    def again(msg):
        taken.append(msg.data)
        publisher.publish(msg)

    node.create_subscription(Float64, 'busy_loop', again, 10)
    asked = threading.Event()
    spinner = threading.Thread(target=spin_until_shutdown, daemon=True,
                               args=(executor, context, asked.is_set))
    spinner.start()
    assert spin_until_busy(publisher, taken)
    asked.set()
    spinner.join(TIMEOUT)
    assert not spinner.is_alive(), f'{name}: the busy spin did not end'
    assert list(node.timers) == [], 'the spin leaves no timer behind'


def spin_until_busy(publisher, taken):
    """Start the loop once its subscription matched; True once it runs on its own."""
    deadline = time.monotonic() + TIMEOUT
    while publisher.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    publisher.publish(Float64(data=1.0))
    while len(taken) < 100:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_a_node_refuses_an_unknown_executor_with_one_line():
    result = subprocess.run(
        [sys.executable, '-m', 'hvi_ros.nodes.reference_generator', '--executor', 'multi'],
        capture_output=True, text=True, timeout=TIMEOUT)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'invalid command line' in lines[0], result.stderr
    assert 'events, single_threaded' in lines[0]
