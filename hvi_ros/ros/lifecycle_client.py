"""
Drive managed nodes through their lifecycle services, from a supervisor node.

An answer can be lost (the server's response writer may match the client
after its request reader has): a call unanswered after :data:`ATTEMPT_S` is
made again, a transition only if ``get_state`` shows it has not taken place.
"""

import time

from hvi_ros.ros.topic_capture import spin_until
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

__all__ = ['ATTEMPT_S', 'LifecycleClient', 'LifecycleError', 'bring_up']

ATTEMPT_S = 5.0
"""Wait for one answer before a call is made again [s]."""

_GOAL_STATES = {'configure': 'inactive', 'activate': 'active', 'deactivate': 'inactive',
                'cleanup': 'unconfigured'}


class LifecycleError(RuntimeError):
    """A lifecycle service that did not answer, or a transition that was refused."""


class LifecycleClient:
    """
    Client of the lifecycle services of managed node ``target``, called from ``node``.

    ``target`` is fully qualified, e.g. ``'/leg_a/hybrid_controller'``.
    """

    def __init__(self, node, target):
        self.target = target
        self._change_state = node.create_client(ChangeState, f'{target}/change_state')
        self._get_state = node.create_client(GetState, f'{target}/get_state')

    def _call(self, client, request, executor, timeout, again=lambda: True):
        deadline = time.monotonic() + timeout
        if not spin_until(executor, client.service_is_ready, timeout):
            raise LifecycleError(f'{client.srv_name} is not available')
        while True:
            future = client.call_async(request)
            left = deadline - time.monotonic()
            if spin_until(executor, future.done, max(0.0, min(ATTEMPT_S, left))):
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() >= deadline or not again():
                return None

    def _answer(self, answer, client, timeout):
        if answer is None:
            raise LifecycleError(f'{client.srv_name} did not answer in {timeout:g} s')
        return answer

    def change_state(self, executor, transition, timeout):
        """
        Request ``transition`` (a label, e.g. ``'configure'``) and return whether it succeeded.

        ``executor`` spins the calling node; ``timeout`` [s] bounds the wait. Raises
        :class:`LifecycleError` if the service is absent or does not answer in time.
        """
        request = ChangeState.Request(transition=Transition(label=transition))
        goal = _GOAL_STATES.get(transition)
        taken = []

        def not_taken():
            # Its answer may be lost while the transition took place.
            taken.append(goal is not None and self.get_state(executor, timeout) == goal)
            return goal is not None and not taken[-1]

        answer = self._call(self._change_state, request, executor, timeout, not_taken)
        if answer is None and taken and taken[-1]:
            return True
        return self._answer(answer, self._change_state, timeout).success

    def get_state(self, executor, timeout):
        """
        Return the label of the node's current state, e.g. ``'active'``.

        Raises :class:`LifecycleError` if the service does not answer within ``timeout`` [s].
        """
        answer = self._call(self._get_state, GetState.Request(), executor, timeout)
        return self._answer(answer, self._get_state, timeout).current_state.label


def bring_up(clients, executor, timeout):
    """
    Configure every client's node, then activate every one, in order, spinning ``executor``.

    Each call waits at most ``timeout`` [s]; put compensators before the
    controllers they feed. Raises :class:`LifecycleError` on a refusal or silence.
    """
    for transition in ('configure', 'activate'):
        for client in clients:
            if not client.change_state(executor, transition, timeout):
                raise LifecycleError(f'{client.target} refused to {transition}')
