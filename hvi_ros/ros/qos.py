"""
Quality-of-service profiles of the loop topics, defined once for every node.

docs/ros.md gives each profile and its reason: reliable, transient-local
publishers for lockstep; volatile ones in real time, so that a command reaches only live
subscribers; volatile subscriptions in real time for any publisher.
"""

from hvi_ros.core.choices import require_choice
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy,
)

__all__ = [
    'INPUT_QOS', 'LOCKSTEP_DEPTH', 'LOCKSTEP_PUBLISHER_QOS', 'LOOP_DEPTH', 'LOOP_PUBLISHER_QOS',
    'OBSERVER_QOS', 'REALTIME_PUBLISHER_QOS', 'RELIABILITY_CHOICES', 'observer_qos',
    'publisher_qos', 'subscription_qos',
]

LOOP_DEPTH = 100
"""History depth of the loop topics [messages]."""

LOCKSTEP_DEPTH = 10000
"""History depth of the loop topics' publishers in lockstep [messages]."""

RELIABILITY_CHOICES = ('reliable', 'best_effort')
"""Accepted values of a node's subscription reliability parameter."""

LOOP_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Profile of a source outside the loop (bag_player, a test): matched in either timing."""

REALTIME_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""Publisher profile of every loop topic in real time: nothing is latched for late readers."""

# Lockstep keeps transient local: its start handshake waits only for the plant's links, so
# a link that matches late (the reference's setpoints, an observer) still needs the samples
# published before it matched, and each sample is a message that must not be lost.
LOCKSTEP_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOCKSTEP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publisher profile of every loop topic in lockstep."""

_LOCKSTEP_SUBSCRIPTION_QOS = LOOP_PUBLISHER_QOS

_REALTIME_SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""Subscription profile of optional external inputs whose latest value is held."""

OBSERVER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscription profile of an observer that must keep every sample of a lockstep run."""


def observer_qos(node, topic, profile=OBSERVER_QOS):
    """
    Return ``profile`` with the durability the publishers of ``topic`` offer, as rosbag2 does.

    Transient local when every publisher offers it (lockstep), else volatile (real time): a
    transient-local reader does not match a volatile writer. None while ``topic`` has no
    publisher in the graph yet: subscribe once it has.
    """
    offers = node.get_publishers_info_by_topic(node.resolve_topic_name(topic))
    if not offers:
        return None
    latched = all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                  for info in offers)
    return QoSProfile(history=profile.history, depth=profile.depth,
                      reliability=profile.reliability,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def subscription_qos(time_mode, reliability='reliable'):
    """
    Return the subscription profile of a loop topic in ``time_mode``.

    ``reliability`` ``'best_effort'`` gives the sensor-data profile; it raises
    ``ValueError`` in lockstep, as an unknown choice does.
    """
    require_choice('reliability', reliability, RELIABILITY_CHOICES)
    if reliability == 'best_effort':
        if time_mode == 'lockstep':
            raise ValueError('lockstep needs every sample: best_effort is for real time only')
        return qos_profile_sensor_data
    return _LOCKSTEP_SUBSCRIPTION_QOS if time_mode == 'lockstep' else _REALTIME_SUBSCRIPTION_QOS


def publisher_qos(time_mode):
    """Return the publisher profile of a loop topic in ``time_mode``."""
    return LOCKSTEP_PUBLISHER_QOS if time_mode == 'lockstep' else REALTIME_PUBLISHER_QOS
