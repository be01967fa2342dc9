"""
Platform supervisor: reports the legs' faults and, opt-in, brings a leg back after one.

It reads the health reports of every leg's supervised nodes on ``/diagnostics``.
Only a staleness fault (a supervised node that found an input stale, went
through error processing and is unconfigured) is recovered: with ``recover``
true, once that input arrives again without a gap longer than
``input_timeout_s`` for ``fresh_for_s``, the leg's supervised nodes are
configured and activated, compensator first, at most ``max_recoveries`` times
per leg. docs/safety.md describes it.
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from hvi_ros.nodes.payload_simulator import EXAMPLE_LEGS
from hvi_ros.ros.health import DIAGNOSTICS, DIAGNOSTICS_TOPIC, ERROR, HealthReporter, OK, WARN
from hvi_ros.ros.lifecycle_client import ATTEMPT_S
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import ParamSpec
from hvi_ros.ros.platform_description import MANAGED_NODES
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import steady_clock
from hvi_ros.ros.usage import FLOAT64, TopicSpec
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from std_msgs.msg import Float64

__all__ = ['NODE_NAME', 'PARAMETERS', 'PlatformSupervisor', 'TOPICS', 'main']

NODE_NAME = 'platform_supervisor'

PARAMETERS = (
    ParamSpec('legs', EXAMPLE_LEGS, 'Namespaces of the legs whose supervised nodes are '
              'watched [-]', read_only=True),
    ParamSpec('recover', False, 'Bring a leg back after a staleness fault once its input is '
              'fresh again; false only reports [-]'),
    ParamSpec('max_recoveries', 3, 'Recoveries of one leg before it is left down [-]', low=0),
    ParamSpec('fresh_for_s', 1.0, 'Time the stale input must arrive without a gap before a '
              'recovery [s]', low=0.0),
    ParamSpec('input_timeout_s', 0.1, 'Gap between two messages of the watched input that '
              'makes it stale again, > 0 [s]', low=0.0),
    ParamSpec('diagnostics_period_s', 1.0, 'Period of the health reports on /diagnostics, '
              'steady time; 0 = none [s]', low=0.0, read_only=True),
)
"""Parameters of the node."""

TOPICS = (
    TopicSpec('subscribes', DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray',
              "The health of the legs' supervised nodes [-]"),
    TopicSpec('subscribes', '<leg>/<stale input>', FLOAT64,
              'After a staleness fault: the input the node found stale [unit of the topic]'),
    TopicSpec('calls', '<leg>/<node>/get_state, <leg>/<node>/change_state', 'lifecycle_msgs/srv',
              "The supervised nodes' lifecycle, to recover a leg [-]"),
    DIAGNOSTICS,
)
"""Topics and services of the node, for its help text."""

_TICK_S = 0.1
_MAX_REFUSALS = 3


class _Leg:
    """What the supervisor knows of one leg."""

    def __init__(self, namespace):
        self.namespace = namespace
        self.nodes = [f'{namespace}/{name}' for name in MANAGED_NODES]
        self.seen = {}  # faults handled, by node
        self.state, self.why, self.fault = 'up', '', ''
        self.recoveries = 0
        self.watch = None  # (topic, subscription) of the stale input
        self.last_ns = self.fresh_since_ns = None
        self.pending = None  # (future, kind, client, sent_ns)
        self.step = self.refusals = 0

    def fresh_for_s(self, now_ns, timeout_s):
        if self.last_ns is None or now_ns - self.last_ns > timeout_s * 1e9:
            return 0.0
        return (now_ns - self.fresh_since_ns) * 1e-9


class PlatformSupervisor(ParameterNode):
    """The supervisor of the legs named by ``legs``."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _check, **kwargs)
        values = self._node_parameters.values
        self._legs = [_Leg(namespace.rstrip('/')) for namespace in values['legs']]
        self._leg_of = {node: leg for leg in self._legs for node in leg.nodes}
        self._lifecycle = {node: (self.create_client(GetState, f'{node}/get_state'),
                                  self.create_client(ChangeState, f'{node}/change_state'))
                           for node in self._leg_of}
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, 100)
        self.create_timer(_TICK_S, self._tick, clock=steady_clock())
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            leg = self._leg_of.get(status.name)
            if leg is None:
                continue
            values = {item.key: item.value for item in status.values}
            # A report from before a recovery repeats a count already handled.
            faults = int(values.get('faults', 0))
            if faults > leg.seen.get(status.name, 0):
                leg.seen[status.name] = faults
                self._on_fault(leg, status.name, status.message, values.get('stale input'))

    def _on_fault(self, leg, node, message, stale_input):
        self.get_logger().error(f'{node}: {message}')
        leg.state, leg.fault, leg.pending = 'down', f'{node}: {message}', None
        self._unwatch(leg)
        if not stale_input or stale_input == 'none':
            leg.why = 'not a staleness fault: left down'
            return
        topic = f'{leg.namespace}/{stale_input}'
        leg.why = f'waiting for a fresh {topic}'
        leg.watch = (topic, self.create_subscription(
            Float64, topic, lambda msg, leg=leg: self._on_input(leg),
            subscription_qos('realtime', 'best_effort')))

    def _on_input(self, leg):
        now_ns = time.monotonic_ns()
        if leg.fresh_for_s(now_ns, self._node_parameters.values['input_timeout_s']) == 0.0:
            leg.fresh_since_ns = now_ns
        leg.last_ns = now_ns

    def _unwatch(self, leg):
        if leg.watch is not None:
            self.destroy_subscription(leg.watch[1])
        leg.watch, leg.last_ns, leg.fresh_since_ns = None, None, None

    def _tick(self):
        values = self._node_parameters.values
        now_ns = time.monotonic_ns()
        for leg in self._legs:
            if leg.state == 'down' and leg.watch is not None and (
                    leg.fresh_for_s(now_ns, values['input_timeout_s']) >= values['fresh_for_s']):
                self._fresh_again(leg, values)
            if leg.state == 'recovering':
                self._advance(leg, now_ns)

    def _fresh_again(self, leg, values):
        limit = values['max_recoveries']
        why = (f'{leg.watch[0]} fresh again; recovery off' if not values['recover'] else
               f'{leg.watch[0]} fresh again; retry limit of {limit} reached'
               if leg.recoveries >= limit else '')
        if why:
            if why != leg.why:
                self.get_logger().warning(f'{leg.namespace}: {why}: left down')
            leg.why = why
            return
        leg.recoveries += 1
        leg.state, leg.why, leg.step, leg.refusals = 'recovering', '', 0, 0
        self.get_logger().warning(f'{leg.namespace}: {leg.watch[0]} fresh again; recovering '
                                  f'(recovery {leg.recoveries} of {limit})')

    def _advance(self, leg, now_ns):
        """Move the leg's next supervised node one transition towards active."""
        if leg.pending is not None:
            future, kind, client, sent_ns = leg.pending
            if not future.done():
                if now_ns - sent_ns < ATTEMPT_S * 1e9:
                    return
                client.remove_pending_request(future)  # lost: ask the state again
                leg.pending = None
            else:
                leg.pending = None
                if kind == 'get_state':
                    self._on_state(leg, future.result().current_state.label)
                elif not future.result().success:
                    leg.refusals += 1  # e.g. the launch's own bring-up came first
                    if leg.refusals > _MAX_REFUSALS:
                        leg.state, leg.why = 'down', f'{leg.nodes[leg.step]} refused: left down'
                        self.get_logger().error(f'{leg.namespace}: {leg.why}')
                        self._unwatch(leg)
                        return
        if leg.state == 'recovering' and leg.pending is None:
            get_state = self._lifecycle[leg.nodes[leg.step]][0]
            if get_state.service_is_ready():
                leg.pending = (get_state.call_async(GetState.Request()), 'get_state',
                               get_state, now_ns)

    def _on_state(self, leg, label):
        node = leg.nodes[leg.step]
        if label == 'active':
            leg.step += 1
            if leg.step == len(leg.nodes):
                leg.state, leg.why = 'up', ''
                self._unwatch(leg)
                self.get_logger().info(f'{leg.namespace}: recovered, every supervised node '
                                       'active')
            return
        transition = {'unconfigured': 'configure', 'inactive': 'activate'}.get(label)
        if transition is None:
            return  # in a transition: asked again at the next tick
        change_state = self._lifecycle[node][1]
        self.get_logger().info(f'{node}: {transition}')
        leg.pending = (change_state.call_async(ChangeState.Request(
            transition=Transition(label=transition))), transition, change_state,
            time.monotonic_ns())

    def _health(self):
        items, level = {}, OK
        for leg in self._legs:
            if leg.state == 'up':
                text = 'up'
            else:
                text = leg.state + (f': {leg.why}' if leg.why else '')
                waiting = leg.state == 'recovering' or leg.why.startswith('waiting')
                level = max(level, WARN if waiting else ERROR)
            items.update({f'{leg.namespace} state': text,
                          f'{leg.namespace} recoveries': leg.recoveries,
                          f'{leg.namespace} last fault': leg.fault or 'none'})
        down = [leg.namespace for leg in self._legs if leg.state != 'up']
        return level, ('legs down: ' + ', '.join(down)) if down else 'every leg up', items


def _check(values):
    if not values['legs'] or not all(leg.startswith('/') for leg in values['legs']):
        raise ValueError(f'legs must list absolute namespaces, got {values["legs"]!r}')
    if not values['input_timeout_s'] > 0.0:
        raise ValueError(f'input_timeout_s must be > 0 s, got {values["input_timeout_s"]!r}')
    return values


main = node_main(PlatformSupervisor, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
