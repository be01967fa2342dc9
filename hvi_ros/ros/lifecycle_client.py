"""
Drive managed nodes through their lifecycle services, from a supervisor node.

:class:`LifecycleClient` calls one managed node's ``~/change_state`` (by
transition label: ``configure``, ``activate``, ``deactivate``,
``cleanup``, ``shutdown``) and ``~/get_state``, spinning a given executor
until the answer comes or a timeout passes, which is how a test, a
benchmark or a small supervisor without ``ros2 lifecycle`` uses them.
:func:`bring_up` configures a set of nodes and then activates them, in
order.
"""

from hvi_ros.ros.topic_capture import spin_until
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

__all__ = ['LifecycleClient', 'LifecycleError', 'bring_up']


class LifecycleError(RuntimeError):
    """A lifecycle service that did not answer, or a transition that was refused."""


class LifecycleClient:
    """
    Client of one managed node's lifecycle services.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that makes the calls.
    target : str
        Fully qualified name of the managed node, e.g. ``'/leg_a/hybrid_controller'``.

    """

    def __init__(self, node, target):
        self.target = target
        self._change_state = node.create_client(ChangeState, f'{target}/change_state')
        self._get_state = node.create_client(GetState, f'{target}/get_state')

    def _call(self, client, request, executor, timeout):
        if not spin_until(executor, client.service_is_ready, timeout):
            raise LifecycleError(f'{client.srv_name} is not available')
        future = client.call_async(request)
        if not spin_until(executor, future.done, timeout):
            raise LifecycleError(f'{client.srv_name} did not answer in {timeout:g} s')
        return future.result()

    def change_state(self, executor, transition, timeout):
        """
        Request a transition and wait for the answer.

        Parameters
        ----------
        executor : rclpy.executors.Executor
            Executor that spins the calling node.
        transition : str
            Transition label, e.g. ``'configure'``.
        timeout : float
            Longest wait for the service and for its answer [s].

        Returns
        -------
        bool
            Whether the transition succeeded.

        Raises
        ------
        LifecycleError
            If the service is not there or does not answer in time.

        """
        request = ChangeState.Request(transition=Transition(label=transition))
        return self._call(self._change_state, request, executor, timeout).success

    def get_state(self, executor, timeout):
        """
        Return the label of the node's current state.

        Parameters
        ----------
        executor : rclpy.executors.Executor
            Executor that spins the calling node.
        timeout : float
            Longest wait [s].

        Returns
        -------
        str
            E.g. ``'unconfigured'``, ``'inactive'``, ``'active'``.

        Raises
        ------
        LifecycleError
            If the service is not there or does not answer in time.

        """
        return self._call(self._get_state, GetState.Request(), executor,
                          timeout).current_state.label


def bring_up(clients, executor, timeout):
    """
    Configure every node, then activate every node, in the order given.

    Parameters
    ----------
    clients : sequence of LifecycleClient
        The managed nodes; list compensators before the controllers they feed.
    executor : rclpy.executors.Executor
        Executor that spins the calling node.
    timeout : float
        Longest wait per call [s].

    Raises
    ------
    LifecycleError
        If a transition is refused or a service does not answer.

    """
    for transition in ('configure', 'activate'):
        for client in clients:
            if not client.change_state(executor, transition, timeout):
                raise LifecycleError(f'{client.target} refused to {transition}')
