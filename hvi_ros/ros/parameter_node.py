"""
The base of the package's nodes: a node that declares its parameter table when it is built.

Every node of :mod:`hvi_ros.nodes` is built the same way: an rclpy node
under the executable's name that declares its parameters from its table
and checks the start-up values together
(:class:`~hvi_ros.ros.parameters.NodeParameters`), reporting QoS
incompatibilities (:class:`~hvi_ros.ros.qos_events.QosReportingNode`), with
the ``exit_code`` that :func:`hvi_ros.ros.spin.run_nodes` returns after a
stop.
"""

from hvi_ros.ros.config_file import declare_allow_undeclared
from hvi_ros.ros.parameters import NodeParameters
from hvi_ros.ros.qos import publisher_qos
from hvi_ros.ros.qos_events import QosReportingNode
from hvi_ros.ros.timing import follow_sim_time
from std_msgs.msg import Float64

__all__ = ['ParameterNode']


class ParameterNode(QosReportingNode):
    """
    A node whose parameters are declared and checked when it is built.

    The node's accepted parameter changes go to its ``_apply(candidate,
    changed)``; the checked start-up values are ``_node_parameters.values``
    and what ``build`` made of them ``_node_parameters.candidate``.

    Parameters
    ----------
    name : str
        Node name.
    specs : sequence of ParamSpec
        Its parameters.
    build : callable
        ``build(values) -> candidate``, raising ``ValueError`` with the
        reason (:class:`~hvi_ros.ros.parameters.NodeParameters`).
    check_start : callable, optional
        ``check_start(values)``, on the start-up values only.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``parameter_overrides``, ...).

    Attributes
    ----------
    exit_code : int
        The process exit code after a stop: 0 unless the node failed at
        what it was started for.

    Raises
    ------
    hvi_ros.ros.parameters.ParameterError
        If the start-up parameters are refused.

    """

    def __init__(self, name, specs, build, check_start=None, **kwargs):
        super().__init__(name, **kwargs)
        declare_allow_undeclared(self)  # read by run_nodes' check of the params files
        self.exit_code = 0
        self._node_parameters = self._declare_parameters(specs, build, check_start)

    def _declare_parameters(self, specs, build, check_start, deferred=False):
        # A managed node declares its own table, deferred (hvi_ros.ros.managed).
        return NodeParameters(self, specs, build, self._apply, check_start=check_start,
                              deferred=deferred)

    def _create_loop_output(self, topic, create_publisher=None):
        """
        Follow the clock of the time mode and create the node's loop output.

        Parameters
        ----------
        topic : str
            Relative name of the ``std_msgs/Float64`` output topic.
        create_publisher : callable, optional
            ``create_publisher(msg_type, topic, qos)``: the node's own by
            default; a managed node gives its lifecycle publisher's.

        Returns
        -------
        rclpy.publisher.Publisher
            With :func:`hvi_ros.ros.qos.publisher_qos` of the time mode.

        """
        values = self._node_parameters.values
        follow_sim_time(self, values['time_mode'], values['follow_clock'])
        return (create_publisher or self.create_publisher)(
            Float64, topic, publisher_qos(values['time_mode']))

    def _apply(self, candidate, changed):
        """Take an accepted parameter change: nothing to rebuild unless a node says so."""
