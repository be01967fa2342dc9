"""
Fixtures and markers shared by the whole suite.

``test/unit`` mirrors the package and runs in this process (in-process node
tests included); ``test/integration`` starts real node processes talking over
DDS, or builds the package: its tests are marked ``integration`` here, so
``pytest -m "not integration"`` runs the fast part alone. ``test/lint``
holds the linters ROS CI runs.
"""

from pathlib import Path
import signal

from hvi_ros.ros.graph_processes import NodeProcess
import pytest
import rclpy
from rclpy.parameter import Parameter

_INTEGRATION = Path(__file__).resolve().parent / 'integration'


def pytest_collection_modifyitems(config, items):
    """Mark every test under ``test/integration`` as ``integration``."""
    for item in items:
        if _INTEGRATION in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.integration)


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
def start_process(request):
    """
    Return a function that starts a node process, closed after the test.

    Returns
    -------
    callable
        ``start(node, env, **options) -> NodeProcess``, with the options of
        :class:`hvi_ros.ros.graph_processes.NodeProcess`.

    """
    def start(node, env, **options):
        process = NodeProcess(node, env, **options)
        request.addfinalizer(process.close)
        return process

    return start


@pytest.fixture
def make_node(context, request):
    """
    Return a function that builds a node in the module's context, destroyed after the test.

    Returns
    -------
    callable
        ``make(node_class, **overrides) -> node``, the overrides being
        parameter values by name.

    """
    def make(node_class, **overrides):
        node = node_class(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in overrides.items()])
        request.addfinalizer(node.destroy_node)
        return node

    return make


@pytest.fixture
def terminal_signals():
    """
    Start child processes with SIGINT at its default, as a terminal does.

    A job started in the background of a non-interactive shell inherits
    SIGINT ignored, and so would every node started from this process; a
    node that ignores SIGINT would pass a test of Ctrl-C for the wrong
    reason.
    """
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
