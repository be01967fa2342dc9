"""Fixtures shared by the tests of nodes in this process and in child processes."""

from hvi_ros.ros.graph_processes import NodeProcess
import pytest
import rclpy


@pytest.fixture(scope='module')
def context(request):
    """
    Return an rclpy context in the test module's ``DOMAIN_ID``, on this host.

    Returns
    -------
    rclpy.Context
        The context, shut down after the module.

    """
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        ros_context = rclpy.Context()
        rclpy.init(context=ros_context, domain_id=request.module.DOMAIN_ID)
        yield ros_context
        rclpy.shutdown(context=ros_context)


@pytest.fixture
def start_process():
    """
    Return a function that starts a node process, closed after the test.

    Returns
    -------
    callable
        ``start(node, env, **options) -> NodeProcess``, with the options of
        :class:`hvi_ros.ros.graph_processes.NodeProcess`.

    """
    started = []

    def start(node, env, **options):
        process = NodeProcess(node, env, **options)
        started.append(process)
        return process

    yield start
    for process in started:
        process.close()
