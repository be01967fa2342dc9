"""The lifecycle client asks again for a late answer, and never runs a transition twice."""

import threading
import time

from hvi_ros.ros import lifecycle_client
from hvi_ros.ros.lifecycle_client import LifecycleClient
from lifecycle_msgs.srv import ChangeState, GetState
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)
ATTEMPT_S = 0.1
SLOW_S = 0.5


class SlowLifecycle(Node):
    """Serves a node's lifecycle services; its first answer of each comes late."""

    def __init__(self, context):
        super().__init__('slow', context=context)
        self.state = 'unconfigured'
        self.calls = {'get_state': 0, 'change_state': 0}
        self.create_service(GetState, 'slow/get_state', self._get_state)
        self.create_service(ChangeState, 'slow/change_state', self._change_state)

    def _late(self, service):
        self.calls[service] += 1
        if self.calls[service] == 1:
            time.sleep(SLOW_S)

    def _get_state(self, request, response):
        self._late('get_state')
        response.current_state.label = self.state
        return response

    def _change_state(self, request, response):
        self.state = {'configure': 'inactive'}[request.transition.label]
        self._late('change_state')
        response.success = True
        return response


@pytest.fixture
def lifecycle(context, monkeypatch):
    """Return a client, its executor and the slow server, which spins in a thread of its own."""
    monkeypatch.setattr(lifecycle_client, 'ATTEMPT_S', ATTEMPT_S)
    server = SlowLifecycle(context)
    serving = SingleThreadedExecutor(context=context)
    serving.add_node(server)
    thread = threading.Thread(target=serving.spin, daemon=True)
    thread.start()
    caller = Node('caller', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(caller)
    yield LifecycleClient(caller, '/slow'), executor, server
    serving.shutdown()
    thread.join(5.0)
    executor.shutdown()
    caller.destroy_node()
    server.destroy_node()


def test_get_state_is_asked_again_when_its_answer_is_late(lifecycle):
    client, executor, server = lifecycle
    assert client.get_state(executor, 10.0) == 'unconfigured'
    assert server.calls['get_state'] >= 2


def test_a_transition_whose_answer_is_late_is_not_asked_again_once_it_took_place(lifecycle):
    client, executor, server = lifecycle
    assert client.change_state(executor, 'configure', 10.0)
    assert server.calls['change_state'] == 1
    assert server.state == 'inactive'
