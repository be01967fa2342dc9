"""Fixtures shared by the tests that start node processes."""

from hvi_ros.nodes.harness import NodeProcess
import pytest


@pytest.fixture
def start_process():
    """
    Return a function that starts a node process, closed after the test.

    Returns
    -------
    callable
        ``start(node, env, **options) -> NodeProcess``, with the options of
        :class:`hvi_ros.nodes.harness.NodeProcess`.

    """
    started = []

    def start(node, env, **options):
        process = NodeProcess(node, env, **options)
        started.append(process)
        return process

    yield start
    for process in started:
        process.close()
