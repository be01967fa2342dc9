"""
A node that says, once per topic and policy, when a peer's QoS cannot match its own.

DDS connects nothing between incompatible QoS, silently, and rclpy's default
logs a line per peer. The handlers have a callback group of their own, so
they fire also where the group never runs (the bag recorder drains its own).
"""

from functools import partial

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy, qos_policy_name_from_kind, QoSPolicyKind, ReliabilityPolicy,
)

__all__ = ['QosReportingNode', 'describe_qos']

_HINTS = {
    ('subscription', QoSPolicyKind.DURABILITY): 'a volatile publisher (such as ros2 topic '
    'pub) cannot feed a transient-local subscription, which this node has in lockstep; '
    'started on its own (time_mode realtime, the default) it takes ordinary publishers',
    ('subscription', QoSPolicyKind.RELIABILITY): 'a best-effort publisher (a sensor-data '
    'driver) cannot feed a reliable subscription; the controller takes one for '
    'measured_displacement with measurement_qos best_effort (real time only)',
}


def describe_qos(profile):
    """Return QoS ``profile`` in words, e.g. ``'reliable, transient local, keep last 100'``."""
    reliability = {ReliabilityPolicy.RELIABLE: 'reliable',
                   ReliabilityPolicy.BEST_EFFORT: 'best effort'}.get(
        profile.reliability, profile.reliability.name.lower())
    durability = {DurabilityPolicy.TRANSIENT_LOCAL: 'transient local',
                  DurabilityPolicy.VOLATILE: 'volatile'}.get(
        profile.durability, profile.durability.name.lower())
    return f'{reliability}, {durability}, {profile.history.name.lower().replace("_", " ")} ' \
        f'{profile.depth}'


class QosReportingNode(Node):
    """A Node that logs each QoS incompatibility of its publishers and subscriptions once."""

    def _events_group(self):
        # Created on first use: rclpy creates publishers inside Node.__init__.
        if '_qos_events_group' not in self.__dict__:
            self._qos_events_group = MutuallyExclusiveCallbackGroup()
            self._qos_reported = set()
        return self._qos_events_group

    def _own_group(self, handlers):
        group = self._events_group()
        for handler in handlers:
            handler.callback_group = group
            group.add_entity(handler)

    def create_publisher(self, msg_type, topic, qos_profile, *, event_callbacks=None, **kwargs):
        """Create a publisher, as :meth:`rclpy.node.Node.create_publisher`, reporting QoS."""
        event_callbacks = event_callbacks or PublisherEventCallbacks()
        created = self._report_into(event_callbacks, 'publisher')
        publisher = super().create_publisher(msg_type, topic, qos_profile,
                                             event_callbacks=event_callbacks, **kwargs)
        created.append(publisher)
        self._own_group(publisher.event_handlers)
        return publisher

    def create_subscription(self, msg_type, topic, callback, qos_profile, *,
                            event_callbacks=None, **kwargs):
        """Create a subscription, as :meth:`rclpy.node.Node.create_subscription`, reporting QoS."""
        event_callbacks = event_callbacks or SubscriptionEventCallbacks()
        created = self._report_into(event_callbacks, 'subscription')
        subscription = super().create_subscription(msg_type, topic, callback, qos_profile,
                                                   event_callbacks=event_callbacks, **kwargs)
        created.append(subscription)
        self._own_group(subscription.event_handlers)
        return subscription

    def _report_into(self, event_callbacks, side):
        """Set the incompatible-QoS callback (rclpy takes it at creation); return its holder."""
        created = []
        if event_callbacks.incompatible_qos is None:
            event_callbacks.incompatible_qos = partial(self._on_incompatible, side, created)
        return created

    def _on_incompatible(self, side, created, event):
        (entity,) = created
        topic, profile = entity.topic_name, entity.qos_profile
        kind = QoSPolicyKind(event.last_policy_kind)
        key = (side, topic, kind)
        self._events_group()
        if key in self._qos_reported:
            return
        self._qos_reported.add(key)
        peer = 'publisher offers' if side == 'subscription' else 'subscription requests'
        hint = _HINTS.get((side, kind))
        self.get_logger().warning(
            f'{topic}: a {peer} incompatible QoS ({qos_policy_name_from_kind(kind)}); no '
            f'messages flow between them. This {side} is {describe_qos(profile)}'
            + (f': {hint}' if hint else '') + ' (logged once per topic and policy)')
