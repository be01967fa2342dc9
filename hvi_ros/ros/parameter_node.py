"""The base of the tool nodes (bags, identification): a node that declares its table when built."""

from hvi_ros.ros.config_file import declare_allow_undeclared
from hvi_ros.ros.parameters import NodeParameters
from hvi_ros.ros.qos_events import QosReportingNode

__all__ = ['ParameterNode']


class ParameterNode(QosReportingNode):
    """
    A node whose parameters are declared and checked when it is built.

    Accepted changes go to ``_apply(candidate, changed)``; :attr:`exit_code`
    (0 unless the node failed at its task) is what the process returns. Raises
    :class:`~hvi_ros.ros.parameters.ParameterError` for refused start-up values.
    The loop nodes are stages instead (:mod:`hvi_ros.ros.stage`).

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
        self._node_parameters = NodeParameters(self, specs, build, self._apply,
                                               check_start=check_start)

    def _apply(self, candidate, changed):
        """Take an accepted parameter change: nothing to rebuild unless a node says so."""
