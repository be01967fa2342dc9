"""The base of the package's nodes: a node that declares its parameter table when it is built."""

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

    Accepted changes go to ``_apply(candidate, changed)``; :attr:`exit_code`
    (0 unless the node failed at its task) is what the process returns. Raises
    :class:`~hvi_ros.ros.parameters.ParameterError` for refused start-up values.

    Parameters
    ----------
    name : str
        Node name.
    specs : sequence of ParamSpec
        Its parameters.
    build : callable
        ``build(values) -> candidate``, raising ``ValueError`` with the reason.
    check_start : callable, optional
        ``check_start(values)``, on the start-up values only.
    **kwargs
        Passed to :class:`rclpy.node.Node`.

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
        Follow the time mode's clock and create the loop output ``topic`` with its QoS.

        ``create_publisher(msg_type, topic, qos)`` is the node's own unless a
        managed node gives its lifecycle publisher's.
        """
        values = self._node_parameters.values
        follow_sim_time(self, values['time_mode'], values['follow_clock'])
        return (create_publisher or self.create_publisher)(
            Float64, topic, publisher_qos(values['time_mode']))

    def _apply(self, candidate, changed):
        """Take an accepted parameter change: nothing to rebuild unless a node says so."""
