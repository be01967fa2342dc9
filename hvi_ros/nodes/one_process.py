"""
Several nodes of the loop in one process, on one executor.

rclpy has no component containers; this executable stands for one. It
builds the chosen nodes, the same classes with the same names, parameters
and topics as their own executables, in one process and spins them on one
executor (one command line)::

    one_process --nodes plant_simulator,displacement_sensor,hybrid_controller
        --executor events --ros-args --params-file config/hvi_sim.yaml

``--nodes`` takes a comma-separated list of :data:`NODES` (default: all
five, in the graph's start order); ``--executor`` is that of every node
executable (:mod:`hvi_ros.ros.executors`). The ROS arguments apply to every
node of the process: a params file's ``/**/<node>`` entries reach their
node; ``-p`` and ``-r __ns:=`` reach them all (so does ``-r __node:=``,
which would give them all one name: rename one node with
``-r <node>:__node:=<new>``).

Messages between nodes of one process still go through the middleware, but
Fast DDS delivers them within the process, without a transport and its
threads: the gain is in CPU per message and in latency
(``bench/ros_loop.py``, ``bench/realtime.py``). The nodes share one
executor, so one node's callback delays the others'.
"""

import sys

from hvi_ros.nodes.displacement_sensor import DisplacementSensor
from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator
from hvi_ros.nodes.hybrid_controller import HybridController
from hvi_ros.nodes.plant_simulator import PlantSimulator
from hvi_ros.nodes.reference_generator import ReferenceGenerator
from hvi_ros.ros.arguments import take_option
from hvi_ros.ros.executors import EXECUTOR_USAGE
from hvi_ros.ros.spin import run_nodes
from hvi_ros.ros.usage import format_usage
from rclpy.logging import get_logger

__all__ = ['NODES', 'NODES_OPTION', 'PARAMETERS', 'TOPICS', 'main', 'node_classes']

NODES = {
    'plant_simulator': PlantSimulator,
    'displacement_sensor': DisplacementSensor,
    'reference_generator': ReferenceGenerator,
    'feedforward_compensator': FeedforwardCompensator,
    'hybrid_controller': HybridController,
}
"""Node classes by executable name, in the graph's start order."""

NODES_OPTION = '--nodes'
"""Command-line option with the comma-separated node names, before ``--ros-args``."""

PARAMETERS = ()
"""Parameters of its own: none; each node declares its own."""

TOPICS = ()
"""Topics of its own: none; each node has its own."""

_OPTIONS = (
    (f'{NODES_OPTION} NAME,NAME,...',
     f'the nodes to run, among {", ".join(NODES)}; default all of them'),
    EXECUTOR_USAGE,
)
_NOTES = (
    'Each node takes its parameters and has its topics as in its own executable: '
    '<node> --help lists them.',
)


def node_classes(text):
    """
    Return the node classes a ``--nodes`` value names.

    Parameters
    ----------
    text : str or None
        Comma-separated executable names; None for all of :data:`NODES`.

    Returns
    -------
    list of type
        The classes, in the order given.

    Raises
    ------
    ValueError
        If a name is unknown or repeated, or none is given.

    """
    if text is None:
        return list(NODES.values())
    names = [name.strip() for name in text.split(',') if name.strip()]
    unknown = [name for name in names if name not in NODES]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f'{NODES_OPTION} takes distinct names among {", ".join(NODES)}, '
                         f'got {text!r}')
    return [NODES[name] for name in names]


def main(args=None):
    """
    Run the chosen nodes in this process until shutdown.

    Parameters
    ----------
    args : list of str, optional
        The command line, program name first; defaults to ``sys.argv``.

    Returns
    -------
    int
        Process exit code, as :func:`hvi_ros.ros.spin.run_node`.

    """
    try:
        chosen, rest = take_option(sys.argv if args is None else args, NODES_OPTION)
        classes = node_classes(chosen)
    except ValueError as error:
        get_logger('hvi_ros').error(f'invalid command line: {error}')
        return 1
    return run_nodes(classes, rest, usage=format_usage('one_process', __doc__, PARAMETERS,
                                                       TOPICS, _NOTES, _OPTIONS))


if __name__ == '__main__':
    sys.exit(main())
